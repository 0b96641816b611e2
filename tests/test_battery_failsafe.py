"""The battery model (vehicles.battery) and PX4's battery failsafe in the commander.

The failsafe is driven here through one bare VehicleEndpoint, snapshot by snapshot, as the
vehicle participant drives it: levels against BAT_LOW_THR / BAT_CRIT_THR / BAT_EMERGEN_THR,
COM_LOW_BAT_ACT's actions, COM_FAIL_ACT_T's Hold, the refusals while it holds, HEARTBEAT,
SYS_STATUS and STATUSTEXT as a ground station reads them.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink

from bridge.params import ParamError, parse_params
from vehicles import quadrotor_participant
from vehicles.battery import BatteryFault, BatteryPacks, BatteryParams, rotor_power_w
from vehicles.mav import FlightMode, VehicleEndpoint, VehicleSnapshot, load_endpoint_config
from vehicles.mav.battery_failsafe import BatteryWarning, battery_action, battery_warning
from vehicles.mav.gcs import GroundStation

SYSID = 2
OFFBOARD = (mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 6, 0)
LOITER = (mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 4, 3)
IGNORE_RATES = (mavlink.ATTITUDE_TARGET_TYPEMASK_BODY_ROLL_RATE_IGNORE
                | mavlink.ATTITUDE_TARGET_TYPEMASK_BODY_PITCH_RATE_IGNORE)


# --- the pack ------------------------------------------------------------------------------
def test_hover_power_drains_the_pack_as_the_closed_form_says():
    p = BatteryParams(cells=3)
    hover_n = 0.531 * 9.81  # the Hummingbird's weight
    area = 4 * math.pi * 0.2032 ** 2 / 4
    power = hover_n ** 1.5 / math.sqrt(2 * 1.204 * area) / 0.30
    assert rotor_power_w(p, np.array([hover_n]))[0] == pytest.approx(power, rel=1e-12)
    assert power == pytest.approx(70.9, abs=0.1)  # W: 2.1 Ah last ~20 min at hover (docs/vehicles.md)
    packs = BatteryPacks(p, 3, ["a", "b"], [])
    for k in range(100):  # 1 s, the second vehicle disarmed
        packs.step((k + 1) * 10_000, 0.01, np.full(2, power), np.array([True, False]))
    v_oc = 3 * 4.05
    current = (v_oc - math.sqrt(v_oc ** 2 - 4 * 0.015 * power)) / (2 * 0.015)  # P = (V_oc - R I) I
    assert packs.current_a[0] == pytest.approx(current, rel=1e-3)
    assert 1.0 - packs.remaining[0] == pytest.approx(current * 1.0 / (3600 * 2.1), rel=1e-3)
    assert packs.remaining[1] == 1.0 and packs.current_a[1] == 0.0
    reading = packs.reading(0)
    assert reading["battery_voltage_v"] == pytest.approx(packs.open_circuit_v()[0] - 0.015 * current)
    assert reading["battery_remaining"] == packs.remaining[0]
    hovering = BatteryPacks(p, 3, ["a"], [])
    seconds = 0
    while hovering.remaining[0] > 0.0:
        hovering.step(seconds * 1_000_000, 1.0, np.array([power]), np.array([True]))
        seconds += 1
    assert 19 * 60 <= seconds <= 21 * 60  # AscTec's ~20 min on the Hummingbird's pack


def test_a_fault_cuts_the_charge_at_the_first_step_boundary_at_or_after_its_time():
    packs = BatteryPacks(BatteryParams(), 2, ["r-0", "r-1"],
                         [BatteryFault("r-1", 0.025, 0.05), BatteryFault("r-0", 0.5, 0.9)])
    remaining = []
    for k in range(4):
        packs.step((k + 1) * 10_000, 0.01, None, np.array([True, True]))
        remaining.append(packs.remaining.tolist())
    assert remaining == [[1.0, 1.0], [1.0, 1.0], [1.0, 0.05], [1.0, 0.05]]  # 0.025 s -> the 0.03 s boundary
    assert packs.applied[1] == [(0.03, 0.05)] and packs.params.cells == 2  # BAT1_N_CELLS when not given
    with pytest.raises(ParamError, match=r"faults\[0\].vehicle"):
        BatteryPacks(BatteryParams(), 3, ["r-0"], [BatteryFault("r-9", 1.0, 0.1)])


def test_a_fault_needs_a_battery_and_nothing_changes_without_one():
    fault = {"vehicle": "quad1", "at_s": 1.0, "battery_remaining": 0.05}
    with pytest.raises(ParamError, match="faults"):
        parse_params(quadrotor_participant.Params, {"faults": [fault]})
    assert parse_params(quadrotor_participant.Params, {}).battery is None
    p = parse_params(quadrotor_participant.Params, {"battery": {}, "faults": [fault]})
    assert p.battery == BatteryParams() and p.faults == (BatteryFault("quad1", 1.0, 0.05),)


# --- the levels and actions ---------------------------------------------------------------------
def test_levels_and_actions_follow_px4():
    grade = [battery_warning(q, 0.15, 0.07, 0.05) for q in (math.nan, 0.5, 0.15, 0.149, 0.07, 0.069, 0.05, 0.049)]
    assert grade == [BatteryWarning.NONE, BatteryWarning.NONE, BatteryWarning.NONE, BatteryWarning.LOW,
                     BatteryWarning.LOW, BatteryWarning.CRITICAL, BatteryWarning.CRITICAL, BatteryWarning.EMERGENCY]
    table = {act: [battery_action(level, act) for level in BatteryWarning] for act in range(4)}
    assert table == {0: ["warn"] * 4, 1: ["warn", "warn", "return", "return"],
                     2: ["warn", "warn", "land", "land"], 3: ["warn", "warn", "return", "land"]}


# --- the commander --------------------------------------------------------------------------
def make(kind="quadrotor", **params):
    return VehicleEndpoint(load_endpoint_config(SYSID, kind, {"params": params})), GroundStation()


def flying(remaining: float, z: float = 2.0) -> VehicleSnapshot:
    return VehicleSnapshot(np.array([1.0, 2.0, z]), np.zeros(3), np.array([1.0, 0, 0, 0]), np.zeros(3),
                           np.array([0.0, 0.0, 9.81]), landed=z <= 0.0, battery_voltage_v=11.0,
                           battery_current_a=4.0, battery_remaining=remaining)


def setpoint(gcs):
    return gcs.frame(mavlink.MAVLink_set_attitude_target_message(
        0, SYSID, 1, IGNORE_RATES, [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0, 0.5))


def offboard_in_flight(ep, gcs, t_us=0):
    """Armed, OFFBOARD, in the air at 2 m with a full battery; the frames drained."""
    ep.update(t_us, flying(1.0))
    ep.receive(setpoint(gcs), t_us, "bus")
    ep.receive(gcs.command_long(SYSID, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1), t_us, "bus")
    ep.receive(gcs.command_long(SYSID, mavlink.MAV_CMD_DO_SET_MODE, *OFFBOARD), t_us, "bus")
    assert ep.active_command(t_us).mode is FlightMode.OFFBOARD
    ep.drain()


def step(ep, gcs, t_us, remaining, z=2.0):
    """One vehicle step: a setpoint from the mission, the snapshot; the parsed frames."""
    ep.receive(setpoint(gcs), t_us, "bus")
    ep.update(t_us, flying(remaining, z))
    command = ep.active_command(t_us)
    return command, gcs.parse(ep.drain())


def texts(messages):
    return [(m.severity, m.text) for m in messages if m.get_type() == "STATUSTEXT"]


def acks(messages, command):
    return [m.result for m in messages if m.get_type() == "COMMAND_ACK" and m.command == command]


def test_warning_only_by_default_offboard_keeps_flying():
    ep, gcs = make()  # COM_LOW_BAT_ACT = 0, PX4's default
    offboard_in_flight(ep, gcs)
    said = []
    for t, q in ((10_000, 0.14), (20_000, 0.13), (30_000, 0.06), (40_000, 0.04)):
        command, out = step(ep, gcs, t, q)
        said += texts(out)
        assert command.mode is FlightMode.OFFBOARD and not command.failsafe
    assert said == [(mavlink.MAV_SEVERITY_WARNING, "Low battery level, return advised"),
                    (mavlink.MAV_SEVERITY_CRITICAL, "Critical battery level, land now"),
                    (mavlink.MAV_SEVERITY_EMERGENCY, "Emergency battery level, land immediately")]


def test_land_action_overrides_offboard_at_once_and_refuses_every_other_mode():
    ep, gcs = make(COM_LOW_BAT_ACT=2, COM_FAIL_ACT_T=0.0)
    offboard_in_flight(ep, gcs)
    command, out = step(ep, gcs, 10_000, 0.06)
    assert command.mode is FlightMode.AUTO_LAND and command.failsafe and command.armed
    assert texts(out) == [(mavlink.MAV_SEVERITY_CRITICAL, "Failsafe: critical battery level, Land")]
    assert ep.counters.failsafes == 1
    # the mission keeps streaming and asks for OFFBOARD again, then Hold, a reposition, a takeoff
    for k, (cmd, params) in enumerate(((mavlink.MAV_CMD_DO_SET_MODE, OFFBOARD), (mavlink.MAV_CMD_DO_SET_MODE, LOITER),
                                       (mavlink.MAV_CMD_DO_REPOSITION, (-1, 0, 0, math.nan, 0, 0, 5.0)),
                                       (mavlink.MAV_CMD_NAV_TAKEOFF, (0, 0, 0, math.nan, 0, 0, 10.0)))):
        ep.receive(gcs.command_long(SYSID, cmd, *params), 20_000 + k, "bus")
        out = gcs.parse(ep.drain())
        assert acks(out, cmd) == [mavlink.MAV_RESULT_TEMPORARILY_REJECTED]
        assert "denied: critical battery level" in texts(out)[0][1]
    command, out = step(ep, gcs, 1_000_000, 0.06)  # the 1 Hz HEARTBEAT and SYS_STATUS are due
    assert command.mode is FlightMode.AUTO_LAND and command.failsafe
    assert command.thrust_normalized < 0.5  # descending at MPC_LAND_SPEED, not the setpoint's 0.5
    heartbeat = next(m for m in out if m.get_type() == "HEARTBEAT")
    assert heartbeat.system_status == mavlink.MAV_STATE_CRITICAL
    assert heartbeat.custom_mode == FlightMode.AUTO_LAND.custom_mode
    status = next(m for m in out if m.get_type() == "SYS_STATUS")
    assert status.battery_remaining == 6 and status.voltage_battery == 11000
    assert not status.onboard_control_sensors_health & mavlink.MAV_SYS_STATUS_SENSOR_BATTERY
    # Land itself may be commanded: the failsafe holds on
    ep.receive(gcs.command_long(SYSID, mavlink.MAV_CMD_NAV_LAND), 1_000_001, "bus")
    assert acks(gcs.parse(ep.drain()), mavlink.MAV_CMD_NAV_LAND) == [mavlink.MAV_RESULT_ACCEPTED]
    assert ep.active_command(1_000_001).failsafe


def test_landed_it_disarms_goes_standby_and_refuses_to_arm_again():
    ep, gcs = make(COM_LOW_BAT_ACT=2, COM_FAIL_ACT_T=0.0)  # COM_DISARM_LAND = 2 s
    offboard_in_flight(ep, gcs)
    step(ep, gcs, 10_000, 0.06)
    step(ep, gcs, 100_000, 0.06, z=0.0)  # touched down
    assert step(ep, gcs, 2_090_000, 0.06, z=0.0)[0].armed
    command, out = step(ep, gcs, 2_100_000, 0.06, z=0.0)
    assert not command.armed and not command.failsafe and command.mode is FlightMode.AUTO_LAND
    assert (mavlink.MAV_SEVERITY_INFO, "Disarmed by landing") in texts(out)
    ep.receive(gcs.command_long(SYSID, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1), 2_200_000, "bus")
    out = gcs.parse(ep.drain())
    assert acks(out, mavlink.MAV_CMD_COMPONENT_ARM_DISARM) == [mavlink.MAV_RESULT_TEMPORARILY_REJECTED]
    assert texts(out) == [(mavlink.MAV_SEVERITY_CRITICAL, "Arming denied: critical battery level")]
    out = step(ep, gcs, 3_100_000, 0.06, z=0.0)[1]  # the next 1 Hz HEARTBEAT
    assert next(m for m in out if m.get_type() == "HEARTBEAT").system_status == mavlink.MAV_STATE_STANDBY


def test_the_failsafe_holds_for_com_fail_act_t_then_lands():
    ep, gcs = make(COM_LOW_BAT_ACT=2)  # COM_FAIL_ACT_T = 5 s, PX4's default
    offboard_in_flight(ep, gcs)
    command, out = step(ep, gcs, 10_000, 0.06)
    assert command.mode is FlightMode.AUTO_LOITER and command.failsafe
    assert texts(out) == [(mavlink.MAV_SEVERITY_CRITICAL, "Failsafe activated: entering Hold for 5 seconds")]
    ep.receive(gcs.command_long(SYSID, mavlink.MAV_CMD_DO_SET_MODE, *OFFBOARD), 20_000, "bus")
    assert acks(gcs.parse(ep.drain()), mavlink.MAV_CMD_DO_SET_MODE) == [mavlink.MAV_RESULT_TEMPORARILY_REJECTED]
    assert step(ep, gcs, 5_000_000, 0.06)[0].mode is FlightMode.AUTO_LOITER
    command, out = step(ep, gcs, 5_010_000, 0.06)
    assert command.mode is FlightMode.AUTO_LAND
    assert (mavlink.MAV_SEVERITY_CRITICAL, "Failsafe: critical battery level, Land") in texts(out)


def test_return_at_critical_then_land_at_emergency():
    ep, gcs = make(COM_LOW_BAT_ACT=3, COM_FAIL_ACT_T=0.0)
    offboard_in_flight(ep, gcs)
    assert step(ep, gcs, 10_000, 0.06)[0].mode is FlightMode.AUTO_RTL
    command, out = step(ep, gcs, 20_000, 0.04)
    assert command.mode is FlightMode.AUTO_LAND and command.failsafe
    assert texts(out) == [(mavlink.MAV_SEVERITY_CRITICAL, "Failsafe: emergency battery level, Land")]


def test_a_rover_holds_where_a_quadrotor_would_land():
    ep, gcs = make("rover", COM_LOW_BAT_ACT=2, COM_FAIL_ACT_T=0.0)
    rover_mask = (0b111111 | mavlink.POSITION_TARGET_TYPEMASK_AY_IGNORE  # as VehicleClient.rover_setpoint
                  | mavlink.POSITION_TARGET_TYPEMASK_AZ_IGNORE | mavlink.POSITION_TARGET_TYPEMASK_YAW_IGNORE)
    offboard = gcs.frame(mavlink.MAVLink_set_position_target_local_ned_message(
        0, SYSID, 1, mavlink.MAV_FRAME_BODY_FRD, rover_mask, 0, 0, 0, 0, 0, 0, 0.5, 0, 0, 0, 0))
    ep.update(0, flying(1.0, z=0.0))
    ep.receive(offboard, 0, "bus")
    ep.receive(gcs.command_long(SYSID, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1), 0, "bus")
    ep.receive(gcs.command_long(SYSID, mavlink.MAV_CMD_DO_SET_MODE, *OFFBOARD), 0, "bus")
    assert ep.active_command(0).mode is FlightMode.OFFBOARD
    ep.receive(offboard, 10_000, "bus")
    ep.update(10_000, flying(0.06, z=0.0))
    command = ep.active_command(10_000)
    assert command.mode is FlightMode.AUTO_LOITER and command.failsafe and command.forward_accel_mps2 <= 0.0
    assert "Failsafe: critical battery level, Hold" in [m.text for m in gcs.parse(ep.drain())
                                                        if m.get_type() == "STATUSTEXT"]


def test_no_battery_means_no_battery_failsafe():
    ep, gcs = make(COM_LOW_BAT_ACT=2, COM_FAIL_ACT_T=0.0)
    offboard_in_flight(ep, gcs)
    command, out = step(ep, gcs, 1_000_000, math.nan)
    assert command.mode is FlightMode.OFFBOARD and not command.failsafe and not texts(out)
    status = next(m for m in out if m.get_type() == "SYS_STATUS")
    assert status.battery_remaining == -1
    assert status.onboard_control_sensors_health & mavlink.MAV_SYS_STATUS_SENSOR_BATTERY
