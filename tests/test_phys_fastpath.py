"""The float path for small batches (vehicles.quadrotor_scalar) against the numpy batch path.

Both integrate the same model with the same integrator; they differ by rounding (order of
sums, BLAS kernels with fused multiply-adds, libm against numpy's trigonometry), which
stays below 1e-12 of each field's scale.
"""

import numpy as np
import pytest

from vehicles import load as load_model
from vehicles import quadrotor as q
from vehicles.attitude_control import AttitudeCommand
from vehicles.params import load_load_params, load_quadrotor_params

P = load_quadrotor_params()
LP = load_load_params()
FIELDS = ("position", "velocity", "rotation", "angular_rate", "rotor_thrust", "acceleration",
          "yaw_setpoint_rad")
LOAD_FIELDS = ("position", "velocity", "tension_n", "impulse_n_s")


def _assert_close(a, b, what):
    for name in FIELDS:
        x, y = getattr(a, name), getattr(b, name)
        scale = max(1.0, float(np.abs(x).max()))
        np.testing.assert_allclose(y, x, rtol=0.0, atol=1e-12 * scale, err_msg=f"{what}: {name}")
    np.testing.assert_array_equal(a.on_ground, b.on_ground, err_msg=what)
    if a.load is not None:
        np.testing.assert_array_equal(a.load.mode, b.load.mode, err_msg=f"{what}: mode")
        for name in LOAD_FIELDS:
            x, y = getattr(a.load, name), getattr(b.load, name)
            scale = max(1.0, float(np.abs(x).max()))
            np.testing.assert_allclose(y, x, rtol=0.0, atol=1e-12 * scale, err_msg=f"{what}: load {name}")


def _rig(n: int, rng: np.random.Generator):
    """n quadrotors, half on the ground next to their load, half in the air with it hanging."""
    quad = np.zeros((n, 3))
    quad[:, 0] = 3.0 * np.arange(n)
    airborne = np.arange(n) % 2 == 1
    quad[airborne, 2] = 2.0
    load = quad.copy()
    load[:, 0] += rng.uniform(-0.5, 0.5, n)
    load[:, 2] = np.where(airborne, 2.0 - LP.cable_length_m, load_model.contact_height(LP, 0.0))
    load[airborne, 0] = quad[airborne, 0]
    quad[0, 2], load[0, 0] = load[0, 2] + LP.cable_length_m, quad[0, 0]  # row 0: taut, Pull
    attached = np.arange(n) != n - 1          # the last row has no load: Detached
    loads = load_model.initial_load_state(LP, quad, load, P.ground_height_m, attached=attached)
    state = q.initial_state(P, quad, yaw=rng.uniform(-3, 3, n), rotor_thrust_n=P.weight_n / 4,
                            load=loads)
    return state


def _command(n: int, rng: np.random.Generator, k: int) -> AttitudeCommand:
    hover = (P.mass_kg + LP.mass_kg) * P.gravity_m_s2
    thrust = hover * rng.uniform(0.6, 1.5, n)
    if k % 7 == 0:
        thrust[k % n] = 0.0                   # a dropped rotor now and then: slack, landing
    roll, armed = rng.uniform(-0.4, 0.4, n), rng.uniform(size=n) > 0.05
    # row 0 lifts gently with less than its load's weight: cable taut, load held (Pull)
    thrust[0], roll[0], armed[0] = (P.mass_kg + 0.5 * LP.mass_kg) * P.gravity_m_s2, 0.0, True
    if k < 100:
        thrust[-1] = 0.0                          # the last row (no load) falls: touchdown
    return AttitudeCommand(roll, rng.uniform(-0.4, 0.4, n) * (np.arange(n) > 0),
                           rng.uniform(-2, 2, n), thrust, armed=armed)


def test_float_path_matches_batched_path_step_by_step_through_all_load_modes():
    rng = np.random.default_rng(7)
    n = 6
    state = _rig(n, rng)
    seen, impulses, landings = set(), 0, 0
    for k in range(300):
        cmd = _command(n, rng, k)
        ref = q.step_batched(P, state, cmd, 0.01, None, LP)
        fast = q.step_scalar(P, state, cmd, 0.01, None, LP)
        _assert_close(ref, fast, f"step {k}")
        seen |= set(ref.load.mode.tolist())
        impulses += int(np.count_nonzero(ref.load.impulse_n_s))
        landings += int(np.count_nonzero(ref.on_ground & ~state.on_ground))
        state = ref
    # the comparison covered every mode of the automaton, cable collisions and touchdowns
    assert seen == {int(m) for m in load_model.LoadMode}
    assert impulses > 0 and landings > 0


def test_float_path_matches_batched_path_in_rate_mode_mixed_with_attitude_rows():
    """PX4 rate mode (body rates + thrust): both paths apply the same rate loop, per row."""
    rng = np.random.default_rng(5)
    n = 6
    state = _rig(n, rng)
    rate_rows = 0
    for k in range(300):
        cmd = _command(n, rng, k)
        rates = rng.uniform(-1.5, 1.5, (n, 3))
        rates[2 * np.arange(n // 2) + k % 2] = np.nan     # half the rows stay in attitude mode
        rates[0, 2] = 5.0 * np.sign(rates[0, 2])          # above MC_YAWRATE_MAX: clipped alike
        cmd = AttitudeCommand(cmd.roll_rad, cmd.pitch_rad, cmd.yaw_rate_rad_s, cmd.thrust_n, cmd.armed,
                              body_rate_rad_s=rates)
        ref = q.step_batched(P, state, cmd, 0.01, None, LP)
        _assert_close(ref, q.step_scalar(P, state, cmd, 0.01, None, LP), f"step {k}")
        rate_rows += int(cmd.rate_mode().sum())
        state = ref
    assert rate_rows >= 300 * (n // 2) - 300


def test_rate_mode_tracks_a_commanded_body_rate():
    """In rate mode the vehicle turns at the commanded rate (the attitude setpoint is ignored)."""
    state = q.initial_state(P, np.array([[0.0, 0.0, 2.0]]), rotor_thrust_n=P.weight_n / 4)
    hover = np.array([P.weight_n])
    cmd = AttitudeCommand(np.zeros(1), np.zeros(1), np.zeros(1), hover, body_rate_rad_s=np.array([[0.3, 0.0, 0.0]]))
    for _ in range(20):
        state = q.step(P, state, cmd, 0.01)
    # K_Omega / J_xx = 36 /s and a 20 ms rotor lag: after 0.2 s the roll rate is the commanded one
    assert state.angular_rate[0] == pytest.approx([0.3, 0.0, 0.0], abs=5e-3)
    roll = np.arctan2(state.rotation[0, 2, 1], state.rotation[0, 2, 2])
    assert 0.04 < roll < 0.06                      # about 0.3 rad/s * (0.2 s - 1/36 s lag)


def test_float_path_matches_batched_path_without_load_and_with_armed_none():
    rng = np.random.default_rng(3)
    n = 5
    state = q.initial_state(P, np.column_stack((np.arange(n), np.zeros(n), rng.uniform(0, 3, n))))
    for k in range(100):
        cmd = _command(n, rng, k)
        cmd = AttitudeCommand(cmd.roll_rad, cmd.pitch_rad, cmd.yaw_rate_rad_s, cmd.thrust_n * 0.7)
        ref = q.step_batched(P, state, cmd, 0.02)
        _assert_close(ref, q.step_scalar(P, state, cmd, 0.02), f"step {k}")
        state = ref
    assert state.load is None


def test_vehicle_trajectory_does_not_depend_on_batch_size():
    """A vehicle flown alone (float path) and inside a batch of 50 (numpy path) agree."""
    rng = np.random.default_rng(11)
    n = 50
    big = _rig(n, rng)
    one = _rig(n, np.random.default_rng(11))
    pick = 1                                   # airborne with a hanging load
    one = q.QuadrotorState(*(getattr(one, f)[pick:pick + 1] for f in (
        "position", "velocity", "rotation", "angular_rate", "rotor_thrust", "acceleration",
        "on_ground", "yaw_setpoint_rad")), load=load_model.LoadState(
        *(getattr(one.load, f)[pick:pick + 1] for f in ("position", "velocity", "mode", "tension_n",
                                                          "impulse_n_s"))))
    hover = (P.mass_kg + LP.mass_kg) * P.gravity_m_s2
    for k in range(200):
        roll = 0.1 * np.sin(0.05 * k)
        cmd_big = AttitudeCommand(np.full(n, roll), np.full(n, -0.05), np.full(n, 0.2), np.full(n, hover))
        cmd_one = AttitudeCommand(np.array([roll]), np.array([-0.05]), np.array([0.2]), np.array([hover]))
        big = q.step(P, big, cmd_big, 0.01, None, LP)
        one = q.step(P, one, cmd_one, 0.01, None, LP)
    np.testing.assert_allclose(one.position[0], big.position[pick], rtol=0, atol=1e-11)
    np.testing.assert_allclose(one.load.position[0], big.load.position[pick], rtol=0, atol=1e-11)
    assert one.load.mode[0] == big.load.mode[pick] == load_model.RAISE
    # and it did fly: 2 s of tilted hover moved it
    assert np.linalg.norm(one.position[0] - [3.0, 0.0, 2.0]) > 0.05


def test_float_path_outputs_are_fresh_contiguous_arrays():
    state = _rig(2, np.random.default_rng(1))
    out = q.step_scalar(P, state, _command(2, np.random.default_rng(2), 1), 0.01, None, LP)
    arrays = [getattr(out, name) for name in FIELDS] + [getattr(out.load, f) for f in LOAD_FIELDS]
    for i, arr in enumerate(arrays):
        assert arr.flags["C_CONTIGUOUS"]
        assert not any(np.shares_memory(arr, other) for other in arrays[i + 1:])
    assert out.rotation.shape == (2, 3, 3) and out.load.mode.dtype == np.int8
    assert out.on_ground.dtype == bool
