"""A QGroundControl plan flown in Mission mode, over real UDP, by pymavlink.

The ground station replays what QGroundControl does with a PX4 vehicle: on connect it
downloads the mission, fence and rally plans (MISSION_REQUEST_LIST, MISSION_COUNT 0,
MISSION_ACK); "Upload" sends MISSION_COUNT, answers every MISSION_REQUEST_INT with that
MISSION_ITEM_INT and waits for MISSION_ACK; "Start mission" arms and sends
MAV_CMD_MISSION_START. The plan: takeoff to 3 m, four waypoints of a 4 m square (each
with a 0.3 m acceptance radius, QGC's per-item "Acceptance radius"), land. The vehicle's
ground-truth CSV must pass within 0.5 m of every waypoint in order, then stand on the
ground disarmed at the last one; MISSION_ITEM_REACHED must come for every item in order.

Heading (PX4's default MPC_YAW_MODE 0, the items' param4 NaN as QGC sends them): the nose
turns toward the waypoint at no more than MPC_YAWRAUTO_MAX (45 deg/s). The 4 m legs are
flown in 1.5 s, shorter than the 2 s a 90 deg corner takes, so a second plan of 25 m legs
checks that after each corner (2 s of setpoint turn plus three time constants of the heading
loop, 1/MC_YAW_P) the nose points at the waypoint within HEADING_TOL_DEG until the last
metre, where the bearing is no longer defined by the leg.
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

pytestmark = [pytest.mark.slow, pytest.mark.usefixtures("no_leftover_processes")]

HOME = HomeConfig(35.0844, -106.6504, 1619.0)  # px4_defaults.toml
ALT_M = 3.0
SQUARE = [(4.0, 0.0), (4.0, 4.0), (0.0, 4.0), (0.0, 0.0)]  # ENU east, north, m
LONG_SQUARE = [(25.0, 0.0), (25.0, 25.0), (0.0, 25.0), (0.0, 0.0)]  # legs long enough to turn and fly aligned
RELATIVE = mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
YAW_RATE_MAX = math.radians(45.0)  # MPC_YAWRAUTO_MAX
MC_YAW_P = 2.8  # 1/s, heading loop gain
TURN_S = math.radians(90.0) / YAW_RATE_MAX + 3.0 / MC_YAW_P  # setpoint turn, then 3 time constants
# the corner overshoot leaves up to 0.4 m of cross-track offset, whose bearing the heading
# follows at the rate limit; measured at most 2.8 deg
HEADING_TOL_DEG = 4.0
NEAR_WAYPOINT_M = 2.0  # NAV_ACC_RAD: closer, a few cm of cross-track error swing the bearing by degrees
BRAKING_M = 1.0  # within this of a waypoint the vehicle brakes hard and its tilted Euler heading moves
# the setpoint turns at MPC_YAWRAUTO_MAX exactly (test_mav_mission); the vehicle's heading may
# read up to 15 % more: the FCU's yaw-rate loop overshoots the start of a turn, and the Euler
# heading of a body pitched 15 deg while it speeds up reads 1/cos(15 deg) = 3.5 % more (measured 49.3 deg/s)
YAW_RATE_TOL = 1.15


def _item(seq: int, command: int, east: float, north: float, alt: float, param2: float = 0.0):
    lat, lon, _ = geodetic_from_enu(np.array([east, north, 0.0]), HOME)
    return mavlink.MAVLink_mission_item_int_message(
        1, 1, seq, RELATIVE, command, 0, 1, 0.0, param2, 0.0, math.nan,
        int(round(lat * 1e7)), int(round(lon * 1e7)), alt, mavlink.MAV_MISSION_TYPE_MISSION)


def plan(square=SQUARE) -> list:
    items = [_item(0, mavlink.MAV_CMD_NAV_TAKEOFF, 0.0, 0.0, ALT_M)]
    items += [_item(i + 1, mavlink.MAV_CMD_NAV_WAYPOINT, e, n, ALT_M, 0.3) for i, (e, n) in enumerate(square)]
    items.append(_item(5, mavlink.MAV_CMD_NAV_LAND, *square[-1], 0.0))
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


def _leg_heading_errors_deg(t_s: np.ndarray, track: np.ndarray, yaw: np.ndarray, square) -> list[float]:
    """Per leg: the largest |heading - bearing to its waypoint| (deg), from TURN_S after the
    leg starts (the previous waypoint reached within 0.3 m; the first leg: at 3 m) until
    NEAR_WAYPOINT_M from the waypoint."""
    start = int(np.flatnonzero(track[:, 2] > ALT_M - 0.2)[0])
    errors = []
    for east, north in square:
        offset = np.array([east, north]) - track[:, :2]
        distance = np.linalg.norm(offset, axis=1)
        end = start + int(np.flatnonzero(distance[start:] < 0.3)[0])
        window = [i for i in range(start, end) if t_s[i] >= t_s[start] + TURN_S and distance[i] > NEAR_WAYPOINT_M]
        assert window, f"no aligned part on the leg to {(east, north)}"
        bearing = np.arctan2(offset[window, 1], offset[window, 0])
        errors.append(float(np.degrees(np.abs(np.angle(np.exp(1j * (yaw[window] - bearing))))).max()))
        start = end
    return errors


def _yaw_rate_away_from_waypoints(t_s: np.ndarray, track: np.ndarray, yaw: np.ndarray, square) -> float:
    """Largest |heading rate| (rad/s) farther than BRAKING_M from every waypoint and home."""
    rate = np.abs(np.diff(yaw) / np.diff(t_s))
    near = np.min([np.linalg.norm(track[:-1, :2] - np.array(p), axis=1) for p in [(0.0, 0.0), *square]], axis=0)
    return float(rate[near > BRAKING_M].max())


RTF = 4.0  # paced, so the ground station's wall-clock waits stay meaningful; no claim needs real time


def _fly(tmp_path, items: list, duration_s: float, check_download: bool):
    """Run a quadrotor, upload ``items`` as QGC does, start the mission; (out, reached, disarmed)."""
    ports = free_ports()
    scenario = write_scenario(tmp_path / "mission.toml", [
        ("quad1", "vehicles.quadrotor_participant",
         {"system_id": 1, "position": [0.0, 0.0, 0.0], "yaw_deg": 90.0}),
        ("udp", "bridge.mavlink_udp", {"vehicles": [1], **ports.params()}),
    ], duration_s=duration_s, rtf=RTF)
    out = tmp_path / "run"
    reached: list[int] = []
    with GroundStation(ports.gcs_remote) as gcs:
        proc = start_run(scenario, out)
        try:
            gcs.wait_for("HEARTBEAT", 30.0, lambda m: m.get_srcSystem() == 1)
            if check_download:
                for mission_type in (0, 1, 2):  # QGC's initial plan load: all empty
                    assert download(gcs, mission_type) == []
            assert upload(gcs, items) == mavlink.MAV_MISSION_ACCEPTED
            if check_download:
                back = download(gcs)
                assert [(m.seq, m.command, m.x, m.y, m.z) for m in back] == \
                    [(m.seq, m.command, m.x, m.y, m.z) for m in items]
            assert gcs.command(1, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1.0) == 0
            assert gcs.command(1, mavlink.MAV_CMD_MISSION_START, 0.0, 0.0) == 0
            end = time.monotonic() + duration_s / RTF + 15.0
            disarmed_after_landing = False
            last = items[-1].seq
            while time.monotonic() < end and not disarmed_after_landing:
                gcs.poll(0.05)
                msg = gcs.last.pop("MISSION_ITEM_REACHED", None)
                if msg is not None and (not reached or reached[-1] != msg.seq):
                    reached.append(msg.seq)
                hb = gcs.last.get("HEARTBEAT")
                disarmed_after_landing = last in reached and hb is not None and not is_armed(hb)
        finally:
            rc = finish_run(proc)
    assert rc == 0, (out.parent / "run.log").read_text()[-2000:]
    vehicle = read_summary(out)["participants"]["quad1"]["vehicles"]["quad1"]
    assert vehicle["mavlink"]["internal_errors"] == 0
    return out, reached, disarmed_after_landing


def _track(out):
    rows = read_csv(out / "quad1.csv")
    times = sorted(rows)
    track = np.array([[rows[t]["x_m"], rows[t]["y_m"], rows[t]["z_m"]] for t in times])
    t_s = np.array(times, dtype=float) * 1e-3
    return t_s, track, np.unwrap([rows[t]["yaw_rad"] for t in times])


def test_qgc_plan_upload_then_mission_flies_every_waypoint_in_order_and_lands(tmp_path):
    out, reached, disarmed_after_landing = _fly(tmp_path, plan(), 45.0, check_download=True)
    assert reached == [0, 1, 2, 3, 4, 5], reached
    assert disarmed_after_landing, "not disarmed after the land item"
    t_s, track, yaw = _track(out)
    start, closest = 0, []
    for east, north in SQUARE:
        d = np.linalg.norm(track[start:] - np.array([east, north, ALT_M]), axis=1)
        inside = np.flatnonzero(d < 0.5)
        assert inside.size, f"never within 0.5 m of waypoint {(east, north)} (closest {d.min():.3f} m)"
        start += int(inside[0])
        closest.append(float(d.min()))
    final = track[-1]
    assert math.hypot(final[0] - SQUARE[-1][0], final[1] - SQUARE[-1][1]) < 0.3 and final[2] < 0.05
    print("closest approach per waypoint, m:", [round(c, 3) for c in closest])
    rate = _yaw_rate_away_from_waypoints(t_s, track, yaw, SQUARE)
    print(f"max yaw rate {math.degrees(rate):.1f} deg/s")
    assert rate < YAW_RATE_TOL * YAW_RATE_MAX  # the heading turns at MPC_YAWRAUTO_MAX


def test_mission_heading_points_at_each_waypoint_after_the_turn(tmp_path):
    out, reached, _ = _fly(tmp_path, plan(LONG_SQUARE), 70.0, check_download=False)
    assert reached == [0, 1, 2, 3, 4, 5], reached
    t_s, track, yaw = _track(out)
    errors = _leg_heading_errors_deg(t_s, track, yaw, LONG_SQUARE)
    print("largest heading error per leg after the turn, deg:", [round(e, 2) for e in errors])
    assert max(errors) < HEADING_TOL_DEG, errors
    rate = _yaw_rate_away_from_waypoints(t_s, track, yaw, LONG_SQUARE)
    print(f"max yaw rate {math.degrees(rate):.1f} deg/s")
    assert rate < YAW_RATE_TOL * YAW_RATE_MAX
