"""Issue 17: a QGroundControl plan flown in Mission mode, over real UDP, by pymavlink.

The ground station replays what QGroundControl does with a PX4 vehicle: on connect it
downloads the mission, fence and rally plans (MISSION_REQUEST_LIST, MISSION_COUNT 0,
MISSION_ACK); "Upload" sends MISSION_COUNT, answers every MISSION_REQUEST_INT with that
MISSION_ITEM_INT and waits for MISSION_ACK; "Start mission" arms and sends
MAV_CMD_MISSION_START. The plan: takeoff to 3 m, four waypoints of a 4 m square (each
with a 0.3 m acceptance radius, QGC's per-item "Acceptance radius"), land. The vehicle's
ground-truth CSV must pass within 0.5 m of every waypoint in order, then stand on the
ground disarmed at the last one; MISSION_ITEM_REACHED must come for every item in order.
"""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink

from conftest import read_summary
from test_gcs_common import (GroundStation, finish_run, free_ports, is_armed, read_csv,
                             start_run, write_scenario)
from vehicles.mav.config import HomeConfig
from vehicles.mav.telemetry import geodetic_from_enu

pytestmark = pytest.mark.usefixtures("no_leftover_processes")

HOME = HomeConfig(35.0844, -106.6504, 1619.0)  # px4_defaults.toml
ALT_M = 3.0
SQUARE = [(4.0, 0.0), (4.0, 4.0), (0.0, 4.0), (0.0, 0.0)]  # ENU east, north, m
RELATIVE = mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT


def _item(seq: int, command: int, east: float, north: float, alt: float, param2: float = 0.0):
    lat, lon, _ = geodetic_from_enu(np.array([east, north, 0.0]), HOME)
    return mavlink.MAVLink_mission_item_int_message(
        1, 1, seq, RELATIVE, command, 0, 1, 0.0, param2, 0.0, math.nan,
        int(round(lat * 1e7)), int(round(lon * 1e7)), alt, mavlink.MAV_MISSION_TYPE_MISSION)


def plan() -> list:
    items = [_item(0, mavlink.MAV_CMD_NAV_TAKEOFF, 0.0, 0.0, ALT_M)]
    items += [_item(i + 1, mavlink.MAV_CMD_NAV_WAYPOINT, e, n, ALT_M, 0.3) for i, (e, n) in enumerate(SQUARE)]
    items.append(_item(5, mavlink.MAV_CMD_NAV_LAND, *SQUARE[-1], 0.0))
    return items


def _exchange(gcs: GroundStation, msg, kind: str, timeout_s: float = 3.0, predicate=lambda m: True):
    """Send ``msg`` and wait for the answer ``kind``, resending like QGC (its 1.5 s retry)."""
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        gcs.send(msg)
        try:
            return gcs.wait_for(kind, min(1.5, end - time.monotonic()), predicate)
        except AssertionError:
            continue
    raise AssertionError(f"no {kind} after {msg.get_type()}")


def upload(gcs: GroundStation, items: list) -> int:
    """QGC's upload: MISSION_COUNT, then each MISSION_REQUEST_INT answered; the MISSION_ACK type."""
    gcs.last.pop("MISSION_ACK", None)
    request = _exchange(gcs, mavlink.MAVLink_mission_count_message(1, 1, len(items), 0),
                        "MISSION_REQUEST_INT")
    requested = [request.seq]
    end = time.monotonic() + 10.0
    while time.monotonic() < end:
        seq = requested[-1]
        gcs.send(items[seq])
        gcs.last.pop("MISSION_REQUEST_INT", None)
        gcs.last.pop("MISSION_ACK", None)
        stop = time.monotonic() + 1.5
        while time.monotonic() < stop:
            gcs.poll(0.02)
            if "MISSION_ACK" in gcs.last:
                assert requested == list(range(len(items))), requested
                return int(gcs.last["MISSION_ACK"].type)
            if "MISSION_REQUEST_INT" in gcs.last:
                requested.append(gcs.last["MISSION_REQUEST_INT"].seq)
                break
    raise AssertionError(f"upload did not finish, requests {requested}")


def download(gcs: GroundStation, mission_type: int = 0) -> list:
    count = _exchange(gcs, mavlink.MAVLink_mission_request_list_message(1, 1, mission_type),
                      "MISSION_COUNT").count
    items = [_exchange(gcs, mavlink.MAVLink_mission_request_int_message(1, 1, seq, mission_type),
                       "MISSION_ITEM_INT", predicate=lambda m, s=seq: m.seq == s) for seq in range(count)]
    gcs.send(mavlink.MAVLink_mission_ack_message(1, 1, mavlink.MAV_MISSION_ACCEPTED, mission_type))
    return items


def test_qgc_plan_upload_then_mission_flies_every_waypoint_in_order_and_lands(tmp_path):
    ports = free_ports()
    scenario = write_scenario(tmp_path / "mission.toml", [
        ("quad1", "vehicles.quadrotor_participant",
         {"system_id": 1, "position": [0.0, 0.0, 0.0], "yaw_deg": 90.0}),
        ("udp", "bridge.mavlink_udp", {"vehicles": [1], **ports.params()}),
    ], duration_s=45.0, rtf=2.0)
    out = tmp_path / "run"
    reached: list[int] = []
    with GroundStation(ports.gcs_remote) as gcs:
        proc = start_run(scenario, out)
        try:
            gcs.wait_for("HEARTBEAT", 30.0, lambda m: m.get_srcSystem() == 1)
            for mission_type in (0, 1, 2):  # QGC's initial plan load: all empty
                assert download(gcs, mission_type) == []
            assert upload(gcs, plan()) == mavlink.MAV_MISSION_ACCEPTED
            back = download(gcs)
            assert [(m.seq, m.command, m.x, m.y, m.z) for m in back] == \
                [(m.seq, m.command, m.x, m.y, m.z) for m in plan()]
            assert gcs.command(1, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1.0) == 0
            assert gcs.command(1, mavlink.MAV_CMD_MISSION_START, 0.0, 0.0) == 0
            end = time.monotonic() + 40.0
            disarmed_after_landing = False
            while time.monotonic() < end and not disarmed_after_landing:
                gcs.poll(0.05)
                msg = gcs.last.pop("MISSION_ITEM_REACHED", None)
                if msg is not None and (not reached or reached[-1] != msg.seq):
                    reached.append(msg.seq)
                hb = gcs.last.get("HEARTBEAT")
                disarmed_after_landing = 5 in reached and hb is not None and not is_armed(hb)
        finally:
            rc = finish_run(proc)
    assert rc == 0, (out.parent / "run.log").read_text()[-2000:]
    assert reached == [0, 1, 2, 3, 4, 5], reached
    assert disarmed_after_landing, "not disarmed after the land item"
    rows = read_csv(out / "quad1.csv")
    times = sorted(rows)
    track = np.array([[rows[t]["x_m"], rows[t]["y_m"], rows[t]["z_m"]] for t in times])
    start, closest = 0, []
    for east, north in SQUARE:
        d = np.linalg.norm(track[start:] - np.array([east, north, ALT_M]), axis=1)
        inside = np.flatnonzero(d < 0.5)
        assert inside.size, f"never within 0.5 m of waypoint {(east, north)} (closest {d.min():.3f} m)"
        start += int(inside[0])
        closest.append(float(d.min()))
    final = track[-1]
    assert math.hypot(final[0] - SQUARE[-1][0], final[1] - SQUARE[-1][1]) < 0.3 and final[2] < 0.05
    vehicle = read_summary(out)["participants"]["quad1"]["vehicles"]["quad1"]
    assert vehicle["mavlink"]["internal_errors"] == 0
    print("closest approach per waypoint, m:", [round(c, 3) for c in closest])
