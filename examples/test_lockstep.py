"""Lockstep integration tests against bundled scenarios, with skyground's pytest fixture.

Copy this file next to your own tests and run ``pytest test_lockstep.py``. The fixture
``skyground_sim`` (skyground's pytest plugin, installed with skyground) opens a scenario
on the in-process bus, in the test's ``tmp_path``; the test steps it and asserts between
steps, and the run is closed at teardown. Every run is deterministic: the same scenario,
seed and calls give the same values, so an assertion that passes once passes always.
"""

import math

DELTA_R_M = 1.0  # relay-single: every sensor within delta_r of the relay (Definition 3.3)


def test_lift_climbs_armed_in_offboard(skyground_sim):
    """The lift mission arms quad1, switches it to OFFBOARD and climbs: at 5 s it is
    above 0.4 m, and its MAVLink telemetry says so too."""
    sim = skyground_sim("lift", seed=0)
    quad = sim.mavlink("quad1")  # before the first step: hear the vehicle from step 0
    sim.run_until(5.0)
    altitude_m = sim.state("quad1").position[2]  # ground truth, ENU
    assert 0.4 < altitude_m < 1.5
    assert quad.armed and quad.mode.name == "OFFBOARD"  # from its HEARTBEAT
    telemetry_z_m = quad.local_position.position_m[2]  # LOCAL_POSITION_NED, turned to ENU
    assert math.isclose(telemetry_z_m, altitude_m, abs_tol=0.05)
    print(f"lift at {sim.t_s:g} s: z = {altitude_m:.4f} m, telemetry z = {telemetry_z_m:.4f} m")


def test_relay_keeps_every_sensor_in_reach(skyground_sim):
    """relay-single: from the moment the relay is at its height, every step, each sensor
    is within delta_r of it in x-y and the RF graph is connected (c = 1, (3.24))."""
    sim = skyground_sim("relay-single", seed=3)
    sensors = ("sensors-0", "sensors-1", "sensors-2")
    sim.run_until(3.0)  # takeoff: the relay climbs to 1 m
    assert abs(sim.state("relay").position[2] - 1.0) < 0.05
    farthest_m = 0.0
    while sim.t_s < 5.0:
        sim.step()
        relay_xy = sim.state("relay").position[:2]
        for sensor in sensors:
            distance_m = math.dist(relay_xy, sim.state(sensor).position[:2])
            assert distance_m < DELTA_R_M, f"{sensor} {distance_m:.3f} m from the relay at {sim.t_s:g} s"
            farthest_m = max(farthest_m, distance_m)
        assert sim.latest("net/graph").index == 1.0
    print(f"relay-single to {sim.t_s:g} s: farthest sensor {farthest_m:.4f} m from the relay")
