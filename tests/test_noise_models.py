"""Statistics of the realism models (vehicles/noise, vehicles/realism) over long samples.

Tolerances are a few standard errors of the estimate at the sample size used: for n
independent normal samples the mean has SE sigma / sqrt(n) and the variance a relative SE
sqrt(2 / n); for a Gauss-Markov chain of length T the number of independent samples is
about T / (2 tau) per chain.
"""

import dataclasses
import math

import numpy as np
import pytest

from bridge.geometry import rotation_from_euler_zxy
from bridge.params import ParamError, parse_params
from vehicles.noise import delay, drag, imu, mocap, thrust, wind
from vehicles.noise.gauss_markov import GaussMarkov
from vehicles.realism import PROFILES, RealismParams, profile
from vehicles.so3 import expm_so3, vee


def rng(seed=0):
    return np.random.default_rng(seed)


# --- Gauss-Markov --------------------------------------------------------------------------
def gm_samples(process, chains, steps, dt, seed=0):
    g = rng(seed)
    state = process.initial((chains, 3), g)
    out = np.empty((steps, chains, 3))
    for k in range(steps):
        state = process.step(state, dt, g)
        out[k] = state.value
    return out


def autocorrelation(x, lag):
    a, b = x[:-lag].ravel(), x[lag:].ravel()
    return float(np.mean(a * b) / np.sqrt(np.mean(a * a) * np.mean(b * b)))


def test_gauss_markov_mean_variance_and_correlation_time():
    process = GaussMarkov(sigma=0.5, tau_s=0.2)
    dt, steps, chains = 0.01, 2000, 200
    x = gm_samples(process, chains, steps, dt)
    n_eff = chains * 3 * steps * dt / (2 * process.tau_s)         # 30 000
    assert abs(x.mean()) < 5 * process.sigma / math.sqrt(n_eff)
    assert x.var() / process.sigma ** 2 == pytest.approx(1.0, abs=5 * math.sqrt(2 / n_eff))
    lag = round(process.tau_s / dt)
    assert autocorrelation(x, lag) == pytest.approx(math.exp(-1), abs=0.03)
    assert autocorrelation(x, 1) == pytest.approx(process.correlation(dt), abs=0.01)
    assert autocorrelation(x, 3 * lag) == pytest.approx(math.exp(-3), abs=0.03)


def test_gauss_markov_discretisation_is_exact_for_a_step_as_long_as_tau():
    process = GaussMarkov(sigma=2.0, tau_s=0.05)
    x = gm_samples(process, chains=2000, steps=50, dt=0.05)       # 300 000 samples, lag 1 = tau
    assert x.std() == pytest.approx(2.0, rel=0.01)
    assert autocorrelation(x, 1) == pytest.approx(math.exp(-1), abs=0.01)


def test_gauss_markov_from_zero_grows_to_the_closed_form_variance():
    process = GaussMarkov(sigma=1.0, tau_s=1.0)
    g = rng(3)
    state = process.initial((20000, 3))
    assert not state.value.any()
    for _ in range(50):
        state = process.step(state, 0.01, g)
    expected = 1.0 - math.exp(-2 * 0.5 / 1.0)                     # sigma^2 (1 - e^{-2t/tau})
    assert state.value.var() == pytest.approx(expected, rel=5 * math.sqrt(2 / 60000))


# --- IMU ----------------------------------------------------------------------------------
LAB_IMU = PROFILES["lab"].imu


def test_imu_white_noise_variance_is_density_squared_over_dt():
    p = dataclasses.replace(LAB_IMU, accel_bias_random_walk=0.0, gyro_bias_random_walk=0.0,
                            accel_turn_on_bias_sigma=0.0, gyro_turn_on_bias_sigma=0.0)
    g, dt, count, steps = rng(1), 0.002, 500, 100
    state = imu.initial_state(p, count, g)
    f_true = np.tile([0.0, 0.0, 9.81], (count, 1))
    w_true = np.tile([0.1, -0.2, 0.3], (count, 1))
    accel_err, gyro_err = [], []
    for _ in range(steps):
        state, a, w = imu.measure(p, state, f_true, w_true, dt, g)
        accel_err.append(a - f_true)
        gyro_err.append(w - w_true)
    n = count * 3 * steps                                         # 150 000 independent samples
    for err, density in ((np.array(accel_err), p.accel_noise_density),
                         (np.array(gyro_err), p.gyro_noise_density)):
        sigma = density / math.sqrt(dt)
        assert abs(err.mean()) < 5 * sigma / math.sqrt(n)
        assert err.var() / sigma ** 2 == pytest.approx(1.0, abs=5 * math.sqrt(2 / n))


def test_imu_bias_random_walk_variance_grows_linearly_with_time():
    p = imu.ImuNoiseParams(accel_bias_random_walk=6e-3, gyro_bias_random_walk=4e-5)
    g, dt, count = rng(2), 0.01, 2000
    state = imu.initial_state(p, count, g)
    zeros = np.zeros((count, 3))
    checkpoints = {250: None, 500: None, 1000: None}
    for k in range(1, 1001):
        state, a, w = imu.measure(p, state, zeros, zeros, dt, g)
        if k in checkpoints:
            checkpoints[k] = (state.accel_bias.var(), state.gyro_bias.var())
    tol = 5 * math.sqrt(2 / (count * 3))                          # relative, 6000 samples
    for k, (va, vg) in checkpoints.items():
        t = k * dt
        assert va / (p.accel_bias_random_walk ** 2 * t) == pytest.approx(1.0, abs=tol)
        assert vg / (p.gyro_bias_random_walk ** 2 * t) == pytest.approx(1.0, abs=tol)
    # with no white noise, the measurement is the true value plus the bias of that sample
    state2, a, _ = imu.measure(p, state, zeros, zeros, dt, g)
    np.testing.assert_array_equal(a, state.accel_bias)


def test_imu_turn_on_bias_spread():
    state = imu.initial_state(LAB_IMU, 20000, rng(4))
    assert state.accel_bias.std() == pytest.approx(LAB_IMU.accel_turn_on_bias_sigma, rel=0.02)
    assert state.gyro_bias.std() == pytest.approx(LAB_IMU.gyro_turn_on_bias_sigma, rel=0.02)


# --- motion capture -----------------------------------------------------------------------
def test_mocap_latency_is_exactly_the_configured_samples_and_holds_between_samples():
    p = mocap.MocapParams(rate_hz=50, latency_samples=3)          # 20 ms = 2 bus steps of 10 ms
    step_us, every = 10_000, 2
    assert p.steps_per_sample(step_us) == every
    state, rot = mocap.initial_state(p), np.tile(np.eye(3), (2, 1, 1))
    for tick in range(40):
        truth = np.full((2, 3), float(tick))
        state, pos, r, fresh = mocap.step(p, state, tick, step_us, truth, rot, rng())
        last_sample = tick - tick % every
        assert fresh == (tick % every == 0)
        assert np.all(pos == max(last_sample - p.latency_samples * every, 0))
        assert r is rot
    load_state, g = mocap.initial_state(PROFILES["lab"].mocap), rng(8)
    load_state, pos, r, _ = mocap.step(PROFILES["lab"].mocap, load_state, 0, step_us, np.zeros((2, 3)), None, g)
    assert r is None and pos.any()                                 # a ball: position only


@pytest.mark.parametrize("rate_hz", [30, 200, 300, 7])
def test_mocap_refuses_a_rate_that_is_not_whole_bus_steps(rate_hz):
    with pytest.raises(ValueError, match="mocap rate"):
        mocap.MocapParams(rate_hz=rate_hz).steps_per_sample(10_000)


def test_mocap_position_and_attitude_noise():
    p = PROFILES["lab"].mocap
    count, g = 20000, rng(5)
    truth_r = rotation_from_euler_zxy(np.full(count, 0.3), np.full(count, -0.2), np.full(count, 1.0))
    truth_p = np.tile([1.0, -2.0, 0.5], (count, 1))
    state = mocap.initial_state(p)
    samples_p, samples_eta = [], []
    for tick in range(p.latency_samples + 3):
        state, pos, r, fresh = mocap.step(p, state, tick, 10_000, truth_p, truth_r, g)
        if tick >= p.latency_samples:
            samples_p.append(pos - truth_p)
            rel = np.swapaxes(truth_r, 1, 2) @ r
            samples_eta.append(vee(0.5 * (rel - np.swapaxes(rel, 1, 2))))   # sin of the angle
            np.testing.assert_allclose(np.swapaxes(r, 1, 2) @ r, np.tile(np.eye(3), (count, 1, 1)),
                                       atol=1e-12)
    n = count * 3 * 3
    err = np.array(samples_p)
    assert abs(err.mean()) < 5 * p.position_sigma_m / math.sqrt(n)
    assert err.std() / p.position_sigma_m == pytest.approx(1.0, abs=5 / math.sqrt(2 * n))
    assert np.array(samples_eta).std() / p.attitude_sigma_rad == pytest.approx(1.0, abs=5 / math.sqrt(2 * n))


# --- thrust -------------------------------------------------------------------------------
def test_thrust_gain_spread_and_battery_sag():
    p = PROFILES["lab"].thrust
    gains = thrust.draw_gains(p, 40000, rng(6))
    assert abs(gains.mean() - 1.0) < 5 * p.gain_sigma / math.sqrt(gains.size)
    assert gains.std() == pytest.approx(p.gain_sigma, rel=0.03)   # clipping at 3.3 sigma: -0.5 %
    assert np.all(np.abs(gains - 1.0) <= p.max_gain_error + 1e-15)
    np.testing.assert_allclose(thrust.gain(p, gains, 0.0), gains)
    np.testing.assert_allclose(thrust.gain(p, gains, p.flight_time_s / 2), gains * (1 - p.sag_fraction / 2))
    np.testing.assert_allclose(thrust.gain(p, gains, 10 * p.flight_time_s), gains * (1 - p.sag_fraction))
    per_rotor = thrust.apply(p, gains[:3], 0.0, np.ones((3, 4)))
    np.testing.assert_allclose(per_rotor, np.repeat(gains[:3, None], 4, axis=1))


# --- drag and wind ------------------------------------------------------------------------
def test_sphere_drag_is_half_rho_cd_area_v_squared_against_the_air_velocity():
    p = PROFILES["lab"].load_drag
    v = np.array([[2.0, 0.0, 0.0], [0.0, 0.0, -3.0]])
    f = drag.drag_force(p, v)
    k = 0.5 * 1.204 * 0.47 * math.pi * 0.038 ** 2
    np.testing.assert_allclose(f, [[-k * 4, 0, 0], [0, 0, k * 9]], rtol=1e-12)
    np.testing.assert_array_equal(drag.drag_force(p, v, wind=v), np.zeros((2, 3)))


def test_rotor_drag_acts_along_body_axes():
    p = drag.DragParams(linear_body_n_s_per_m=(0.3, 0.1, 0.0))
    yawed = rotation_from_euler_zxy(np.zeros(1), np.zeros(1), np.full(1, math.pi / 2))  # x_B = y_W
    f = drag.drag_force(p, np.array([[1.0, 2.0, 5.0]]), rotation=yawed)
    np.testing.assert_allclose(f, [[-0.1, -0.6, 0.0]], atol=1e-15)
    with pytest.raises(ValueError):
        drag.drag_force(p, np.zeros((1, 3)))


def test_wind_mean_and_gust_spread_per_axis():
    p = wind.WindParams(mean_m_s=(1.0, -0.5, 0.0), gust_sigma_m_s=(0.3, 0.2, 0.1),
                        correlation_time_s=0.1)
    g, count, steps, dt = rng(7), 500, 400, 0.01
    state = wind.initial_state(p, count, g)
    v = np.empty((steps, count, 3))
    for k in range(steps):
        state = wind.step(p, state, dt, g)
        v[k] = wind.velocity(p, state)
    n_eff = count * steps * dt / (2 * p.correlation_time_s)       # 10 000 per axis
    for axis in range(3):
        sigma = p.gust_sigma_m_s[axis]
        assert abs(v[..., axis].mean() - p.mean_m_s[axis]) < 5 * sigma / math.sqrt(n_eff)
        assert v[..., axis].std() / sigma == pytest.approx(1.0, abs=5 / math.sqrt(2 * n_eff))
    assert wind.WindParams.dryden_time(10.0, 5.0) == 2.0


# --- latency ------------------------------------------------------------------------------
def test_command_latency_delays_by_whole_steps():
    p = delay.CommandLatencyParams(latency_us=3000)
    line = p.line(1000)
    assert line.length == 3
    out = []
    for k in range(10):
        line, item = line.push(k)
        out.append(item)
    assert out == [0, 0, 0, 0, 1, 2, 3, 4, 5, 6]
    with pytest.raises(ValueError, match="not a multiple"):
        p.line(2000)
    line = delay.CommandLatencyParams().line(10_000)
    assert line.push("setpoint")[1] == "setpoint"


# --- seeds, ideal, parameters -------------------------------------------------------------
def run_every_model(params: RealismParams, seed: int, steps: int = 50) -> bytes:
    """The output bytes of every model over ``steps`` bus steps, one stream per model."""
    count, step_us = 3, 10_000
    dt = step_us / 1e6
    streams = {name: rng(seed * 100 + i) for i, name in enumerate(("imu", "mocap", "thrust", "wind"))}
    imu_state = imu.initial_state(params.imu, count, streams["imu"])
    mocap_state = mocap.initial_state(params.mocap)
    gains = thrust.draw_gains(params.thrust, count, streams["thrust"])
    wind_state = wind.initial_state(params.wind, count, streams["wind"])
    line = params.command_latency.line(step_us)
    position, velocity = np.array([[0.0, 0.0, 1.0]] * count), np.array([[0.5, 0.0, 0.1]] * count)
    rotation = np.tile(np.eye(3), (count, 1, 1))
    chunks = []
    for tick in range(steps):
        imu_state, a, w = imu.measure(params.imu, imu_state, np.tile([0, 0, 9.81], (count, 1)),
                                      np.zeros((count, 3)), dt, streams["imu"])
        mocap_state, p, r, _ = mocap.step(params.mocap, mocap_state, tick, step_us, position, rotation,
                                          streams["mocap"])
        wind_state = wind.step(params.wind, wind_state, dt, streams["wind"])
        air = wind.velocity(params.wind, wind_state)
        f = drag.drag_force(params.drag, velocity, air, rotation) + drag.drag_force(params.load_drag, velocity, air)
        line, command = line.push(np.full(count, float(tick)))
        applied = thrust.apply(params.thrust, gains, tick * dt, command)
        chunks += [a, w, p, r, f, applied]
    return b"".join(np.ascontiguousarray(c, dtype=float).tobytes() for c in chunks)


def test_same_seed_same_bytes_other_seed_other_noise():
    lab = profile("lab")
    assert run_every_model(lab, 1) == run_every_model(lab, 1)
    assert run_every_model(lab, 1) != run_every_model(lab, 2)


def test_ideal_returns_the_input_exactly_and_draws_nothing():
    ideal = profile("ideal")
    assert not ideal.enabled and PROFILES["lab"].enabled
    g = rng(9)
    before = g.bit_generator.state
    f_true, w_true = rng(10).normal(size=(4, 3)), rng(11).normal(size=(4, 3))
    s = imu.initial_state(ideal.imu, 4, g)
    _, a, w = imu.measure(ideal.imu, s, f_true, w_true, 0.01, g)
    assert a is f_true and w is w_true
    rot = expm_so3(rng(12).normal(size=(4, 3)))
    _, p, r, fresh = mocap.step(ideal.mocap, mocap.initial_state(ideal.mocap), 7, 10_000, f_true, rot, g)
    assert p is f_true and r is rot and fresh
    gains = thrust.draw_gains(ideal.thrust, 4, g)
    command = w_true[:, 0]
    assert thrust.apply(ideal.thrust, gains, 100.0, command) is command
    ws = wind.initial_state(ideal.wind, 4, g)
    assert not wind.velocity(ideal.wind, wind.step(ideal.wind, ws, 0.01, g)).any()
    for model in (ideal.drag, ideal.load_drag):
        assert not drag.drag_force(model, f_true, w_true, rot).any()
    assert ideal.command_latency.line(1000).push("x")[1] == "x"
    assert g.bit_generator.state == before
    assert run_every_model(ideal, 1) == run_every_model(ideal, 2)


def test_profiles_are_scenario_parameters():
    assert parse_params(RealismParams, {}) == PROFILES["ideal"]
    parsed = parse_params(RealismParams, {"mocap": {"rate_hz": 100, "position_sigma_m": 1e-3},
                                          "wind": {"gust_sigma_m_s": [0.1, 0.1, 0.0]}})
    assert parsed.mocap.rate_hz == 100 and parsed.wind.gust_sigma_m_s == (0.1, 0.1, 0.0)
    with pytest.raises(ParamError, match="params.imu.gyro_noise_density"):
        parse_params(RealismParams, {"imu": {"gyro_noise_density": -1}})
    with pytest.raises(ParamError, match="did you mean 'latency_us'"):
        parse_params(RealismParams, {"command_latency": {"latency_ms": 10}})
    with pytest.raises(ValueError, match="did you mean 'lab'"):
        profile("lob")
