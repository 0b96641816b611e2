"""``skyground run ... --record mcap``: run.mcap read back with the mcap reader, message by message.

Every message of ``lift`` and ``relays-cooperative`` is checked against its channel's schema
(JSON Schema with ``jsonschema``, Foxglove's protobuf types with their own descriptors),
stamped in sim time on the ``.tlog`` epoch, and compared with the run's CSVs and tlog.
"""

from __future__ import annotations

import collections
import csv
import json
from pathlib import Path

import pytest

from bus_helpers import deterministic
from conftest import read_summary, run_cli
from foxglove_helpers import decode, stamp_ns

# one worker reads the module's runs (pytest-xdist would make the module fixture once per worker)
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("recording-runs")]

mcap_reader = pytest.importorskip("mcap.reader")

DURATION = "6"  # s simulated of lift: take-off and the start of the manoeuvre
RELAYS_DURATION = "2"  # s of relays-cooperative: seven vehicles, the channel, the learners
STEP_NS = 10_000_000


def _run(out: Path, scenario: str, duration: str, *extra: str) -> None:
    result = run_cli("run", scenario, "--out", str(out), "--no-progress", "--duration", duration, *extra,
                     timeout=240)
    assert result.returncode == 0, result.stderr


def _files(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.suffix in (".csv", ".tlog", ".toml")}


@pytest.fixture(scope="module")
def runs(tmp_path_factory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("record")
    folders = {"plain": root / "plain", "mcap": root / "mcap", "in-process": root / "in-process",
               "relays": root / "relays"}
    _run(folders["plain"], "lift", DURATION)
    _run(folders["mcap"], "lift", DURATION, "--record", "mcap")
    _run(folders["in-process"], "lift", DURATION, "--record", "mcap", "--in-process")
    _run(folders["relays"], "relays-cooperative", RELAYS_DURATION, "--record", "mcap", "--in-process")
    return folders


def _read(path: Path):
    with open(path, "rb") as stream:
        reader = mcap_reader.make_reader(stream)
        summary = reader.get_summary()
        messages = list(reader.iter_messages())
    return summary, messages


def _decoded(path: Path) -> dict[str, list[tuple[int, dict]]]:
    """Every message by topic as (log time, value), each checked against its schema."""
    _, messages = _read(path)
    out = collections.defaultdict(list)
    for schema, channel, message in messages:
        try:
            value = decode(schema.name, schema.encoding, schema.data, channel.message_encoding, message.data)
        except Exception as exc:  # name the message that does not conform
            raise AssertionError(f"{channel.topic} at {message.log_time}: {exc}") from exc
        out[channel.topic].append((message.log_time, value))
    return out


def test_recording_changes_no_other_output(runs):
    assert not (runs["plain"] / "run.mcap").exists()
    assert _files(runs["plain"]) == _files(runs["mcap"])
    assert deterministic(read_summary(runs["plain"])) == deterministic(read_summary(runs["mcap"]))


@pytest.mark.parametrize("run", ["mcap", "relays"])
def test_every_message_conforms_to_its_channels_schema(runs, run):
    """Foxglove reads it whole: JSON or protobuf only, every schema real, every message valid."""
    summary, _ = _read(runs[run] / "run.mcap")
    for channel in summary.channels.values():
        schema = summary.schemas[channel.schema_id]
        assert (channel.message_encoding, schema.encoding) in (("json", "jsonschema"), ("protobuf", "protobuf")), \
            channel.topic
        assert schema.name and schema.data, channel.topic
    topics = _decoded(runs[run] / "run.mcap")
    assert sum(map(len, topics.values())) == summary.statistics.message_count
    assert not [t for t in topics if t.startswith("/unreadable/")]
    counts = {t: len(v) for t, v in topics.items()}
    steps = read_summary(runs[run])["steps"]
    if run == "mcap":
        for topic in ("/bus/state/quad1", "/bus/mocap/quad1", "/pose/quad1", "/tf"):
            assert counts[topic] == steps, topic
        # the mission's setpoint every step from the first mocap on; the vehicle's telemetry
        assert counts["/mavlink/1/in/SET_ATTITUDE_TARGET"] >= steps - 5
        assert {"/mavlink/1/out/HEARTBEAT", "/mavlink/1/out/HIGHRES_IMU", "/mavlink/1/out/COMMAND_ACK",
                "/mavlink/1/in/COMMAND_LONG", "/bus/mission/lift/state", "/scene"} <= set(counts)
        assert not [t for t in counts if t.startswith("/bus/mav/")]  # MAVLink only decoded
    else:
        nodes = ("base", "relays-0", "relays-1", "relays-2", "sensors-0", "sensors-3")
        for topic in ("/bus/net/graph", *(f"/bus/net/rss/{n}" for n in nodes), *(f"/pose/{n}" for n in nodes)):
            assert counts[topic] >= steps - 2, topic
        links = [e for _, update in topics["/scene"] for e in update.get("entities", []) if e["id"] == "net/graph"]
        drawn = [e for e in links if e.get("lines")]
        assert drawn, "no connectivity link drawn"
        line = drawn[-1]["lines"][0]
        assert line["type"] == "LINE_LIST" and len(line["points"]) == len(line["colors"]) >= 2
        # the monitor's world: fig_3_5's obstacles and targets, from step 0 on
        world = [e["id"] for _, update in topics["/scene"][:50] for e in update.get("entities", [])
                 if e["id"].startswith("mission/monitor/state/")]
        assert {"mission/monitor/state/o1", "mission/monitor/state/o4", "mission/monitor/state/tau1"} <= set(world)


def test_log_time_is_sim_time_on_the_tlog_epoch(runs):
    from vehicles.mav.config import DEFAULT_EPOCH_US

    summary, messages = _read(runs["mcap"] / "run.mcap")
    steps = read_summary(runs["mcap"])["steps"]
    epoch_ns = DEFAULT_EPOCH_US * 1000
    assert summary.statistics.message_start_time >= epoch_ns  # 2024-01-01, as the tlog
    assert summary.statistics.message_end_time == epoch_ns + steps * STEP_NS
    for _, channel, message in messages:
        assert message.log_time == message.publish_time and (message.log_time - epoch_ns) % 1000 == 0


def test_vehicle_poses_and_load_equal_the_csv(runs):
    from vehicles.mav.config import DEFAULT_EPOCH_US

    topics = _decoded(runs["mcap"] / "run.mcap")
    poses, loads = {}, {}
    for log_time, pose in topics["/pose/quad1"]:
        assert pose["frame_id"] == "world" and stamp_ns(pose["timestamp"]) == log_time
        poses[log_time] = pose["pose"]["position"]
    for log_time, update in topics["/scene"]:
        for entity in update["entities"]:
            if entity["id"] == "quad1/load":
                loads[log_time] = entity["spheres"][0]["pose"]["position"]
                cable = entity["lines"][0]["points"]
                assert len(cable) == 2 and cable[1] == loads[log_time]
    rows = list(csv.DictReader(open(runs["mcap"] / "quad1.csv")))
    assert len(rows) == len(poses) == len(loads) > 500
    xyz = ("x", "y", "z")
    for row in rows:
        t_ns = DEFAULT_EPOCH_US * 1000 + round(float(row["t_s"]) * 1e9)
        assert [poses[t_ns].get(c, 0.0) for c in xyz] == [float(row[f"{c}_m"]) for c in xyz], row["t_s"]
        assert [loads[t_ns].get(c, 0.0) for c in xyz] == [float(row[f"load_{c}_m"]) for c in xyz], row["t_s"]


def test_mission_state_is_the_lift_csv(runs):
    """lift's reference, mode and mass estimate, live: the row of lift.csv at the same sim time."""
    from vehicles.mav.config import DEFAULT_EPOCH_US

    states = _decoded(runs["mcap"] / "run.mcap")["/bus/mission/lift/state"]
    rows = list(csv.DictReader(open(runs["mcap"] / "lift.csv")))
    assert len(states) == len(rows) > 100
    modes = {"0": "SETUP", "1": "PULL", "2": "RAISE"}
    phases = {"1": "TAKEOFF", "2": "LIFT"}
    for (log_time, state), row in zip(states, rows):
        assert state["t_us"] == round(float(row["t_s"]) * 1e6)
        assert log_time == DEFAULT_EPOCH_US * 1000 + state["t_us"] * 1000 + STEP_NS  # the step that received it
        assert state["mode"] == f"{phases[row['phase']]}/{modes[row['mode']]}"
        assert state["points"]["reference"] == [float(row[c]) for c in ("x_ref_m", "y_ref_m", "z_ref_m")]
        for column in ("x_ref_m", "z_ref_m", "vz_ref_mps", "load_mass_used_kg", "thrust_cmd_n"):
            assert state["values"][column] == float(row[column]), column
        estimate = state["values"]["mass_estimate_kg"]
        assert (estimate is None and row["mass_estimate_kg"] == "nan") or estimate == float(row["mass_estimate_kg"])
    assert {s["mode"] for _, s in states} >= {"TAKEOFF/SETUP", "LIFT/SETUP"}


def test_recording_is_the_same_on_both_buses(runs):
    """Simulated time stamps only: the multi-process and in-process recordings are one file."""
    assert (runs["mcap"] / "run.mcap").read_bytes() == (runs["in-process"] / "run.mcap").read_bytes()


def test_mavlink_channels_hold_the_tlog(runs):
    """Every frame quad1 sent (mav/1/out) and received (mav/1/in) is in quad1.tlog at the step
    that received it, and in the recording's /mavlink/1/... channels decoded, at the same time."""
    from pymavlink import mavutil

    from bridge.foxglove_channels import mavlink_json
    from vehicles.mav.config import DEFAULT_EPOCH_US

    topics = _decoded(runs["mcap"] / "run.mcap")
    stop_us = read_summary(runs["mcap"])["steps"] * 10_000
    recorded = []
    for topic, values in topics.items():
        if topic.startswith(("/mavlink/1/in/", "/mavlink/1/out/")):
            # what arrives at the stop step is never handled, so never logged
            recorded += [(t // 1000 - DEFAULT_EPOCH_US, json.dumps(v, sort_keys=True)) for t, v in values
                         if not (topic.startswith("/mavlink/1/in/") and t // 1000 - DEFAULT_EPOCH_US == stop_us)]
    log = mavutil.mavlink_connection(str(runs["mcap"] / "quad1.tlog"))
    logged = []
    while (msg := log.recv_match()) is not None:
        logged.append((round(msg._timestamp * 1e6) - DEFAULT_EPOCH_US, json.dumps(mavlink_json(msg), sort_keys=True)))
    assert len(logged) > 1000
    assert sorted(logged) == sorted(recorded)
