"""`python -m skyground.profile`: a mission's step-loop time lands on the concerns that
spend it, numpy's and the builtins' time on the project code that called them."""

from __future__ import annotations

import cProfile
import pstats

import pytest

from skyground.profile import OTHER, attribute, concern_of, profile_run
from vehicles import quadrotor
from vehicles.bench import _batch


def test_numpy_time_inside_the_physics_is_physics():
    params, load_params, state, command = _batch(2, with_load=False)
    profiler = cProfile.Profile()
    profiler.enable()
    for _ in range(30):
        state = quadrotor.step(params, state, command, 0.01, None, load_params)
    profiler.disable()
    concerns, charged = attribute(pstats.Stats(profiler))
    total = sum(concerns.values())
    # the quadrotor step is numpy calls and float arithmetic: all of it charged to vehicles/
    assert concerns["physics"] > 0.8 * total, concerns
    assert all(concern_of(func[0]) is not None or seconds < 0.05 * total for func, seconds in charged.items())
    assert concerns.get(OTHER, 0.0) < 0.1 * total


def test_a_lift_run_shows_its_physics_mavlink_and_mission():
    report = profile_run("lift", sim_s=0.3, top=3)
    shares = {name: row["share"] for name, row in report["concerns"].items()}
    assert sum(shares.values()) == pytest.approx(1.0, abs=0.01)
    for concern in ("physics", "MAVLink encode/decode", "mission logic", "realism models"):
        assert shares[concern] > 0.02, shares
    assert shares.get(OTHER, 0.0) < 0.1, shares
    assert any("quadrotor" in label for label in report["concerns"]["physics"]["top"])
