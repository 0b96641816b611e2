"""``skyground run ... --record mcap``: run.mcap read back with the mcap reader."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

from bus_helpers import deterministic
from conftest import read_summary, run_cli

pytestmark = pytest.mark.slow

mcap_reader = pytest.importorskip("mcap.reader")

DURATION = "6"  # s simulated of lift: take-off and the start of the manoeuvre


def _run(out: Path, *extra: str) -> None:
    result = run_cli("run", "lift", "--out", str(out), "--no-progress", "--duration", DURATION, *extra, timeout=240)
    assert result.returncode == 0, result.stderr


def _files(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.suffix in (".csv", ".tlog", ".toml")}


@pytest.fixture(scope="module")
def runs(tmp_path_factory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("record")
    folders = {"plain": root / "plain", "mcap": root / "mcap", "in-process": root / "in-process"}
    _run(folders["plain"])
    _run(folders["mcap"], "--record", "mcap")
    _run(folders["in-process"], "--record", "mcap", "--in-process")
    return folders


def _read(path: Path):
    with open(path, "rb") as stream:
        reader = mcap_reader.make_reader(stream)
        summary = reader.get_summary()
        messages = [(schema, channel, message) for schema, channel, message in reader.iter_messages()]
    return summary, messages


def test_recording_changes_no_other_output(runs):
    assert not (runs["plain"] / "run.mcap").exists()
    assert _files(runs["plain"]) == _files(runs["mcap"])
    assert deterministic(read_summary(runs["plain"])) == deterministic(read_summary(runs["mcap"]))


def test_every_channel_has_a_schema_and_every_bus_message_is_there(runs):
    summary, messages = _read(runs["mcap"] / "run.mcap")
    assert summary.channels
    for channel in summary.channels.values():
        assert channel.schema_id in summary.schemas, channel.topic
        schema = summary.schemas[channel.schema_id]
        assert schema.name and schema.data, channel.topic
    topics = {c.topic: c for c in summary.channels.values()}
    steps = read_summary(runs["mcap"])["steps"]
    counts = summary.statistics.channel_message_counts
    # lift's bus: the vehicle's state, mocap and MAVLink out, the mission's MAVLink in, one a step
    for key in ("state/quad1", "mocap/quad1", "mav/1/out", "mav/1/in"):
        assert counts[topics[f"/bus/{key}"].id] == steps, key
    assert summary.schemas[topics["/bus/state/quad1"].schema_id].name == "bridge.schemas.state.v1"
    for name in ("foxglove.FrameTransform", "foxglove.PoseInFrame", "foxglove.SceneUpdate"):
        assert any(s.name == name and s.encoding == "jsonschema" for s in summary.schemas.values()), name
    times = [m.log_time for _, _, m in messages]
    assert times == sorted(times) and times[-1] <= steps * 10_000_000


def test_vehicle_poses_and_load_equal_the_csv(runs):
    _, messages = _read(runs["mcap"] / "run.mcap")
    poses, loads = {}, {}
    for _, channel, message in messages:
        if channel.topic == "/pose/quad1":
            pose = json.loads(message.data)
            assert pose["frame_id"] == "world"
            stamp = pose["timestamp"]
            assert stamp["sec"] * 10**9 + stamp["nsec"] == message.log_time
            poses[message.log_time] = pose["pose"]["position"]
        elif channel.topic == "/scene":
            for entity in json.loads(message.data)["entities"]:
                if entity["id"] == "quad1/load":
                    loads[message.log_time] = entity["spheres"][0]["pose"]["position"]
                    cable = entity["lines"][0]["points"]
                    assert len(cable) == 2 and cable[1] == loads[message.log_time]
    rows = list(csv.DictReader(open(runs["mcap"] / "quad1.csv")))
    assert len(rows) == len(poses) == len(loads) > 500
    for row in rows:
        t_ns = round(float(row["t_s"]) * 1e9)
        assert poses[t_ns] == {"x": float(row["x_m"]), "y": float(row["y_m"]), "z": float(row["z_m"])}, row["t_s"]
        assert loads[t_ns] == {"x": float(row["load_x_m"]), "y": float(row["load_y_m"]),
                               "z": float(row["load_z_m"])}, row["t_s"]


def test_recording_is_the_same_on_both_buses(runs):
    """Simulated time stamps only: the multi-process and in-process recordings are one file."""
    assert (runs["mcap"] / "run.mcap").read_bytes() == (runs["in-process"] / "run.mcap").read_bytes()


def test_tlog_holds_what_the_vehicle_received_too(runs):
    """Every frame that reached quad1 on mav/1/in is in quad1.tlog, at the step that received
    it, and so is every frame it sent on mav/1/out, as MAVProxy's tlog holds both."""
    from pymavlink import mavutil
    from pymavlink.dialects.v20 import common

    from vehicles.mav.config import DEFAULT_EPOCH_US

    _, messages = _read(runs["mcap"] / "run.mcap")
    stop_us = read_summary(runs["mcap"])["steps"] * 10_000
    expected = []
    for key in ("/bus/mav/1/in", "/bus/mav/1/out"):
        parser = common.MAVLink(None)
        for _, channel, message in messages:
            if channel.topic == key:
                # out: stamped with the time its state holds for, which is when the bus
                # delivers it; in: what arrives at the stop step is never handled, not logged
                t_us = message.log_time // 1000
                if key.endswith("in") and t_us == stop_us:
                    continue
                expected += [(t_us, bytes(m.get_msgbuf())) for m in parser.parse_buffer(message.data) or []]
    log = mavutil.mavlink_connection(str(runs["mcap"] / "quad1.tlog"))
    logged = []
    while (msg := log.recv_match()) is not None:
        logged.append((round(msg._timestamp * 1e6) - DEFAULT_EPOCH_US, bytes(msg.get_msgbuf())))
    received = [frame for frame in expected if frame[1][5] != 1]  # source system: the mission's
    assert len(received) > 500  # SET_ATTITUDE_TARGET every step and the commands
    assert sorted(logged) == sorted(expected)
