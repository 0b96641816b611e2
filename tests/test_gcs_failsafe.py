"""The offboard setpoint-loss failsafe counts simulated time, at any pacing.

mission.takeoff_hold (method "offboard") arms the quadrotor over the bus, streams
SET_ATTITUDE_TARGET every 10 ms step from t = 0, switches to OFFBOARD and stops streaming
at t = 2 s sim time. The vehicle must leave OFFBOARD once more than COM_OF_LOSS_T = 1.0 s
of *sim* time has passed without a setpoint (docs/mavlink.md), whether the run is as
fast as possible (--rtf 0) or paced to real time (--rtf 1). Read from the vehicle's tlog
(mavutil), the failsafe STATUSTEXT and the next HEARTBEAT (now Hold, MAV_STATE_CRITICAL)
carry the same sim time in both runs.
"""

from __future__ import annotations

import pytest
from pymavlink import mavutil
from pymavlink.dialects.v20 import common as mavlink

from conftest import read_summary, run_cli
from test_gcs_common import write_scenario
from vehicles.mav.tlog import DEFAULT_EPOCH_US

pytestmark = [pytest.mark.slow, pytest.mark.usefixtures("no_leftover_processes")]

STREAM_UNTIL_S = 2.0
COM_OF_LOSS_T_S = 1.0  # px4_defaults.toml
STEP_S = 0.01
OFFBOARD, AUTO, LOITER = 6, 4, 3


def _events(tlog) -> dict:
    """Sim times (s) of the first OFFBOARD heartbeat, the failsafe text, the Hold heartbeat."""
    log = mavutil.mavlink_connection(str(tlog))
    found: dict = {}
    while (msg := log.recv_match()) is not None:
        t = round(msg._timestamp * 1e6 - DEFAULT_EPOCH_US) / 1e6
        kind = msg.get_type()
        if kind == "HEARTBEAT":
            main, sub = (msg.custom_mode >> 16) & 0xFF, msg.custom_mode >> 24
            if main == OFFBOARD:
                found.setdefault("offboard", t)
            elif "offboard" in found and (main, sub) == (AUTO, LOITER):
                found.setdefault("hold", (t, msg.system_status))
        elif kind == "STATUSTEXT" and msg.severity <= mavlink.MAV_SEVERITY_CRITICAL \
                and "offboard" in found:
            found.setdefault("failsafe", (t, msg.text))
    return found


def _run(tmp_path, rtf: float) -> tuple[dict, dict]:
    scenario = write_scenario(tmp_path / f"failsafe-{rtf:g}.toml", [
        ("quad1", "vehicles.quadrotor_participant", {"system_id": 1, "position": [0.0, 0.0, 0.0]}),
        ("mission", "mission.takeoff_hold", {"system_id": 1, "method": "offboard", "arm_at_s": 0.5,
                                             "thrust": 0.4, "stream_until_s": STREAM_UNTIL_S}),
    ], duration_s=4.0, rtf=rtf)
    out = tmp_path / f"run-{rtf:g}"
    result = run_cli("run", str(scenario), "--out", str(out), "--no-progress", timeout=60)
    assert result.returncode == 0, result.stderr
    return read_summary(out), _events(out / "quad1.tlog")


def test_setpoint_loss_failsafe_counts_sim_time_at_rtf_0_and_1(tmp_path):
    found = {}
    for rtf in (0.0, 1.0):
        summary, events = _run(tmp_path, rtf)
        mission = summary["participants"]["mission"]
        assert mission["acks"] == {"176": 0, "400": 0}  # OFFBOARD and ARM accepted
        assert events["offboard"] < STREAM_UNTIL_S
        t_fail, text = events["failsafe"]
        # The last setpoint, published in the step starting at 1.99 s, reaches the vehicle
        # at 2.00 s. The endpoint's clock advances in 10 ms ticks (each step ends with the
        # telemetry of its end time); the first tick more than COM_OF_LOSS_T later: 3.01 s.
        last_received = mission["last_setpoint_s"] + STEP_S
        assert t_fail == pytest.approx(last_received + COM_OF_LOSS_T_S + STEP_S, abs=1e-9), text
        assert "offboard" in text.lower()
        t_hold, status = events["hold"]
        assert t_fail <= t_hold <= t_fail + 1.0 and status == mavlink.MAV_STATE_CRITICAL
        assert summary["participants"]["quad1"]["vehicles"]["quad1"]["mavlink"]["failsafes"] == 1
        found[rtf] = (t_fail, t_hold, summary["wall_time_s"])
    assert found[0.0][:2] == found[1.0][:2]
    # the paced run really was paced (4 s of sim), the fast one really was not
    assert found[1.0][2] >= 3.9 and found[0.0][2] < 0.75 * found[1.0][2]
