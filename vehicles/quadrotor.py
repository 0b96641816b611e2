"""Batched 6-DOF quadrotor on SO(3), (2.3), with rotors, onboard attitude loop and load.

One call of :func:`step` advances N vehicles by a bus step (default 0.01 s) in substeps of
1 / physics_rate_hz (default 1 kHz).  Each substep: attitude law (2.37)-(2.40) -> mixer ->
rotor lag and saturation -> thrust F and moment M -> (2.3) / (2.4) with the cable tension of
the load automaton (vehicles.load) -> ground contact.  Integrator: translation exact for the
force held over the substep; body rate by RK4 on Euler's equation; attitude by the
exponential map R <- R exp(h hat(Omega_mid)), so R stays on SO(3) (docs/vehicles.md).
"""

from __future__ import annotations

import dataclasses
import functools
from typing import Protocol

import numpy as np

from bridge.geometry import euler_zxy_from_rotation, level_rotation, rotation_from_yaw, wrap_pi
from vehicles import load as load_model
from vehicles import quadrotor_scalar
from vehicles.attitude_control import AttitudeCommand, attitude_moment, prepare_setpoint
from vehicles.params import LoadParams, QuadrotorParams, substeps
from vehicles.rotor import allocation_matrix, lag_factor, mixer_matrix, rotor_lag
from vehicles.so3 import cayley_so3, reorthonormalize

__all__ = ["AttitudeCommand", "ExternalForce", "QuadrotorModel", "QuadrotorState", "VehicleModel",
           "initial_state",
           "specific_force_body", "step", "step_batched", "step_scalar"]

# Batches up to this size step vehicle by vehicle on Python floats (vehicles.quadrotor_scalar):
# for so few vehicles numpy's per-call overhead, not the arithmetic, sets the cost of the
# batched step (measured crossover 15-25 vehicles, docs/vehicles.md "Fast path").
SCALAR_MAX_VEHICLES = 12


class VehicleModel(Protocol):
    """A vehicle model steps its batched state under a command over dt with a generator."""

    def step(self, state, command, dt_s: float, rng: np.random.Generator | None): ...


@dataclasses.dataclass(frozen=True, eq=False)
class QuadrotorState:
    """Batched quadrotor state for N vehicles (all arrays have leading axis N).

    Attributes
    ----------
    position : numpy.ndarray
        r_q, centre of mass, m, ENU, shape (N, 3).
    velocity : numpy.ndarray
        v_q, m/s, ENU, shape (N, 3).
    rotation : numpy.ndarray
        R, body (x fwd, y left, z up) to world, shape (N, 3, 3).
    angular_rate : numpy.ndarray
        Omega, rad/s, body frame, shape (N, 3) (what a gyro reads).
    rotor_thrust : numpy.ndarray
        Rotor thrusts f_i after lag, N, shape (N, 4), order in vehicles.rotor.
    acceleration : numpy.ndarray
        dv_q/dt over the last substep incl. contact and cable, m/s^2, ENU, shape (N, 3).
    on_ground : numpy.ndarray
        Resting on the ground plane, bool, shape (N,).
    yaw_setpoint_rad : numpy.ndarray
        Heading setpoint psi_ref of the FCU, integrated from the yaw-rate command and reset
        to the heading while on the ground or disarmed, rad, shape (N,).
    load : LoadState or None
        Cable-suspended loads (vehicles.load), one row per vehicle, or None.
    """

    position: np.ndarray
    velocity: np.ndarray
    rotation: np.ndarray
    angular_rate: np.ndarray
    rotor_thrust: np.ndarray
    acceleration: np.ndarray
    on_ground: np.ndarray
    yaw_setpoint_rad: np.ndarray
    load: load_model.LoadState | None = None


@dataclasses.dataclass(frozen=True, eq=False)
class ExternalForce:
    """Forces besides rotors, gravity, cable and ground, held over one bus step (drag, wind).

    Attributes
    ----------
    body_n : numpy.ndarray
        Force on each quadrotor, N, ENU, shape (N, 3).
    load_n : numpy.ndarray or None
        Force on each load, N, ENU, shape (N, 3); it acts while the load is in the air
        (on the ground the ground holds it).
    """

    body_n: np.ndarray
    load_n: np.ndarray | None = None


def initial_state(params: QuadrotorParams, positions: np.ndarray, yaw: float | np.ndarray = 0.0,
                  rotor_thrust_n: float | np.ndarray = 0.0,
                  load: load_model.LoadState | None = None) -> QuadrotorState:
    """Vehicles at rest, level, at ``positions`` (N, 3) m ENU with heading ``yaw`` rad.

    ``rotor_thrust_n`` sets the initial rotor thrusts (e.g. m_q g / 4 for a hovering start).
    """
    p = np.array(positions, dtype=float).reshape(-1, 3)
    n = p.shape[0]
    yaw_arr = np.broadcast_to(np.asarray(yaw, dtype=float), (n,))
    r = rotation_from_yaw(yaw_arr)
    rotors = np.broadcast_to(np.asarray(rotor_thrust_n, dtype=float), (n, 4)).copy()
    on_ground = p[:, 2] <= params.ground_height_m
    p[:, 2] = np.maximum(p[:, 2], params.ground_height_m)
    return QuadrotorState(p, np.zeros((n, 3)), r, np.zeros((n, 3)), rotors,
                          np.zeros((n, 3)), on_ground, yaw_arr.copy(), load)


def _principal_inertia(params: QuadrotorParams) -> np.ndarray:
    j = params.inertia_kg_m2
    if np.any(np.abs(j - np.diag(np.diag(j))) > 0.0):
        raise ValueError("inertia must be diagonal (principal body axes)")
    return np.diag(j).copy()


@functools.lru_cache(maxsize=16)
def _batched_constants(params: QuadrotorParams) -> tuple[np.ndarray, ...]:
    """1/J, gyro coefficients, allocation and mixer parts (read-only, memoised per params)."""
    jd = _principal_inertia(params)
    inv_j = 1.0 / jd
    gc = np.array([jd[1] - jd[2], jd[2] - jd[0], jd[0] - jd[1]])
    gci = gc * inv_j
    alloc = allocation_matrix(params)
    mixer = mixer_matrix(params)
    out = (inv_j, gc, gci, alloc[0].copy(), alloc[1:].T.copy(), mixer[:, 0].copy(),
           mixer[:, 1:].T.copy())
    for x in out:
        x.flags.writeable = False
    return out


def _gyro_products(omega: np.ndarray) -> np.ndarray:
    # [w1 w2, w2 w0, w0 w1]: with gc = [J1-J2, J2-J0, J0-J1], Omega x J Omega = -gc * this
    return omega[:, [1, 2, 0]] * omega[:, [2, 0, 1]]


def step(params: QuadrotorParams, state: QuadrotorState, command: AttitudeCommand, dt_s: float,
         rng: np.random.Generator | None = None, load_params: LoadParams | None = None,
         external: ExternalForce | None = None) -> QuadrotorState:
    """Advance N quadrotors by ``dt_s`` under the FCU setpoint ``command`` (pure function).

    Batches of up to ``SCALAR_MAX_VEHICLES`` run :func:`step_scalar`, larger ones
    :func:`step_batched`; the two agree to rounding (a few ulp per step, docs/vehicles.md).

    Parameters
    ----------
    params : QuadrotorParams
        Vehicle parameters (shared by the batch).
    state : QuadrotorState
        State at t.
    command : AttitudeCommand
        Setpoint held over the step, arrays of shape (N,).
    dt_s : float
        Bus step, s; a multiple of 1 / physics_rate_hz.
    rng : numpy.random.Generator, optional
        Unused (the model is noise-free); part of the VehicleModel protocol.
    load_params : LoadParams, optional
        Required when ``state.load`` is not None.
    external : ExternalForce, optional
        Drag and wind forces, held over the step (vehicles.noise.drag); none if None.

    Returns
    -------
    QuadrotorState
        State at t + dt_s.  Deterministic: same inputs give bit-identical outputs.
    """
    if state.position.shape[0] <= SCALAR_MAX_VEHICLES:
        return step_scalar(params, state, command, dt_s, rng, load_params, external)
    return step_batched(params, state, command, dt_s, rng, load_params, external)


def step_scalar(params: QuadrotorParams, state: QuadrotorState, command: AttitudeCommand,
                dt_s: float, rng: np.random.Generator | None = None,
                load_params: LoadParams | None = None,
                external: ExternalForce | None = None) -> QuadrotorState:
    """:func:`step` vehicle by vehicle on Python floats (vehicles.quadrotor_scalar)."""
    del rng
    n_sub = substeps(dt_s, params.physics_rate_hz)
    ctrl_every = params.physics_rate_hz // params.attitude_rate_hz
    h = 1.0 / params.physics_rate_hz
    n = state.position.shape[0]
    ld = state.load
    if ld is not None and load_params is None:
        raise ValueError("state has a load: pass load_params")
    cols = [state.position, state.velocity, state.rotation.reshape(n, 9), state.angular_rate,
            state.rotor_thrust, state.acceleration, state.on_ground[:, None],
            state.yaw_setpoint_rad[:, None]]
    if ld is not None:
        cols += [ld.position, ld.velocity, ld.mode[:, None], ld.tension_n[:, None],
                 ld.impulse_n_s[:, None]]
    rows = np.concatenate(cols, axis=1, dtype=float).tolist()
    setpoints = np.array([command.roll_rad, command.pitch_rad, command.yaw_rate_rad_s,
                          command.thrust_n], dtype=float).reshape(4, n).tolist()
    armed = [None] * n if command.armed is None else np.asarray(command.armed, dtype=bool).tolist()
    accelerations = [None] * n if external is None else _external_accelerations(
        params, load_params, external).tolist()
    rate_rows = command.rate_mode()
    rates = [None] * n
    if rate_rows is not None:
        rates = [tuple(r) if use else None
                 for r, use in zip(np.asarray(command.body_rate_rad_s, dtype=float).tolist(), rate_rows.tolist())]
    out = np.array([quadrotor_scalar.step_vehicle(params, load_params, n_sub, h, ctrl_every, row, cmd, acc)
                    for row, cmd, acc in zip(rows, zip(*setpoints, armed, rates), accelerations)], dtype=float)
    new_load = None
    if ld is not None:
        new_load = load_model.LoadState(out[:, 27:30].copy(), out[:, 30:33].copy(),
                                        out[:, 33].astype(np.int8), out[:, 34].copy(), out[:, 35].copy())
    return QuadrotorState(out[:, 0:3].copy(), out[:, 3:6].copy(), out[:, 6:15].copy().reshape(n, 3, 3),
                          out[:, 15:18].copy(), out[:, 18:22].copy(), out[:, 22:25].copy(),
                          out[:, 25] != 0.0, out[:, 26].copy(), new_load)


def _external_accelerations(params: QuadrotorParams, load_params: LoadParams | None,
                            external: ExternalForce) -> np.ndarray:
    """[a_q(3), a_l(3)] of the external forces per vehicle, m/s^2, shape (N, 6)."""
    body = np.asarray(external.body_n, dtype=float) / params.mass_kg
    if external.load_n is None or load_params is None:
        return np.concatenate([body, np.zeros_like(body)], axis=1)
    return np.concatenate([body, np.asarray(external.load_n, dtype=float) / load_params.mass_kg], axis=1)


def step_batched(params: QuadrotorParams, state: QuadrotorState, command: AttitudeCommand,
                 dt_s: float, rng: np.random.Generator | None = None,
                 load_params: LoadParams | None = None,
                 external: ExternalForce | None = None) -> QuadrotorState:
    """:func:`step` as numpy operations over the batch axis (fast for many vehicles)."""
    del rng
    n_sub = substeps(dt_s, params.physics_rate_hz)
    h = 1.0 / params.physics_rate_hz
    ctrl_every = params.physics_rate_hz // params.attitude_rate_hz
    inv_j, gc, gci, alloc_f, alloc_m, mix_f, mix_m = _batched_constants(params)
    alpha = lag_factor(params, h)
    m, g, zg, fmax = params.mass_kg, params.gravity_m_s2, params.ground_height_m, params.max_thrust_n
    sp = prepare_setpoint(params, command)
    thrust_part = sp.thrust_n[:, None] * mix_f
    armed = None if command.armed is None else np.asarray(command.armed, dtype=bool)[:, None]

    p, v, r, w = state.position, state.velocity, state.rotation, state.angular_rate
    f = state.rotor_thrust
    ld = state.load
    if ld is not None:
        if load_params is None:
            raise ValueError("state has a load: pass load_params")
        p_l, v_l, mode, tension = ld.position, ld.velocity, ld.mode, ld.tension_n
        m_l, z_lc = load_params.mass_kg, load_model.contact_height(load_params, zg)
        impulse = np.zeros(p.shape[0])
    a_ext = a_l_ext = None
    if external is not None:
        accelerations = _external_accelerations(params, load_params, external)
        a_ext, a_l_ext = accelerations[:, :3], (accelerations[:, 3:] if ld is not None else None)
    a = state.acceleration
    on_ground = state.on_ground
    psi_ref = state.yaw_setpoint_rad
    hold = on_ground if armed is None else on_ground | ~armed[:, 0]
    if hold.any():
        psi_ref = np.where(hold, euler_zxy_from_rotation(r)[2], psi_ref)
    f_cmd = None
    for k in range(n_sub):
        prod = _gyro_products(w)
        if f_cmd is None or k % ctrl_every == 0:
            moment_cmd = attitude_moment(sp, r, w, -gc * prod, np.cos(psi_ref)[:, None],
                                         np.sin(psi_ref)[:, None])
            f_cmd = np.clip(thrust_part + moment_cmd @ mix_m, 0.0, fmax)
            if armed is not None:
                f_cmd = np.where(armed, f_cmd, 0.0)
        f = rotor_lag(f, f_cmd, alpha)
        psi_ref = psi_ref + h * sp.yaw_rate_rad_s[:, 0]
        moment = f @ alloc_m
        a = ((f @ alloc_f) / m)[:, None] * r[:, :, 2]
        a[:, 2] -= g
        if a_ext is not None:
            a = a + a_ext
        if ld is not None:
            tension, mu, mode = load_model.cable_tension(load_params, m, g, a, p, v, p_l, v_l, mode,
                                                         a_l_ext)
            a = a - (tension / m)[:, None] * mu
            airborne = load_model.free_flying(mode, p_l, z_lc)
            a_l = (tension / m_l)[:, None] * mu
            a_l[:, 2] -= g
            if a_l_ext is not None:
                a_l = a_l + a_l_ext
            a_l = np.where(airborne[:, None], a_l, 0.0)
        on_ground = (p[:, 2] <= zg) & (a[:, 2] <= 0.0)
        if on_ground.any():
            # normal force and static friction hold a resting vehicle: no sinking, no jitter
            rest = on_ground[:, None]
            a, v, w = np.where(rest, 0.0, a), np.where(rest, 0.0, v), np.where(rest, 0.0, w)
            moment = np.where(rest, 0.0, moment)
            prod = np.where(rest, 0.0, prod)
        p = p + h * v + (0.5 * h * h) * a
        v = v + h * a
        # RK4 on Euler's equation J dOmega/dt = -Omega x J Omega + M, (2.3), M held
        m_j = moment * inv_j
        k1 = m_j + gci * prod
        k2 = m_j + gci * _gyro_products(w + (0.5 * h) * k1)
        k3 = m_j + gci * _gyro_products(w + (0.5 * h) * k2)
        k4 = m_j + gci * _gyro_products(w + h * k3)
        w_new = w + (h / 6.0) * (k1 + k4 + 2.0 * (k2 + k3))
        # dR/dt = R hat(Omega), (2.3): R <- R exp(h hat(Omega_mid)), on SO(3)
        r = np.matmul(r, cayley_so3((0.5 * h) * (w + w_new)))
        w = w_new
        below = p[:, 2] < zg
        if below.any():
            # touchdown: perfectly inelastic, the vehicle comes to rest flat on the ground
            p = p.copy()
            p[:, 2] = np.where(below, zg, p[:, 2])
            rest = below[:, None]
            v, w = np.where(rest, 0.0, v), np.where(rest, 0.0, w)
            a = np.where(rest, 0.0, a)
            r = np.where(below[:, None, None], level_rotation(r), r)
            on_ground = on_ground | below
        if ld is not None:
            p_l = p_l + h * v_l + (0.5 * h * h) * a_l
            v_l = v_l + h * a_l
            p, v, p_l, v_l, mode, dimp = load_model.resolve_cable(
                load_params, m, g * h, z_lc, p, v, p_l, v_l, mode)
            impulse = impulse + dimp
    r = reorthonormalize(r)
    psi_ref = wrap_pi(psi_ref)
    new_load = None
    if ld is not None:
        new_load = load_model.LoadState(p_l, v_l, mode, tension, impulse)
    return QuadrotorState(p, v, r, w, f, a, on_ground, psi_ref, new_load)


def specific_force_body(params: QuadrotorParams, state: QuadrotorState) -> np.ndarray:
    """Accelerometer reading R^T (a + g z_W), m/s^2, body frame, shape (N, 3) (HIGHRES_IMU)."""
    a = state.acceleration + np.array([0.0, 0.0, params.gravity_m_s2])
    return np.einsum("nji,nj->ni", state.rotation, a)


def gyro_rate_body(state: QuadrotorState) -> np.ndarray:
    """Gyroscope reading Omega, rad/s, body frame, shape (N, 3)."""
    return state.angular_rate


@dataclasses.dataclass(frozen=True, eq=False)
class QuadrotorModel:
    """:class:`VehicleModel` binding parameters to :func:`step`."""

    params: QuadrotorParams
    load_params: LoadParams | None = None

    def step(self, state: QuadrotorState, command: AttitudeCommand, dt_s: float,
             rng: np.random.Generator | None = None,
             external: ExternalForce | None = None) -> QuadrotorState:
        """Advance the batch by dt_s, see :func:`step`."""
        return step(self.params, state, command, dt_s, rng, self.load_params, external)
