"""geometric_step: the mass of (2.33) by mode and experiment, the Pull ramp, the held r_pull."""

import math
import tomllib
from dataclasses import replace
from importlib import resources

import numpy as np
import pytest

from mission.lift.cascade import CascadeGains
from mission.lift.geometric_flight import geometric_memory, geometric_step
from mission.lift.metrics import LiftSeries, collision_impulse, summarize
from mission.lift.modes import LiftMode
from mission.lift.params import load_params, parse_params
from mission.lift.step import LiftObservation

P = load_params()
MQ, ML, G, L = P.quad_mass, P.load_mass, P.gravity, P.cable_length


def _obs(t, r_q, r_l=(0.0, 0.0, 0.038), a_q=(0.0, 0.0, 0.0)):
    return LiftObservation(t, 0.01, np.asarray(r_q, float), np.zeros(3), np.eye(3), np.asarray(r_l, float),
                           np.zeros(3), np.asarray(a_q, float))


def _at_pull(name):
    """Memory and observation with the quadrotor hovering taut at r_pull."""
    e = P.experiments[name]
    mem = geometric_memory(P, e, z_l0=0.038)
    r_pull = e.r_l0 + np.array([0.0, 0.0, L])
    t = e.durations[0] + 0.5
    return e, mem, r_pull, t


@pytest.mark.parametrize("name", ["sim2d", "sim3d", "unknown_mass", "no_estimator"])
def test_pull_ramps_the_thrust_from_the_mass_at_entry_while_r_pull_is_held(name):
    e, mem, r_pull, t = _at_pull(name)
    mem, out = geometric_step(mem, _obs(t, r_pull), P, e)
    assert mem.mode == LiftMode.PULL and out.mass_used == pytest.approx(MQ)
    for k in range(1, 51):
        mem, out = geometric_step(mem, _obs(t + 0.01 * k, r_pull), P, e)
    assert mem.mode == LiftMode.PULL                      # the load has not moved
    assert out.mass_used == pytest.approx(MQ + e.pull_ramp_n_per_s * 0.5 / G)
    assert out.command.thrust == pytest.approx(out.mass_used * G)
    np.testing.assert_allclose(out.reference.position, r_pull)   # held until lift-off
    np.testing.assert_allclose(out.command.body_rate, 0.0, atol=1e-12)


def test_raise_mass_by_experiment_and_the_estimate_restarts_from_the_held_weight():
    masses = {}
    for name in ("sim2d", "sim3d", "no_estimator"):
        e, mem, r_pull, t = _at_pull(name)
        for k in range(100):
            mem, out = geometric_step(mem, _obs(t + 0.01 * k, r_pull), P, e)
        lifted = r_pull + np.array([0.0, 0.0, 0.02])
        mem, out = geometric_step(mem, _obs(t + 1.0, lifted, r_l=(0.0, 0.0, 0.058)), P, e)
        assert mem.mode == LiftMode.RAISE
        masses[name] = out
    assert masses["sim2d"].mass_used == pytest.approx(MQ + ML)                  # (2.34)
    assert masses["no_estimator"].mass_used == pytest.approx(MQ)                # Fig. 2.11
    assert math.isnan(masses["no_estimator"].mass_estimate)
    # sim3d knows m_l: (2.16) fires when the ramp's tension passes m_l g, and the estimate
    # restarts from F / g of that step, m_q + m_l, not from the quadrotor-only m_q
    assert masses["sim3d"].mass_estimate == pytest.approx(MQ + ML, rel=0.01)


def test_integral_limit_default_is_the_dataclass_one():
    data = tomllib.loads(resources.files("mission.lift").joinpath("lift.toml").read_text())
    del data["cascade"]["integral_limit"]
    assert parse_params(data).cascade.integral_limit == CascadeGains.integral_limit == 4.0


def _series(r_q, v_q, r_l, mass):
    n = len(r_q)
    z = np.zeros((n, 3))
    return LiftSeries(np.arange(n) * 0.01, np.zeros(n, int), np.asarray(r_q, float), np.asarray(v_q, float),
                      z, z, np.asarray(r_l, float), np.asarray(mass, float), np.zeros(n))


def test_collision_impulse_is_2_14_and_no_estimate_means_no_estimated_mass():
    r_l = [[0.0, 0.0, 0.0]] * 3
    s = _series([[0, 0, 0.9], [0, 0, 0.995], [0, 0, 1.0]], [[0, 0, 0.4], [0, 0, 0.39], [0, 0, 0.0]], r_l,
                [math.nan] * 3)
    assert collision_impulse(s, 1.0, MQ, ML) == pytest.approx(MQ * ML / (MQ + ML) * 0.39)
    out = summarize(s, np.zeros(3), 1.0, 1.0, (MQ, ML))
    assert out["cable_impulse_n_s"] == pytest.approx(0.052, abs=0.001)   # the text's value at 0.39 m/s
    assert "estimated_mass_kg" not in out
    s = replace(s, mass=np.array([MQ, MQ, MQ + ML]))
    assert summarize(s, np.zeros(3), 1.0)["estimated_mass_kg"] == pytest.approx(MQ + ML)
