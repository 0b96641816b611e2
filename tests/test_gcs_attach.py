"""Ground tools attach over UDP to a real-time run, fly the vehicle offboard, and
see telemetry equal to ground truth.

Two tools: a pymavlink ground station on the GCS link (what MAVProxy does) and
MAVSDK-Python (native binding, mavsdk >= 4) on the offboard-API link. Each arms the
quadrotor, streams SET_ATTITUDE_TARGET, enters OFFBOARD (DO_SET_MODE base 1, main 6),
and the vehicle climbs. Every LOCAL_POSITION_NED received must equal the vehicle's
ground-truth CSV row of the same sim time (time_boot_ms) to 1 mm after the one ENU->NED
conversion of bridge/geometry/frames.py (LOCAL_POSITION_NED is about the ENU origin = home).
"""

from __future__ import annotations

import json
import threading
import time

import numpy as np
import pytest

from conftest import read_summary
from test_gcs_common import (GroundStation, custom_main_mode, finish_run, free_ports, is_armed, mavsdk_autopilot,
                             read_csv, start_run, write_scenario)
from bridge.geometry import enu_to_ned

pytestmark = [pytest.mark.slow, pytest.mark.usefixtures("no_leftover_processes")]

START_ENU = [0.5, -0.25, 0.0]
HOVER = 0.3617  # MPC_THR_HOVER the participant derives from Table 4.4 (mass / max thrust)
CLIMB_THRUST = 0.42
OFFBOARD = 6


def _scenario(tmp_path, duration_s: float) -> tuple:
    ports = free_ports()
    path = write_scenario(tmp_path / "attach.toml", [
        ("quad1", "vehicles.quadrotor_participant",
         {"system_id": 1, "position": START_ENU, "yaw_deg": 90.0}),
        ("udp", "bridge.mavlink_udp", {"vehicles": [1], **ports.params()}),
    ], duration_s=duration_s, rtf=1.0)
    return path, ports


def _assert_matches_ground_truth(samples: list[tuple[int, tuple, tuple]], csv_rows: dict) -> int:
    """samples = [(time_boot_ms, (x, y, z) NED, (vx, vy, vz) NED)]; returns how many matched."""
    assert samples, "no LOCAL_POSITION_NED received"
    worst = 0.0
    for t_ms, pos_ned, vel_ned in samples:
        row = csv_rows.get(t_ms)
        assert row is not None, f"no ground-truth row at t = {t_ms} ms"
        truth_pos = enu_to_ned(np.array([row["x_m"], row["y_m"], row["z_m"]]))
        truth_vel = enu_to_ned(np.array([row["vx_mps"], row["vy_mps"], row["vz_mps"]]))
        err = max(np.max(np.abs(np.asarray(pos_ned) - truth_pos)),
                  np.max(np.abs(np.asarray(vel_ned) - truth_vel)))
        worst = max(worst, err)
    assert worst <= 1e-3, f"telemetry differs from ground truth by {worst:.3g} (m or m/s)"
    return len(samples)


def test_pymavlink_gcs_arms_offboard_climbs_and_telemetry_is_ground_truth(tmp_path):
    scenario, ports = _scenario(tmp_path, duration_s=9.0)
    out = tmp_path / "run"
    with GroundStation(ports.gcs_remote) as gcs:
        proc = start_run(scenario, out)
        try:
            hb = gcs.wait_for("HEARTBEAT", 30.0, lambda m: m.get_srcSystem() == 1)
            assert not is_armed(hb)
            gcs.stream(1, 0.0, 0.3)
            assert gcs.command(1, 400, 1.0) == 0, "ARM refused"
            gcs.stream(1, 0.0, 0.3)
            assert gcs.command(1, 176, 1.0, OFFBOARD) == 0, "OFFBOARD refused"
            z0 = gcs.last["LOCAL_POSITION_NED"].z
            gcs.stream(1, CLIMB_THRUST, 2.5)
            hb = gcs.wait_for("HEARTBEAT", 2.0, lambda m: m.get_srcSystem() == 1)
            assert is_armed(hb) and custom_main_mode(hb) == OFFBOARD
            gcs.stream(1, HOVER, 0.5)
            climbed = z0 - gcs.last["LOCAL_POSITION_NED"].z
        finally:
            rc = finish_run(proc)
        assert rc == 0, (out.parent / "run.log").read_text()[-2000:]
    assert climbed > 0.5, f"climbed only {climbed:.3f} m"
    samples = [(m.time_boot_ms, (m.x, m.y, m.z), (m.vx, m.vy, m.vz)) for m in gcs.local_positions]
    assert _assert_matches_ground_truth(samples, read_csv(out / "quad1.csv")) >= 30
    vehicle = read_summary(out)["participants"]["quad1"]["vehicles"]["quad1"]
    assert vehicle["max_altitude_m"] > 0.5
    assert vehicle["mavlink"]["internal_errors"] == 0


def test_mavsdk_offboard_api_arms_climbs_and_telemetry_is_ground_truth(tmp_path):
    mavsdk = pytest.importorskip("mavsdk", minversion="4")
    from mavsdk.plugins.action import Action
    from mavsdk.plugins.mavlink_direct import MavlinkDirect
    from mavsdk.plugins.offboard import Attitude, Offboard
    from mavsdk.plugins.telemetry import FlightMode, Telemetry

    scenario, ports = _scenario(tmp_path, duration_s=9.0)
    out = tmp_path / "run"
    sdk = mavsdk.Mavsdk(mavsdk.Configuration.create_with_component_type(
        mavsdk.ComponentType.GROUND_STATION))
    received: list[str] = []
    lock = threading.Lock()

    def on_local_position(message, _user_data=None):
        with lock:
            received.append(message.fields_json)

    proc = start_run(scenario, out)
    try:
        system = mavsdk_autopilot(sdk, ports.api_remote)
        action, offboard, telemetry = Action(system), Offboard(system), Telemetry(system)
        direct = MavlinkDirect(system)
        handle = direct.subscribe_message("LOCAL_POSITION_NED", on_local_position)
        action.arm()
        offboard.set_attitude(Attitude(0.0, 0.0, 0.0, 0.0))  # yaw 0 NED = the start heading
        offboard.start()
        offboard.set_attitude(Attitude(0.0, 0.0, 0.0, CLIMB_THRUST))
        time.sleep(2.5)
        assert telemetry.armed() and telemetry.flight_mode() == FlightMode.OFFBOARD
        climbed = -telemetry.position_velocity_ned().position.down_m
        offboard.set_attitude(Attitude(0.0, 0.0, 0.0, HOVER))
        time.sleep(0.5)
        direct.unsubscribe_message(handle)
        offboard.stop()
    finally:
        sdk.destroy()
        rc = finish_run(proc)
    assert rc == 0, (out.parent / "run.log").read_text()[-2000:]
    assert climbed > 0.5, f"climbed only {climbed:.3f} m"
    with lock:
        fields = [json.loads(text) for text in received]
    samples = [(f["time_boot_ms"], (f["x"], f["y"], f["z"]), (f["vx"], f["vy"], f["vz"]))
               for f in fields]
    assert _assert_matches_ground_truth(samples, read_csv(out / "quad1.csv")) >= 20
