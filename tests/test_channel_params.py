"""Channel service and probe parameters: refused by TOML path before anything runs, honoured when right."""

import pytest

from bridge.params import parse_params
from bridge.scenario import ScenarioError, load
from channel.params import load_optical, load_rf
from channel.service_config import Params, ServiceConfig

SCENARIO = """
seed = 1
duration_s = 1.0

[[participants]]
name = "a"
module = "vehicles.scripted_participant"
params = {{ kind = "sensor" }}

[[participants]]
name = "b"
module = "vehicles.scripted_participant"
params = {{ kind = "quadrotor", waypoints = [[0.0, 1.0, 0.0, 2.0]] }}

[[participants]]
name = "channel"
module = "channel.service"
[participants.params]
{channel}

[[participants]]
name = "a_probe"
module = "channel.probe"
[participants.params]
{probe}
"""
CHANNEL = 'nodes = ["a", "b"]\nshadowing = "temporal"'
PROBE = 'node = "a"\nflows = [{ dst = "b", medium = "rf", size_bytes = 100 }]'


def scenario(tmp_path, channel=CHANNEL, probe=PROBE):
    path = tmp_path / "channel-check.toml"
    path.write_text(SCENARIO.format(channel=channel, probe=probe))
    return load(str(path))


def refused(tmp_path, **tables) -> str:
    with pytest.raises(ScenarioError) as caught:
        scenario(tmp_path, **tables)
    return str(caught.value)


def test_the_checked_scenario_loads(tmp_path):
    assert [p.name for p in scenario(tmp_path).participants] == ["a", "b", "channel", "a_probe"]


def test_a_misspelt_channel_key_names_its_path_and_the_nearest_key(tmp_path):
    message = refused(tmp_path, channel='nodes = ["a", "b"]\nshadowng = "temporal"')
    assert "channel-check.toml: participants[2].params.shadowng (participant 'channel')" in message
    assert "did you mean 'shadowing'?" in message
    message = refused(tmp_path, channel='nodes = ["a", "b"]\nrf_overrides = { shadowing_sigma = 0.0 }')
    assert "participants[2].params.rf_overrides.shadowing_sigma " in message
    assert "did you mean 'shadowing_sigma_db'?" in message
    message = refused(tmp_path, channel='nodes = ["a", "b"]\noptical = { nodes = { b = "dwon" } }')
    assert "participants[2].params.optical.nodes.b " in message and "did you mean 'down'?" in message


def test_a_misspelt_flow_key_names_its_path_and_the_nearest_key(tmp_path):
    message = refused(tmp_path, probe='node = "a"\nflows = [{ dst = "b", mediun = "rf" }]')
    assert "participants[3].params.flows[0].mediun (participant 'a_probe')" in message
    assert "did you mean 'medium'?" in message


def test_a_probe_naming_a_node_nobody_provides_is_refused(tmp_path):
    message = refused(tmp_path, probe='node = "c"')
    assert "participants[3].params.node (participant 'a_probe'): no body 'c'" in message
    message = refused(tmp_path, probe='node = "a"\nflows = [{ dst = "bb" }]')
    assert "participants[3].params.flows[0].dst" in message and "did you mean 'b'?" in message
    message = refused(tmp_path, channel='nodes = ["a", "relay"]')
    assert "participants[2].params.nodes[1] (participant 'channel'): no body 'relay'" in message


def test_out_of_range_and_unknown_presets_are_refused(tmp_path):
    message = refused(tmp_path, channel='nodes = ["a", "b"]\nrf_loss_probability = 1.5')
    assert "participants[2].params.rf_loss_probability " in message and "<= 1" in message
    message = refused(tmp_path, channel='nodes = ["a", "b"]\nrf_overrides = { frequency_hz = -1.0 }')
    assert "params.rf_overrides.frequency_hz " in message and "> 0" in message
    message = refused(tmp_path, channel='nodes = ["a", "b"]\nrf = "rf_table_3_l"')
    assert "participants[2].params.rf " in message and "did you mean 'rf_table_3_1'?" in message
    message = refused(tmp_path, channel='nodes = ["a", "b"]\nomni = ["c"]')
    assert "participants[2].params.omni[0] " in message


def test_parsed_params_resolve_to_the_presets_with_their_overrides():
    params = parse_params(Params, {
        "nodes": ["a", "b"], "rf": "rf_table_4_3", "rf_overrides": {"shadowing_sigma_db": 1.5},
        "omni": ["b"], "ttl_steps": 7,
        "optical": {"preset": "optical_table_4_3", "overrides": {"ber": 1e-6}, "nodes": {"a": "up"}},
    })
    config = ServiceConfig.from_params(params)
    assert config.rf == load_rf("rf_table_4_3", shadowing_sigma_db=1.5)
    assert config.optical.params == load_optical("optical_table_4_3", ber=1e-6)
    assert config.optical.modes == {"a": "up"} and config.omni == {"b"}
    assert config.index == {"a": 0, "b": 1} and config.ttl_steps == 7
