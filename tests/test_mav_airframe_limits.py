"""A PX4 parameter the simulated airframe cannot follow is refused, not silently clipped.

MPC_TILTMAX_AIR (PX4: up to 89 deg) is capped at the quadrotor's attitude-controller tilt
limit (``max_tilt_rad``, 45 deg for the Hummingbird), so a larger tilt limit is refused in
the scenario (one line, before step 0) and by PARAM_SET (STATUSTEXT, old value echoed).
"""

import math

import pytest
from pymavlink.dialects.v20 import common as mavlink

from bridge.params import ParamError
from conftest import run_cli
from vehicles.mav import VehicleEndpoint, load_endpoint_config
from vehicles.mav.gcs import GroundStation
from vehicles.quadrotor_participant import Params

SYSID = 3


def test_the_quadrotor_caps_the_tilt_limit_at_its_physics_own():
    assert Params().airframe_limits() == {"MPC_TILTMAX_AIR": 45.0}
    assert Params(physics={"max_tilt_rad": math.radians(30)}).airframe_limits() == {"MPC_TILTMAX_AIR": 30.0}
    spec, = [s for s in load_endpoint_config(SYSID, "quadrotor", {}, {"MPC_TILTMAX_AIR": 30.0}).params
             if s.name == "MPC_TILTMAX_AIR"]
    assert (spec.minimum, spec.default, spec.maximum) == (20.0, 30.0, 30.0)
    with pytest.raises(ParamError, match=r"60 outside \[20, 45\] \(the airframe's limit\)"):
        load_endpoint_config(SYSID, "quadrotor", {"params": {"MPC_TILTMAX_AIR": 60}}, {"MPC_TILTMAX_AIR": 45.0})


def test_param_set_above_the_airframe_limit_is_refused_and_the_old_value_echoed():
    ep = VehicleEndpoint(load_endpoint_config(SYSID, "quadrotor", {}, Params().airframe_limits()))
    gcs = GroundStation()
    ep.receive(gcs.frame(mavlink.MAVLink_param_set_message(
        SYSID, 1, b"MPC_TILTMAX_AIR", 60.0, mavlink.MAV_PARAM_TYPE_REAL32)), 0, "udp")
    msgs = gcs.parse(ep.drain())
    text = "".join(m.text for m in msgs if m.get_type() == "STATUSTEXT")
    assert "MPC_TILTMAX_AIR: 60 outside [20, 45]" in text
    assert msgs[-1].get_type() == "PARAM_VALUE" and msgs[-1].param_value == pytest.approx(45.0)
    assert ep.params.get("MPC_TILTMAX_AIR") == 45.0


def test_a_scenario_asking_for_more_tilt_than_the_airframe_has_is_one_line_and_no_run(tmp_path):
    out = tmp_path / "run"
    result = run_cli("run", "lift", "--in-process", "--no-progress", "--out", str(out),
                     "--set", "quad1.mavlink.params.MPC_TILTMAX_AIR=60")
    assert result.returncode == 2, result.stderr
    assert result.stderr.count("\n") == 1 and "MPC_TILTMAX_AIR" in result.stderr and "airframe's limit" in result.stderr
    assert not out.exists()
