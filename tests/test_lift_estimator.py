"""Bounded-gain-forgetting mass estimator (2.41)-(2.45) on synthetic vertical dynamics."""

from dataclasses import replace

import numpy as np
import pytest

from mission.lift.params import load_params
from mission.lift.estimator import BgfParams, bgf_step, forgetting_rate, initial_state, mass_estimate, regressor

G, MQ, ML, DT = 9.81, 0.531, 0.178, 0.01
# The bundled lift.toml tuning, with the regression (2.42) as printed (4 parameters).
PARAMS = replace(load_params().estimator, structure="full")


def run(t_end, noise_std=0.0, seed=0, params=PARAMS):
    """Closed-form vertical dynamics m a = F - m g; mass jumps to m_q + m_l at 5 s (Raise)."""
    rng = np.random.default_rng(seed)
    state = initial_state(MQ, params, G)
    masses, norms = [], []
    for k in range(int(round(t_end / DT))):
        t = k * DT
        m = MQ if t < 5.0 else MQ + ML
        # Thrust a tracking controller would produce on a maneuvering reference.
        thrust = MQ * G * (1.0 + 0.3 * np.sin(1.3 * t)) + (m - MQ) * G
        a = np.array([0.0, 0.0, thrust / m - G]) + noise_std * rng.standard_normal(3)
        state = bgf_step(state, regressor(thrust, np.eye(3)), a, DT, params)
        masses.append(mass_estimate(state, params))
        norms.append(np.linalg.norm(state.p, 2))
    return np.array(masses), np.array(norms), state


def test_converges_to_quadrotor_then_system_mass():
    masses, norms, state = run(20.0)
    assert masses[int(4.9 / DT)] == pytest.approx(MQ, rel=0.05)
    assert np.all(np.abs(masses[int(10.0 / DT):] / (MQ + ML) - 1.0) < 0.05)
    assert state.theta[3] == pytest.approx(-G, rel=0.05)
    assert np.all(norms <= PARAMS.k_0 * (1 + 1e-9))


def test_converges_with_accelerometer_noise():
    masses, norms, _ = run(20.0, noise_std=0.1, seed=7)
    assert np.all(np.abs(masses[int(10.0 / DT):] / (MQ + ML) - 1.0) < 0.05)
    assert np.all(norms <= PARAMS.k_0 * (1 + 1e-9))


def test_gain_stays_bounded_without_excitation():
    # With W = 0 forgetting alone inflates P; (2.45) stops it at k_0, and it does get close.
    state = initial_state(MQ, PARAMS, G)
    for _ in range(20000):
        state = bgf_step(state, np.zeros((3, 4)), np.zeros(3), DT, PARAMS)
        assert np.linalg.norm(state.p, 2) <= PARAMS.k_0 * (1 + 1e-9)
    assert np.linalg.norm(state.p, 2) > 0.9 * PARAMS.k_0
    assert forgetting_rate(state.p, PARAMS) < 0.1 * PARAMS.gamma_0
    np.testing.assert_allclose(state.p, state.p.T)


def test_unbounded_forgetting_would_blow_up():
    # Same run with k_0 huge: P grows like exp(gamma_0 t), which is what (2.45) prevents.
    loose = BgfParams(gamma_0=0.5, k_0=1e12, p_0=PARAMS.p_0)
    state = initial_state(MQ, loose, G)
    for _ in range(2000):
        state = bgf_step(state, np.zeros((3, 4)), np.zeros(3), DT, loose)
    assert np.linalg.norm(state.p, 2) == pytest.approx(np.exp(0.5 * 20.0), rel=1e-3)  # P_0 norm is 1


def test_step_too_long_for_bound_rejected():
    with pytest.raises(ValueError):
        bgf_step(initial_state(MQ, PARAMS), np.zeros((3, 4)), np.zeros(3), 3.0, PARAMS)


def test_regressor_and_hover_fixed_point():
    w = regressor(7.0, np.eye(3))
    np.testing.assert_allclose(w, [[0, 1, 0, 0], [0, 0, 1, 0], [7.0, 0, 0, 1]])
    state = initial_state(MQ, PARAMS, G)
    after = bgf_step(state, regressor(MQ * G, np.eye(3)), np.zeros(3), DT, PARAMS)
    np.testing.assert_allclose(after.theta, state.theta, atol=1e-12)


def test_known_gravity_structure_identifies_mass_at_constant_thrust():
    # Hover of the system m_q + m_l at constant thrust: a = 0, F = (m_q + m_l) g. The weight being
    # known, one row gives 1/m = g / F; the estimate starts at m_q and must reach m_q + m_l.
    known = load_params().estimator
    assert known.structure == "known_gravity"
    state = initial_state(MQ, known, G)
    thrust = (MQ + ML) * G
    from mission.lift.estimator import regression
    for _ in range(500):
        w, y = regression(thrust, np.eye(3), np.zeros(3), known, G)
        state = bgf_step(state, w, y, DT, known)
    assert mass_estimate(state, known) == pytest.approx(MQ + ML, rel=0.01)
