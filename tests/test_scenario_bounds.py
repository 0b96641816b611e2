"""Absurd numbers a scenario can set are refused before step 0: exit 2, one line naming
the field as the scenario wrote it, no output folder (docs/outputs.md, "Bounds")."""

from __future__ import annotations

import pytest

from bridge import scenario as scenarios
from bridge.params import ParamError, parse_params
from vehicles.quadrotor_participant import Params as QuadrotorParams

QUAD = "participants[0].params"  # quad1 in lift.toml
CASES = [
    # (scenario, --set, the field named, words of the reason)
    ("lift", "quad1.load.cable_length_m=inf", f"{QUAD}.load.cable_length_m", "must be a finite number, got inf"),
    ("lift", "quad1.load.cable_length_m=1e300", f"{QUAD}.load.cable_length_m", "must be <= 100"),
    ("lift", "quad1.load.position=[0, 0, -5]", f"{QUAD}.load.position", "below the ground"),
    ("lift", "quad1.load.position=[0, 0, 0.0]", f"{QUAD}.load.position", "below where the load's centre rests"),
    ("lift", "quad1.load.position=[0, 0, inf]", f"{QUAD}.load.position[2]", "must be a finite number"),
    ("lift", "quad1.load.position=[3, 0, 0.038]", f"{QUAD}.load.position", "the cable does not stretch"),
    ("lift", "quad1.position=[0, 0, -1e6]", f"{QUAD}.position", "below the ground"),
    ("lift", "quad1.position=[20000, 0, 0]", f"{QUAD}.position", "within 10000 m"),
    ("lift", "quad1.position=[0, 0, 2e4]", f"{QUAD}.position", "at most 10000 m"),
    ("lift", "quad1.yaw_deg=1e20", f"{QUAD}.yaw_deg", "must be <= 360"),
    ("lift", "quad1.load.mass_kg=inf", f"{QUAD}.load.mass_kg", "must be a finite number"),
    ("lift", "quad1.load.mass_kg=5", f"{QUAD}.load.mass_kg", "MPC_THR_HOVER"),
    ("lift", "quad1.physics.mass_kg=inf", f"{QUAD}.physics.mass_kg", "must be a finite number"),
    ("lift", "quad1.physics.mass_kg=20", f"{QUAD}.physics.mass_kg", "MPC_THR_HOVER"),
    ("lift", "quad1.physics.max_thrust_n=0.5", f"{QUAD}.physics.max_thrust_n", "MPC_THR_HOVER"),
    ("lift", "quad1.physics.mass_kg='heavy'", f"{QUAD}.physics.mass_kg", "expected a number"),
    ("lift", "quad1.physics.ground_height_m=1", f"{QUAD}.position", "below the ground (z = 1 m)"),
    ("lift", "quad1.physics.inertia_kg_m2=[[1, 0, 0], [0, -1, 0], [0, 0, 1]]", f"{QUAD}.physics.inertia_kg_m2",
     "positive definite"),
    ("lift", "quad1.mavlink.home.lat_deg=100", f"{QUAD}.mavlink.home.lat_deg", "must be <= 90"),
    ("lift", "quad1.count=100000", f"{QUAD}.count", "must be <= 1000"),
    ("lift", "quad1.system_id=1e300", f"{QUAD}.system_id", "expected an integer"),
    ("lift", "lift.true_mass_kg=inf", "participants[1].params.true_mass_kg", "must be a finite number"),
    ("lift", "seed=18446744073709551616", "seed", "2**63 - 1"),
    ("lift", "bus.timeout_s=inf", "bus.timeout_s", "at most 86400 s"),
    ("lift", "bus.join_timeout_s=nan", "bus.join_timeout_s", "must be positive"),
    ("lift", "step_s=1e-7", "step_s", "rounds to 0 us"),
    ("lift", "step_s=1e300", "step_s", "at most 60 s"),
    ("lift", "duration_s=1e300", "duration_s", "at most 1e+09 s"),
    ("lift", "duration_s=0.001", "duration_s", "shorter than one bus step"),
    ("lift", "rtf=inf", "rtf", "finite"),
    ("lift", "step_s=0.0015", "step_s", "does not suit participant 'quad1': bus step 0.0015 s is not a multiple"),
    ("lift", "quad1.physics.physics_rate_hz=300", f"{QUAD}.physics.physics_rate_hz", "must divide the physics rate"),
    ("relay-single", "sensors.positions=[[0, 0, -1], [1, 0, 0], [2, 0, 0]]", "participants[0].params.positions[0]",
     "below the ground"),
    ("relay-single", "sensors.physics.max_speed_m_s=inf", "participants[0].params.physics.max_speed_m_s", "finite"),
    ("relay-single", "base.position=[0, 1e5, 0]", "participants[2].params.position", "within 10000 m"),
    ("channel-apart", "a.waypoints=[[0, 0, 0, -3]]", "participants[0].params.waypoints[0]", "below the ground"),
    ("channel-apart", "a.yaw_deg=720", "participants[0].params.yaw_deg", "must be <= 360"),
    ("optical-tracking", "rx.position=[0, 0, -2]", "participants[1].params.position", "below the ground"),
    ("optical-tracking", "rx.speed_m_s=1e300", "participants[1].params.speed_m_s", "must be <= 1000"),
]


@pytest.mark.parametrize("scenario, assignment, field, reason", CASES, ids=[c[1] for c in CASES])
def test_absurd_number_is_refused_before_step_0(scenario, assignment, field, reason, tmp_path, cli_here):
    out = tmp_path / "out"
    # if it were run, briefly; a bad duration_s only described (were it taken, 1e300 s would never end)
    short = ("--describe",) if assignment.startswith("duration_s") else ("--duration", "0.05")
    result = cli_here("run", scenario, "--in-process", "--no-progress", *short, "--out", str(out),
                      "--set", assignment)
    lines = result.stderr.strip().splitlines()
    assert result.returncode == 2, result.stderr
    assert len(lines) == 1, result.stderr
    # a bundled scenario is named by its name, not by its path in site-packages
    assert lines[0].startswith(f"skyground: {scenario}: {field}"), lines[0]
    assert reason in lines[0], lines[0]
    assert not out.exists()


def test_inf_where_a_field_means_unbounded():
    scenario = scenarios.apply_overrides(scenarios.load("optical-tracking"), [
        "track.max_approach_speed_m_s=inf", "channel.optical.max_bit_rate_bps=inf"])
    assert scenarios.check_parameters(scenario)["track"].max_approach_speed_m_s == float("inf")
    assert scenarios.check_parameters(scenarios.load("relays-cooperative"))  # vicinity = inf per node
    assert scenarios.load("gcs-demo").steps is None  # duration_s = inf: until stopped


def test_largest_seed_and_smallest_step_are_taken():
    scenario = scenarios.apply_overrides(scenarios.load("lift"), [f"seed={2**63 - 1}", "step_s=0.001"])
    assert scenario.seed == 2**63 - 1 and scenario.step_us == 1000


def test_a_value_beyond_any_float_is_one_error():
    with pytest.raises(ParamError, match="physics.mass_kg: must be a finite number"):
        parse_params(QuadrotorParams, {"physics": {"mass_kg": 10**400}})
