"""The .tlog writer: byte-identical, and readable by pymavlink's mavutil and mavlogdump."""

import os
import subprocess
import sys
from pathlib import Path

from pymavlink import mavutil

from conftest import call_in_fresh_interpreter
from vehicles.mav import TlogWriter, VehicleEndpoint, VehicleSnapshot, load_endpoint_config
from vehicles.mav.config import DEFAULT_EPOCH_US


def write_run(path):
    ep = VehicleEndpoint(load_endpoint_config(4, "quadrotor"))
    with TlogWriter(path) as tlog:
        for t in range(0, 3_000_000, 10_000):
            ep.update(t, VehicleSnapshot.at_rest())
            tlog.write_all(t, ep.drain())
        return tlog.records


def test_tlog_reads_back_with_sim_time_stamps(tmp_path):
    path = tmp_path / "vehicle4.tlog"
    records = write_run(path)
    log = mavutil.mavlink_connection(str(path))
    msgs = []
    while (msg := log.recv_match()) is not None:
        msgs.append(msg)
    assert len(msgs) == records > 0
    heartbeats = [m for m in msgs if m.get_type() == "HEARTBEAT"]
    assert [round(m._timestamp * 1e6) - DEFAULT_EPOCH_US for m in heartbeats] == [0, 1_000_000,
                                                                                2_000_000]
    assert all(m.get_srcSystem() == 4 for m in msgs)


def tlog_bytes(folder: str) -> bytes:
    path = Path(folder) / "vehicle4.tlog"
    write_run(path)
    return path.read_bytes()


def test_tlog_is_byte_identical_in_another_process(tmp_path):
    (tmp_path / "here").mkdir()
    (tmp_path / "there").mkdir()
    here = tlog_bytes(str(tmp_path / "here"))
    assert here and here == call_in_fresh_interpreter("test_mav_tlog", "tlog_bytes", str(tmp_path / "there"))


def test_mavlogdump_reads_tlog(tmp_path):
    path = tmp_path / "dump.tlog"
    write_run(path)
    tool = os.path.join(os.path.dirname(mavutil.__file__), "tools", "mavlogdump.py")
    out = subprocess.run([sys.executable, tool, "--types", "HEARTBEAT", str(path)],
                         capture_output=True, text=True, timeout=60, check=True).stdout
    assert out.count("HEARTBEAT") == 3 and "custom_mode" in out
