"""MAVSDK 4.x flies the quadrotor by position and velocity, goes to a location and
returns home, on a real-time run over UDP (mavsdk_server inside the native binding).

Offboard.set_position_ned and a user velocity loop on Offboard.set_velocity_ned each bring
the vehicle to a point within 0.2 m (ground-truth CSV); Action.goto_location (DO_REPOSITION)
holds it within 0.2 m of a global point, facing the yaw it was given: MAVSDK puts the yaw in
param4 in radians (the tlog's COMMAND_INT), PX4's navigator takes it as radians, and so does
the vehicle (heading within 2 deg); Action.return_to_launch (after
set_return_to_launch_altitude) lands it at home and it disarms.
"""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from pymavlink import mavutil

from conftest import read_summary
from test_gcs_common import finish_run, free_ports, mavsdk_autopilot, read_csv, start_run, write_scenario
from vehicles.mav.config import HomeConfig
from vehicles.mav.telemetry import geodetic_from_enu

pytestmark = [pytest.mark.slow, pytest.mark.usefixtures("no_leftover_processes")]

HOME = HomeConfig(35.0844, -106.6504, 1619.0)  # px4_defaults.toml
POSITION_NED = (2.0, 1.0, -2.0)
VELOCITY_GOAL_NED = (-1.0, 2.5, -2.5)
GOTO_ENU = (3.0, -1.0, 3.0)
GOTO_YAW_DEG = 135.0  # MAVSDK: degrees, clockwise from north
HEADING_TOL_DEG = 2.0  # the hold controller settles the heading exactly; 2 deg covers attitude noise


def _ned(telemetry) -> np.ndarray:
    p = telemetry.position_velocity_ned().position
    return np.array([p.north_m, p.east_m, p.down_m])


def _wait_near(telemetry, goal, tol: float, timeout_s: float) -> float:
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        err = float(np.linalg.norm(_ned(telemetry) - np.asarray(goal)))
        if err < tol:
            return err
        time.sleep(0.05)
    raise AssertionError(f"not within {tol} m of {goal} (at {_ned(telemetry)})")


def _truth_ned(rows: dict, t_ms: int) -> np.ndarray:
    row = rows[t_ms]
    return np.array([row["y_m"], row["x_m"], -row["z_m"]])


def _received_reposition(tlog):
    """The DO_REPOSITION COMMAND_INT the vehicle received (the tlog holds both directions)."""
    log = mavutil.mavlink_connection(str(tlog))
    while (msg := log.recv_match(type="COMMAND_INT")) is not None:
        if msg.command == mavutil.mavlink.MAV_CMD_DO_REPOSITION:
            return msg
    raise AssertionError("no DO_REPOSITION COMMAND_INT in the tlog")


def test_mavsdk_position_velocity_goto_and_return(tmp_path):
    mavsdk = pytest.importorskip("mavsdk", minversion="4")
    from mavsdk.plugins.action import Action
    from mavsdk.plugins.offboard import Offboard, PositionNedYaw, VelocityNedYaw
    from mavsdk.plugins.telemetry import FlightMode, Telemetry

    ports = free_ports()
    scenario = write_scenario(tmp_path / "sdk.toml", [
        ("quad1", "vehicles.quadrotor_participant",
         {"system_id": 1, "position": [0.0, 0.0, 0.0], "yaw_deg": 90.0}),
        ("udp", "bridge.mavlink_udp", {"vehicles": [1], **ports.params()}),
    ], duration_s=70.0, rtf=2.0)
    out = tmp_path / "run"
    sdk = mavsdk.Mavsdk(mavsdk.Configuration.create_with_component_type(
        mavsdk.ComponentType.GROUND_STATION))
    marks: dict[str, float] = {}
    proc = start_run(scenario, out)
    try:
        system = mavsdk_autopilot(sdk, ports.api_remote)
        action, offboard, telemetry = Action(system), Offboard(system), Telemetry(system)
        telemetry.set_rate_position_velocity_ned(20.0)
        action.arm()
        offboard.set_position_ned(PositionNedYaw(0.0, 0.0, 0.0, 0.0))
        offboard.start()
        offboard.set_position_ned(PositionNedYaw(*POSITION_NED, 0.0))
        _wait_near(telemetry, POSITION_NED, 0.05, 30.0)
        time.sleep(1.0)
        marks["position_err"] = float(np.linalg.norm(_ned(telemetry) - POSITION_NED))
        assert telemetry.flight_mode() == FlightMode.OFFBOARD

        # a user's velocity loop: v = 0.8 * error, at most 1 m/s, 20 Hz
        end = time.monotonic() + 30.0
        while time.monotonic() < end:
            err = np.asarray(VELOCITY_GOAL_NED) - _ned(telemetry)
            if np.linalg.norm(err) < 0.05:
                break
            v = 0.8 * err
            v *= min(1.0, 1.0 / max(np.linalg.norm(v), 1e-9))
            offboard.set_velocity_ned(VelocityNedYaw(*v.tolist(), 0.0))
            time.sleep(0.05)
        offboard.set_velocity_ned(VelocityNedYaw(0.0, 0.0, 0.0, 0.0))
        time.sleep(1.0)
        marks["velocity_err"] = float(np.linalg.norm(_ned(telemetry) - VELOCITY_GOAL_NED))
        offboard.stop()

        lat, lon, alt = geodetic_from_enu(np.array(GOTO_ENU), HOME)
        action.goto_location(lat, lon, alt, GOTO_YAW_DEG)
        goto_ned = (GOTO_ENU[1], GOTO_ENU[0], -GOTO_ENU[2])
        _wait_near(telemetry, goto_ned, 0.05, 30.0)
        time.sleep(1.0)
        marks["goto_err"] = float(np.linalg.norm(_ned(telemetry) - goto_ned))
        marks["goto_heading_deg"] = float(telemetry.heading().heading_deg)
        assert telemetry.flight_mode() == FlightMode.HOLD

        action.set_return_to_launch_altitude(4.0)
        action.return_to_launch()
        time.sleep(1.0)
        assert telemetry.flight_mode() == FlightMode.RETURN_TO_LAUNCH
        end = time.monotonic() + 40.0
        while time.monotonic() < end and telemetry.armed():
            time.sleep(0.1)
        assert not telemetry.armed(), "not disarmed after Return"
    finally:
        sdk.destroy()
        rc = finish_run(proc, timeout_s=90.0)
    assert rc == 0, (out.parent / "run.log").read_text()[-2000:]
    print({k: round(v, 4) for k, v in marks.items() if isinstance(v, float)})
    assert marks["position_err"] < 0.2 and marks["velocity_err"] < 0.2 and marks["goto_err"] < 0.2
    heading_err = (marks["goto_heading_deg"] - GOTO_YAW_DEG + 180.0) % 360.0 - 180.0
    assert abs(heading_err) < HEADING_TOL_DEG, marks["goto_heading_deg"]
    reposition = _received_reposition(out / "quad1.tlog")
    print(f"DO_REPOSITION from MAVSDK: frame {reposition.frame} param2 {reposition.param2} "
          f"param4 {reposition.param4:.6f} (yaw {GOTO_YAW_DEG} deg)")
    assert reposition.param4 == pytest.approx(math.radians(GOTO_YAW_DEG), abs=1e-6)  # radians on the wire
    rows = read_csv(out / "quad1.csv")
    last = max(rows)
    final = _truth_ned(rows, last)
    assert math.hypot(final[0], final[1]) < 0.3 and abs(final[2]) < 0.05, final
    assert max(-_truth_ned(rows, t)[2] for t in rows) > 3.9  # climbed to the return altitude
    vehicle = read_summary(out)["participants"]["quad1"]["vehicles"]["quad1"]
    assert vehicle["mavlink"]["internal_errors"] == 0
