"""The realism models act where a real vehicle meets them: drag and wind as forces in the
physics, latency and thrust error on the setpoint, noise on HIGHRES_IMU and on the mocap
stream the missions observe; ``ideal`` changes nothing (vehicles/realism_models.py)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from bridge.params import ParamError, parse_params
from bridge.participant import StepInfo, in_process
from bridge.schemas.mocap import MocapSample
from bridge.schemas.state import BodyState
from mission.kit.differentiator import MocapDifferentiator
from vehicles import quadrotor, quadrotor_participant
from vehicles.attitude_control import AttitudeCommand
from vehicles.load import RAISE, initial_load_state
from vehicles.params import load_load_params, load_quadrotor_params
from vehicles.quadrotor import ExternalForce
from vehicles.quadrotor_participant import Params as QuadParams
from vehicles.realism import profile, resolve

P = load_quadrotor_params()
LP = load_load_params()
STEP_US = 10_000


def _hover_state(n: int, with_load: bool):
    positions = np.array([[0.3 * i, 0.0, 1.5] for i in range(n)])
    load = None
    extra = 0.0
    if with_load:
        load = initial_load_state(LP, positions, positions - [0.0, 0.0, LP.cable_length_m])
        extra = LP.mass_kg
    rotors = (P.mass_kg + extra) * P.gravity_m_s2 / 4
    state = quadrotor.initial_state(P, positions, rotor_thrust_n=rotors, load=load)
    state = dataclasses.replace(state, on_ground=np.zeros(n, dtype=bool))
    return state, AttitudeCommand.hover(P, n, extra)


def test_a_constant_external_force_adds_exactly_f_over_m_to_the_translation():
    state, command = _hover_state(1, with_load=False)
    force = np.array([[0.05, -0.02, 0.01]])
    free = quadrotor.step(P, state, command, 0.01)
    pushed = quadrotor.step(P, state, command, 0.01, external=ExternalForce(force))
    a = force[0] / P.mass_kg
    np.testing.assert_allclose(pushed.velocity - free.velocity, [a * 0.01], atol=1e-12)
    np.testing.assert_allclose(pushed.position - free.position, [0.5 * a * 0.01 ** 2], atol=1e-12)
    np.testing.assert_array_equal(pushed.rotation, free.rotation)  # rotation is not touched


@pytest.mark.parametrize("n", [2, 16])  # scalar path and batched path
def test_external_forces_on_quadrotor_and_load_agree_between_the_paths(n):
    state, command = _hover_state(n, with_load=True)
    assert (state.load.mode == RAISE).all()
    rng = np.random.default_rng(3)
    for _ in range(30):
        external = ExternalForce(0.05 * rng.standard_normal((n, 3)), 0.02 * rng.standard_normal((n, 3)))
        scalar = quadrotor.step_scalar(P, state, command, 0.01, load_params=LP, external=external)
        batched = quadrotor.step_batched(P, state, command, 0.01, load_params=LP, external=external)
        np.testing.assert_allclose(scalar.position, batched.position, atol=1e-12)
        np.testing.assert_allclose(scalar.load.position, batched.load.position, atol=1e-12)
        np.testing.assert_allclose(scalar.load.tension_n, batched.load.tension_n, atol=1e-9)
        np.testing.assert_array_equal(scalar.load.mode, batched.load.mode)
        state = batched


def test_a_horizontal_push_on_a_hanging_load_swings_it_away_and_loads_the_cable():
    state, command = _hover_state(1, with_load=True)
    push = ExternalForce(np.zeros((1, 3)), np.array([[0.2, 0.0, 0.0]]))
    for _ in range(20):
        state = quadrotor.step(P, state, command, 0.01, load_params=LP, external=push)
    assert state.load.mode[0] == RAISE
    # the load moves with the push; the quadrotor is dragged along through the cable, less
    assert state.load.position[0, 0] > 0.002
    assert 0.0 < state.position[0, 0] < state.load.position[0, 0]


def _mounted(tmp_path, realism: str, seed: int = 0, **extra):
    params = {"position": [0.0, 0.0, 0.0], "realism": realism, "timeseries": False, **extra}
    (tmp_path / realism).mkdir(parents=True)
    return in_process(quadrotor_participant, "quad1", params, tmp_path / realism, seed=seed)


def _published(mounted, steps: int) -> tuple[list[MocapSample], list[bytes]]:
    samples, states = [], []
    for k in range(steps):
        mounted.step(StepInfo(k, k * STEP_US, STEP_US), [])
        _, _, raw = mounted.context.take_outbox()
        mounted.context.run_deferred()
        for _, key, payload in raw:
            if key.endswith("mocap/quad1"):
                samples.append(MocapSample.decode(payload))
            elif key.endswith("state/quad1"):
                states.append(payload)
    mounted.close()
    return samples, states


def test_ideal_mocap_is_the_exact_pose_every_step(tmp_path):
    samples, states = _published(_mounted(tmp_path, "ideal"), 20)
    assert len(samples) == len(states) == 20
    for k, (sample, payload) in enumerate(zip(samples, states)):
        truth = BodyState.decode(payload)
        assert sample.t_us == sample.delivered_us == truth.t_us == (k + 1) * STEP_US
        np.testing.assert_array_equal(sample.position, truth.position)
        np.testing.assert_array_equal(sample.attitude_q, truth.attitude_q)


def test_lab_mocap_is_late_by_its_latency_and_noisy_by_its_sigma(tmp_path):
    lab = profile("lab").mocap
    mounted = _mounted(tmp_path, "lab")
    samples, _ = _published(mounted, 400)
    steps_per_sample = lab.steps_per_sample(STEP_US)
    assert len(samples) == 400 // steps_per_sample
    late = [s.latency_us for s in samples[5:]]
    assert set(late) == {lab.latency_samples * steps_per_sample * STEP_US}
    # a vehicle resting on the ground: the spread of the samples is the mocap noise
    spread = np.std([s.position for s in samples], axis=0)
    np.testing.assert_allclose(spread, lab.position_sigma_m, rtol=0.25)


def test_realism_noise_is_the_seed_s_same_bytes_and_another_seed_s_others(tmp_path):
    runs = [_published(_mounted(tmp_path / f"{i}", "lab", seed=seed), 50)[0]
            for i, seed in enumerate((4, 4, 5))]
    first, again, other = ([s.encode() for s in run] for run in runs)
    assert first == again
    assert first != other


def test_ideal_does_not_depend_on_the_seed(tmp_path):
    one = _published(_mounted(tmp_path / "a", "ideal"), 30)
    other = _published(_mounted(tmp_path / "b", "ideal", seed=9), 30)
    assert [s.encode() for s in one[0]] == [s.encode() for s in other[0]]
    assert one[1] == other[1]


def test_realism_overrides_are_checked_with_the_model_and_field_named():
    parsed = parse_params(QuadParams, {"realism": "lab", "realism_overrides": {"wind": {"mean_m_s": [1, 0, 0]}}})
    assert resolve(parsed.realism, parsed.realism_overrides).wind.mean_m_s == (1.0, 0.0, 0.0)
    with pytest.raises(ParamError, match=r"realism_overrides\.wind\.mean: unknown parameter; did you mean 'mean_m_s'"):
        parse_params(QuadParams, {"realism_overrides": {"wind": {"mean": 1}}})
    with pytest.raises(ParamError, match=r"realism_overrides\.wnd"):
        parse_params(QuadParams, {"realism_overrides": {"wnd": {}}})
    with pytest.raises(ParamError, match=r"realism"):
        parse_params(QuadParams, {"realism": "field"})


def test_the_differentiator_recovers_a_ramp_and_cuts_white_noise():
    diff = MocapDifferentiator()
    velocity = np.array([0.5, -0.2, 0.1])
    for k in range(20):
        v, a = diff.update(k * STEP_US, velocity * k * 0.01)
    np.testing.assert_allclose(v, velocity, atol=1e-12)
    np.testing.assert_allclose(a, 0.0, atol=1e-9)
    assert diff.update(19 * STEP_US, [9.0, 9.0, 9.0])[0] is v  # a repeated stamp changes nothing
    rng = np.random.default_rng(0)
    diff = MocapDifferentiator()
    estimates = [diff.update(k * STEP_US, 1e-3 * rng.standard_normal(3))[0] for k in range(20000)]
    # (r_k - r_{k-6}) / (6 dt): sigma sqrt(2) / 0.06 = 0.0236 m/s for 1 mm noise
    np.testing.assert_allclose(np.std(estimates[10:], axis=0), np.sqrt(2) * 1e-3 / 0.06, rtol=0.05)


def test_rovers_publish_mocap_too_exact_on_ideal_and_noisy_on_lab(tmp_path):
    from vehicles import rover_participant

    streams = {}
    for realism in ("ideal", "lab"):
        (tmp_path / realism).mkdir()
        mounted = in_process(rover_participant, "rover", {"position": [1.0, 2.0, 0.0], "yaw_deg": 30.0,
                                                          "realism": realism, "timeseries": False},
                             tmp_path / realism)
        samples = []
        for k in range(200):
            mounted.step(StepInfo(k, k * STEP_US, STEP_US), [])
            samples += [MocapSample.decode(p) for _, key, p in mounted.context.take_outbox()[2]
                        if key.endswith("mocap/rover")]
            mounted.context.run_deferred()
        mounted.close()
        streams[realism] = samples
    ideal, lab = streams["ideal"], streams["lab"]
    assert len(ideal) == len(lab) == 200
    np.testing.assert_array_equal(ideal[-1].position, [1.0, 2.0, 0.0])
    np.testing.assert_allclose(ideal[-1].attitude_q, [np.cos(np.radians(15)), 0, 0, np.sin(np.radians(15))])
    assert {s.latency_us for s in lab[5:]} == {10_000}
    np.testing.assert_allclose(np.std([s.position for s in lab], axis=0), 1e-3, rtol=0.3)
