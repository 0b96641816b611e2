"""The Foxglove channels of bridge/foxglove_channels.py without a run: every payload's JSON
form validates against its JSON Schema, MAVLink decodes per message type, keys of no schema
and refused payloads keep their bytes, and the scene draws what the bus says."""

from __future__ import annotations

import base64
import json

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink

from bridge.foxglove_channels import FoxgloveView, epoch_ns
from bridge.schemas import keys, mocap, net, state, udp, fmu
from bridge.schemas.clock import Message, SchemaError
from bridge.schemas.mission_state import MissionState, Prism
from foxglove_helpers import decode, stamp_ns
from test_payload_golden import _instances

EPOCH_US = 1_704_067_200_000_000

_KEYS = {
    net.RssReport: keys.rss_key("quad1"), net.OpticalReport: keys.optical_key("a", "b"),
    net.GraphReport: keys.GRAPH_KEY,
    net.PayloadTx: keys.tx_key("a"), net.PayloadRx: keys.rx_key("b"), net.GimbalReport: keys.gimbal_key("a"),
    state.BodyState: keys.state("quad1"), mocap.MocapSample: keys.mocap("quad1"), fmu.FmuOutputs: keys.fmu_key("f"),
    udp.UdpDatagram: keys.mav_in_udp(1), udp.UdpPeers: keys.mav_udp_peers(1),
}
PAYLOADS = {name: value for name, value in _instances().items() if type(value) in _KEYS}


def _values(messages, topic: str) -> list[dict]:
    return [decode(m.channel.schema_name, m.channel.schema_encoding, m.channel.schema_data,
                   m.channel.message_encoding, m.data) for m in messages if m.channel.topic == topic]


def test_every_payload_family_is_covered():
    assert {type(v) for v in PAYLOADS.values()} == set(_KEYS)


@pytest.mark.parametrize("name", sorted(PAYLOADS))
def test_every_payload_is_valid_json_on_its_bus_channel(name):
    """Edge cases included: -inf RSS, empty tables, non-ASCII names, absent loads, bytes."""
    value = PAYLOADS[name]
    key = _KEYS[type(value)]
    messages = FoxgloveView(EPOCH_US).messages(30_000, [Message("p", 0, key, value.encode())])
    (decoded,) = _values(messages, f"/bus/{key}")  # validated against the channel's JSON Schema
    assert messages[0].t_us == 30_000
    assert decoded.keys() == {f for f in value.__dataclass_fields__}
    if name == "rss_arms":
        assert decoded["rss_per_antenna"] == [[-1.0, -2.0, -3.5, None]] and decoded["node"] == "q\u00e9"
    if name == "state":
        assert decoded["position"] == [1.0, 2.0, 3.0] and decoded["load_position"] is None
    if name == "tx":
        assert base64.b64decode(decoded["payload"]) == b"hello" and decoded["medium"] == net.Medium.OPTICAL


def test_mission_state_round_trip_schema_and_refusals():
    sent = MissionState(40_000, "lift", "LIFT/PULL", {"z_ref_m": 0.5, "mass_estimate_kg": float("nan"),
                                                       "estimator_active": True}, {"reference": (0.0, 1.0, 0.5)})
    back = MissionState.decode(sent.encode())
    assert back.values == {"z_ref_m": 0.5, "mass_estimate_kg": None, "estimator_active": True}
    assert back.points == {"reference": (0.0, 1.0, 0.5)} and back.mode == "LIFT/PULL"
    key = keys.mission_state_key("lift")
    messages = FoxgloveView(EPOCH_US).messages(50_000, [Message("lift", 0, key, sent.encode())])
    (decoded,) = _values(messages, f"/bus/{key}")
    assert decoded == sent.as_json()
    (scene,) = _values(messages, "/scene")
    (target,) = scene["entities"]
    assert target["id"] == "mission/lift/state/reference"
    assert target["spheres"][0]["pose"]["position"] == {"y": 1.0, "z": 0.5}  # protobuf leaves out zeros
    assert stamp_ns(target["timestamp"]) == epoch_ns(EPOCH_US, 40_000)
    for bad in (b"{}", b"not json", sent.encode().replace(b'"version":1', b'"version":9'),
                sent.encode().replace(b"[0.0,1.0,0.5]", b"[0.0,1.0]")):
        with pytest.raises(SchemaError):
            MissionState.decode(bad)


def test_an_obstacle_is_drawn_as_its_edges_and_top_face():
    square = Prism(((0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)), 0.5)
    sent = MissionState(0, "relays", "WAITING", {"c": None}, {"t1": (2.0, 2.0, 0.0)}, {"o1": square})
    assert MissionState.decode(sent.encode()) == sent
    key = keys.mission_state_key("monitor")
    messages = FoxgloveView(EPOCH_US).messages(10_000, [Message("monitor", 0, key, sent.encode())])
    _values(messages, f"/bus/{key}")
    (scene,) = _values(messages, "/scene")
    target, obstacle = scene["entities"]
    assert target["id"] == "mission/monitor/state/t1" and obstacle["id"] == "mission/monitor/state/o1"
    edges = obstacle["lines"][0]["points"]
    assert len(edges) == 4 * 6  # per side: bottom, top, vertical
    assert {p.get("z", 0.0) for p in edges} == {0.0, 0.5}
    top = obstacle["triangles"][0]["points"]
    assert len(top) == 2 * 3 and all(p["z"] == 0.5 for p in top)


def test_a_key_of_no_schema_and_a_refused_payload_keep_their_bytes():
    view = FoxgloveView(EPOCH_US)
    messages = view.messages(0, [Message("me", 0, "mission/me/alarm", b"1.25"),
                                 Message("quad1", 0, keys.state("quad1"), b"\x07short")])
    (alarm,) = _values(messages, "/bus/mission/me/alarm")
    assert alarm == {"size_bytes": 4, "base64": base64.b64encode(b"1.25").decode()}
    (refused,) = _values(messages, "/unreadable/state/quad1")
    assert base64.b64decode(refused["base64"]) == b"\x07short"
    assert [m.channel.topic for m in messages] == ["/bus/mission/me/alarm", "/unreadable/state/quad1"]


def test_mavlink_frames_are_decoded_one_channel_per_message_type():
    vehicle = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    heartbeat = vehicle.heartbeat_encode(2, 12, 129, 393216, 4).pack(vehicle)
    vehicle.seq = 7
    frames = heartbeat + vehicle.attitude_encode(1000, 0.1, float("nan"), -0.2, 0.0, 0.0, 0.5).pack(vehicle)
    messages = FoxgloveView(EPOCH_US).messages(10_000, [Message("quad1", 0, keys.mav_out(1), frames)])
    assert [m.channel.topic for m in messages] == ["/mavlink/1/out/HEARTBEAT", "/mavlink/1/out/ATTITUDE"]
    (attitude,) = _values(messages, "/mavlink/1/out/ATTITUDE")
    assert attitude["roll"] == pytest.approx(0.1) and attitude["pitch"] is None
    assert attitude["header"] == {"system_id": 1, "component_id": 1, "sequence": 7}
    schema = json.loads(messages[1].channel.schema_data)
    assert schema["properties"]["rollspeed"]["description"] == "rad/s"
    assert set(schema["required"]) == {"mavpackettype", "header", *mavlink.MAVLink_attitude_message.fieldnames}


def _body(name: str, position, t_us: int = 0) -> Message:
    return Message(name, 0, keys.state(name), state.BodyState(state.BodyKind.QUADROTOR, t_us,
                                                               np.array(position, float)).encode())


@pytest.mark.parametrize(("rss", "colour"), [(-70.0, {"r": 1.0}), (-40.0, {"g": 1.0}), (-55.0, {"r": 1.0, "g": 1.0})])
def test_links_are_coloured_by_their_weaker_rss(rss, colour):
    view = FoxgloveView(EPOCH_US)
    view.messages(0, [_body("a", [0, 0, 1]), _body("b", [3, 0, 1])])
    reports = [net.RssReport(0, rx, (tx,), np.array([[r]], np.float32), np.array([r], np.float32),
                             np.array([0], np.uint8), np.array([True]), np.array([r], np.float32), r, 0)
               for rx, tx, r in (("a", "b", rss), ("b", "a", rss + 10.0))]
    graph = net.GraphReport(10_000, ("a", "b"), np.array([[0, 1], [1, 0]], np.uint8), 1, 1.0,
                            np.array([0, 0], np.uint16), 1)
    messages = view.messages(10_000, [*(Message("channel", i, keys.rss_key(r.node), r.encode())
                                        for i, r in enumerate(reports)),
                                      Message("channel", 2, keys.GRAPH_KEY, graph.encode())])
    (scene,) = _values(messages, "/scene")
    (line,) = scene["entities"][0]["lines"]
    assert line["type"] == "LINE_LIST" and line["points"] == [{"z": 1.0}, {"x": 3.0, "z": 1.0}]
    expected = {"r": 0.0, "g": 0.0, **colour, "b": 0.1, "a": 1.0}
    assert all({k: c.get(k, 0.0) for k in expected} == pytest.approx(expected) for c in line["colors"])


def test_a_body_with_a_load_is_a_box_a_sphere_and_a_cable():
    body = state.BodyState(state.BodyKind.QUADROTOR, 20_000, np.array([0.0, 0.0, 1.5]),
                           load_position=np.array([0.0, 0.0, 0.5]), load_velocity=np.zeros(3), load_mode=2)
    messages = FoxgloveView(EPOCH_US).messages(30_000, [Message("quad1", 0, keys.state("quad1"), body.encode())])
    assert [m.channel.topic for m in messages] == ["/bus/state/quad1", "/tf", "/pose/quad1", "/scene"]
    assert [m.t_us for m in messages] == [30_000, 20_000, 20_000, 20_000]
    (pose,) = _values(messages, "/pose/quad1")
    assert stamp_ns(pose["timestamp"]) == epoch_ns(EPOCH_US, 20_000) and pose["pose"]["position"] == {"z": 1.5}
    (scene,) = _values(messages, "/scene")
    quad, load = scene["entities"]
    assert quad["id"] == "quad1" and quad["cubes"] and quad["texts"][0]["text"] == "quad1"
    assert load["id"] == "quad1/load" and load["spheres"][0]["pose"]["position"] == {"z": 0.5}
    assert load["lines"][0]["points"] == [{"z": 1.5}, {"z": 0.5}]


def test_the_recording_epoch_is_the_tlog_epoch():
    """The default epoch, or the one --tlog-epoch wall (or --set) gives every vehicle."""
    from bridge import scenario as scenarios
    from bridge.recording import run_epoch_us
    from vehicles.mav.config import DEFAULT_EPOCH_US, load_endpoint_config

    lift = scenarios.load("lift")
    assert run_epoch_us([p.params for p in lift.participants]) == DEFAULT_EPOCH_US == EPOCH_US
    assert load_endpoint_config(1).epoch_us == DEFAULT_EPOCH_US  # the vehicles' own default
    assert load_endpoint_config(1, overrides={"epoch_us": 5}).epoch_us == 5
    moved = scenarios.apply_overrides(lift, ["quad1.mavlink.epoch_us=1800000000000000"])
    assert run_epoch_us([p.params for p in moved.participants]) == 1_800_000_000_000_000
