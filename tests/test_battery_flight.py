"""A hovering quadrotor whose battery is cut lands and disarms; without a fault nothing changes.

The flight: the quadrotor participant (physics, endpoint, battery) and a mission played by
this test through the one MAVLink client, in lockstep (what either sends at step k the
other gets at step k+1). The mission arms, goes OFFBOARD and holds 2 m with attitude
setpoints (collective thrust from the altitude error); at FAULT_S the vehicle's battery is
cut to a critical level. With COM_LOW_BAT_ACT = 2 and COM_FAIL_ACT_T = HOLD_S the vehicle
holds, then lands at MPC_LAND_SPEED whatever the mission keeps sending, and disarms
COM_DISARM_LAND after touching down.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink

from bridge.local_bus import LocalBus
from bridge.participant import StepInfo, in_process
from bridge.scenario import parse_scenario
from bridge.schemas.clock import Message
from bridge.schemas.keys import state as state_key
from bridge.schemas.state import BodyState
from vehicles import quadrotor_participant
from vehicles.mav import FlightMode
from vehicles.mav.client import CommandStatus, OffboardHandshake, VehicleClient

STEP_US = 10_000
HOLD_Z_M = 2.0
FAULT_S, CUT_TO = 4.0, 0.06  # below BAT_CRIT_THR 0.07, above BAT_EMERGEN_THR 0.05
HOLD_S = 1.0  # COM_FAIL_ACT_T
LAND_SPEED_MPS, DISARM_AFTER_S = 0.7, 2.0  # MPC_LAND_SPEED, COM_DISARM_LAND (px4_defaults.toml)
# touch-down: the Hold, the descent from HOLD_Z_M at MPC_LAND_SPEED, and 0.5 s to reach that speed
# and settle on the ground; disarmed COM_DISARM_LAND later, plus one step
GROUND_BY_S = FAULT_S + HOLD_S + HOLD_Z_M / LAND_SPEED_MPS + 0.5
DISARMED_BY_S = GROUND_BY_S + DISARM_AFTER_S + STEP_US / 1e6
END_S = DISARMED_BY_S + 1.1  # one more 1 Hz HEARTBEAT after the disarm
OFFBOARD_AGAIN_S = FAULT_S + HOLD_S + 0.5  # the mission tries to take the vehicle back


@dataclasses.dataclass
class Flight:
    t_s: np.ndarray  # sim time of each state, s
    z_m: np.ndarray  # ground-truth altitude, m
    vz_mps: np.ndarray
    armed: np.ndarray
    client: VehicleClient
    heartbeats: list  # (t_s, mode, system_status)
    offboard_again: CommandStatus
    summary: dict


def _fly(tmp_path) -> Flight:
    quad = in_process(quadrotor_participant, "quad1", {
        "system_id": 1, "timeseries": False, "battery": {},
        "faults": [{"vehicle": "quad1", "at_s": FAULT_S, "battery_remaining": CUT_TO}],
        "mavlink": {"params": {"COM_LOW_BAT_ACT": 2, "COM_FAIL_ACT_T": HOLD_S}}}, tmp_path, STEP_US)
    client = VehicleClient(1)
    handshake = OffboardHandshake(client)
    hover = quad.participant.mav.endpoints[0].params.get("MPC_THR_HOVER")  # its weight over full thrust
    to_vehicle, to_client, rows, heartbeats = [], b"", [], []
    again = None
    z = vz = 0.0
    steps = round(END_S * 1e6 / STEP_US)
    try:
        for k in range(steps):
            info = StepInfo(k, k * STEP_US, STEP_US)
            quad.step(info, to_vehicle)
            out = quad.context.take_outbox()[2]
            quad.context.run_deferred()
            for value in client.receive(to_client, info.t_us):
                if type(value).__name__ == "Heartbeat":
                    heartbeats.append((info.t_us / 1e6, value.mode, value.system_status))
            # the mission: hold HOLD_Z_M by the collective thrust, every step, to the end
            thrust = float(np.clip(hover + 0.1 * (HOLD_Z_M - z) - 0.12 * vz, 0.0, 1.0))
            client.attitude_setpoint(info.t_us, 0.0, 0.0, yaw_rate=0.0, thrust=thrust)
            handshake.advance()
            if again is None and info.t_us >= OFFBOARD_AGAIN_S * 1e6:
                again = client.set_mode(FlightMode.OFFBOARD)
            frames = client.take_frames()
            to_vehicle = [Message("mission", k, client.in_key, frames)] if frames else []
            to_client = b"".join(payload for _, key, payload in out if key == client.out_key)
            state = next(BodyState.decode(p) for _, key, p in out if key == state_key("quad1"))
            z, vz = float(state.position[2]), float(state.velocity[2])
            rows.append(((k + 1) * STEP_US / 1e6, z, vz, state.armed))
        summary = quad.finish(StepInfo(steps, steps * STEP_US, STEP_US), [])
    finally:
        quad.close()
    t, zs, vzs, armed = (np.array(column) for column in zip(*rows))
    return Flight(t, zs, vzs, armed, client, heartbeats, client.result(again).status, summary)


@pytest.fixture(scope="module")
def flight(tmp_path_factory) -> Flight:
    return _fly(tmp_path_factory.mktemp("battery-flight"))


@pytest.mark.slow
def test_a_cut_battery_lands_and_disarms_within_the_land_speed_bound(flight):
    f = flight
    before = (f.t_s > FAULT_S - 0.5) & (f.t_s <= FAULT_S)
    assert np.all(np.abs(f.z_m[before] - HOLD_Z_M) < 0.1)  # offboard: the mission's setpoints held 2 m
    holding = (f.t_s > FAULT_S) & (f.t_s <= FAULT_S + HOLD_S)
    assert np.all(np.abs(f.z_m[holding] - HOLD_Z_M) < 0.1)  # COM_FAIL_ACT_T in Hold
    landed = f.z_m < 0.01
    t_ground = f.t_s[np.argmax(landed & (f.t_s > FAULT_S))]
    assert FAULT_S + HOLD_S + HOLD_Z_M / LAND_SPEED_MPS - 0.3 < t_ground <= GROUND_BY_S
    descending = (f.z_m < HOLD_Z_M - 0.5) & (f.z_m > 0.5)
    assert np.median(f.vz_mps[descending]) == pytest.approx(-LAND_SPEED_MPS, abs=0.05)
    assert np.all(f.z_m[f.t_s >= t_ground] < 0.01)  # it stays down though the mission still asks for 2 m
    t_disarm = f.t_s[np.argmax(~f.armed & (f.t_s > FAULT_S))]
    assert t_ground + DISARM_AFTER_S - 0.05 <= t_disarm <= DISARMED_BY_S
    assert not f.armed[-1]
    assert f.summary["vehicles"]["quad1"]["battery"]["faults"] == [{"t_s": FAULT_S, "remaining": CUT_TO}]


@pytest.mark.slow
def test_the_mission_client_sees_the_failsafe_and_cannot_take_the_vehicle_back(flight):
    f = flight
    said = [(s.t_us / 1e6, s.severity, s.text) for s in f.client.statustexts]
    failsafe = [t for t, severity, text in said if text == "Failsafe: critical battery level, Land"]
    assert failsafe and FAULT_S + HOLD_S <= failsafe[0] <= FAULT_S + HOLD_S + 0.05
    assert any("Hold for 1 seconds" in text for _, _, text in said)
    landing = [(t, status) for t, mode, status in f.heartbeats if mode is FlightMode.AUTO_LAND]
    assert landing and landing[0][0] <= FAULT_S + HOLD_S + 1.05  # the 1 Hz HEARTBEAT after the switch
    assert {status for t, status in landing if t < GROUND_BY_S} == {mavlink.MAV_STATE_CRITICAL}
    assert f.heartbeats[-1][1:] == (FlightMode.AUTO_LAND, mavlink.MAV_STATE_STANDBY)  # disarmed
    assert f.offboard_again is CommandStatus.REFUSED
    assert any(text == "Offboard denied: critical battery level" for _, _, text in said)
    assert f.client.battery.remaining == pytest.approx(CUT_TO, abs=0.011) and not f.client.battery.healthy
    # disarmed at the end: no current, the open-circuit voltage of 3 cells at CUT_TO (docs/vehicles.md)
    assert f.client.battery.current_a == 0.0
    assert f.client.battery.voltage_v == pytest.approx(3 * (3.5 + CUT_TO * (4.05 - 3.5)), abs=0.02)


def _run(tmp_path, name: str, quad_params: dict) -> dict[str, bytes]:
    scenario = parse_scenario({
        "seed": 1, "step_s": 0.01, "duration_s": 1.0,
        "participants": [
            {"name": "quad1", "module": "vehicles.quadrotor_participant", "params": {"system_id": 1, **quad_params}},
            {"name": "mission", "module": "mission.takeoff_hold", "params": {"system_id": 1, "arm_at_s": 0.1}},
        ]}, str(tmp_path / f"{name}.toml"), name)
    out = tmp_path / name
    LocalBus(scenario, out).run()
    return {p.name: p.read_bytes() for p in out.iterdir()
            if p.is_file() and p.name not in ("summary.json", "scenario.toml")}


def test_without_a_fault_the_battery_changes_only_what_the_telemetry_reports(tmp_path):
    late = {"vehicle": "quad1", "at_s": 60.0, "battery_remaining": 0.0}  # after the run's end
    plain = _run(tmp_path, "plain", {})
    battery = _run(tmp_path, "battery", {"battery": {}})
    unfired = _run(tmp_path, "unfired", {"battery": {}, "faults": [late]})
    assert battery == unfired  # a fault does nothing before its time, byte for byte
    assert sorted(plain) == sorted(battery) and plain["quad1.csv"] == battery["quad1.csv"]  # same flight
    assert plain["quad1.tlog"] != battery["quad1.tlog"]  # SYS_STATUS now carries the battery
