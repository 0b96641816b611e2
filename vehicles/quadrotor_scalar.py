"""Per-vehicle scalar path of :func:`vehicles.quadrotor.step`, for small batches.

The batched step costs about 150 numpy calls per 1 ms substep whatever N is, and on arrays
of 1 to 9 elements each call's overhead, not its arithmetic, sets the cost.  For a few
vehicles the same model on Python floats is over ten times cheaper (one quadrotor with a
load: 0.15-0.25 against 2.5-5 ms per 10 ms bus step, ``python -m vehicles.bench physics``;
``skyground run lift`` runs about four times faster with it, e.g. 14.4x against 3.4x real
time).  The model and integrator are those of the batched
path: attitude law (2.37)-(2.40), mixer, rotor lag, (2.3)-(2.4) with the load automaton
(2.10)-(2.20), RK4 on Euler's equation, R <- R cay(h Omega_mid).  The two paths agree to
rounding; tests/test_phys_fastpath.py compares them step by step through every load mode.
"""

from __future__ import annotations

import functools
import math
from typing import NamedTuple

import numpy as np

from bridge.geometry import euler_zxy_from_rotation, level_rotation, wrap_pi
from vehicles.load import APPROACH_TOLERANCE_M_S, DETACHED, PULL, RAISE, SETUP, SLACK, contact_height
from vehicles.params import LoadParams, QuadrotorParams
from vehicles.rotor import allocation_matrix, lag_factor, mixer_matrix


class Constants(NamedTuple):
    """Per-parameter-set constants of the substep, as Python floats."""

    inv_j: tuple[float, float, float]              # 1 / J_ii, principal inertia, 1/(kg m^2)
    neg_gyro: tuple[float, float, float]           # -(J1 - J2, J2 - J0, J0 - J1), kg m^2
    gyro_inv_j: tuple[float, float, float]         # (J1 - J2) / J0, ...
    alloc_moment: tuple[tuple[float, ...], ...]    # rows M_x, M_y, M_z of the allocation (3 x 4)
    mix_thrust: tuple[float, float, float, float]  # mixer column of F
    mix_moment: tuple[tuple[float, ...], ...]      # mixer columns of M (4 x 3)
    k_r: tuple[float, float, float]                # K_R of (2.40)
    k_omega: tuple[float, float, float]            # K_Omega of (2.40)


@functools.lru_cache(maxsize=16)
def constants(params: QuadrotorParams) -> Constants:
    """The :class:`Constants` of ``params`` (memoised on the params object)."""
    j = params.inertia_kg_m2
    if np.any(np.abs(j - np.diag(np.diag(j))) > 0.0):
        raise ValueError("inertia must be diagonal (principal body axes)")
    j0, j1, j2 = (float(x) for x in np.diag(j))
    gyro = (j1 - j2, j2 - j0, j0 - j1)
    alloc, mixer = allocation_matrix(params).tolist(), mixer_matrix(params).tolist()
    return Constants(
        inv_j=(1.0 / j0, 1.0 / j1, 1.0 / j2),
        neg_gyro=tuple(-g for g in gyro),
        gyro_inv_j=(gyro[0] / j0, gyro[1] / j1, gyro[2] / j2),
        alloc_moment=tuple(tuple(row) for row in alloc[1:]),
        mix_thrust=tuple(row[0] for row in mixer),
        mix_moment=tuple(tuple(row[1:]) for row in mixer),
        k_r=tuple(float(k) for k in params.k_r),
        k_omega=tuple(float(k) for k in params.k_omega),
    )


def _clip(x: float, lo: float, hi: float) -> float:
    return min(max(x, lo), hi)


def _setpoint(params: QuadrotorParams, roll: float, pitch: float, yaw_rate: float, thrust: float,
              armed: bool | None) -> tuple:
    """Scalar :func:`vehicles.attitude_control.prepare_setpoint`.

    Returns (Rx(phi) Ry(theta))^T of (2.48) row-major, the limited yaw rate and thrust.
    """
    tilt = params.max_tilt_rad
    roll, pitch = _clip(roll, -tilt, tilt), _clip(pitch, -tilt, tilt)
    yaw_rate = _clip(yaw_rate, -params.max_yaw_rate_rad_s, params.max_yaw_rate_rad_s)
    thrust = _clip(thrust, 0.0, params.max_total_thrust_n)
    if armed is not None and not armed:
        thrust = 0.0
    cf, sf, ct, st = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
    # Rx(phi) Ry(theta) = [[ct, 0, st], [sf st, cf, -sf ct], [-cf st, sf, cf ct]]
    tilt_t = (ct, sf * st, -cf * st,
              0.0, cf, sf,
              st, -sf * ct, cf * ct)
    return tilt_t, yaw_rate, thrust


def _cable_tension(lp: LoadParams, m: float, g: float, mode: int, a0, a1, a2, p0, p1, p2, v0, v1, v2,
                   l0, l1, l2, u0, u1, u2, b: tuple | None = None) -> tuple:
    """Scalar :func:`vehicles.load.cable_tension`, guards (2.16)-(2.17), and what T does.

    ``a`` is the quadrotor acceleration without the cable, ``b`` the load's acceleration by
    external forces (drag, wind) or None.  Returns T, the new mode, the quadrotor
    acceleration with the cable and the load acceleration (zero unless airborne).
    """
    tension = 0.0
    mu0 = mu1 = mu2 = 0.0
    if mode == PULL or mode == RAISE:
        m_l = lp.mass_kg
        d0, d1, d2 = p0 - l0, p1 - l1, p2 - l2
        dist = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        dn = dist if dist > 1e-12 else 1.0
        mu0, mu1, mu2 = d0 / dn, d1 / dn, d2 / dn
        e0, e1, e2 = v0 - u0, v1 - u1, v2 - u2
        vr = e0 * mu0 + e1 * mu1 + e2 * mu2
        centripetal = (e0 * e0 + e1 * e1 + e2 * e2 - vr * vr) / lp.cable_length_m
        aq_mu = a0 * mu0 + a1 * mu1 + a2 * mu2
        t_pull = m * (aq_mu + centripetal)                       # (2.15) at rest
        rise = mode == RAISE or t_pull * mu2 > m_l * g           # guard (2.16)
        if rise:
            m_red = m * m_l / (m + m_l)
            relative = aq_mu + g * mu2                           # a_q_free - a_l_free along mu
            if b is not None:
                relative = relative - (b[0] * mu0 + b[1] * mu1 + b[2] * mu2)
            tension = m_red * (relative + centripetal)           # (2.19) at rest
        else:
            tension = t_pull
        if tension <= lp.tension_epsilon_n:                      # guard (2.17)
            tension = 0.0
            mode = SLACK if rise else SETUP
        elif rise:
            mode = RAISE
        tm = tension / m
        a0, a1, a2 = a0 - tm * mu0, a1 - tm * mu1, a2 - tm * mu2
    if mode < RAISE:
        return tension, mode, a0, a1, a2, 0.0, 0.0, 0.0
    tl = tension / lp.mass_kg
    if b is not None:
        return tension, mode, a0, a1, a2, tl * mu0 + b[0], tl * mu1 + b[1], tl * mu2 - g + b[2]
    return tension, mode, a0, a1, a2, tl * mu0, tl * mu1, tl * mu2 - g


def step_vehicle(params: QuadrotorParams, load_params: LoadParams | None, n_sub: int, h: float,
                 ctrl_every: int, x: list, cmd: tuple, external: list | None = None) -> list:
    """Advance one vehicle by ``n_sub`` substeps of ``h`` s (see :func:`vehicles.quadrotor.step`).

    ``x`` is the flat row [p(3), v(3), R(9, row-major), Omega(3), f(4), a(3), on_ground,
    psi_ref, and with a load p_l(3), v_l(3), mode, T, impulse]; ``cmd`` is
    (roll, pitch, yaw_rate, thrust, armed or None[, body rates (p, q, r) FLU rad/s or None:
    rate mode, see vehicles.attitude_control]); ``external`` is None or the
    accelerations [a_q(3), a_l(3)] of the drag and wind forces, m/s^2, held over the step.
    Returns the row at t + n_sub h.
    """
    c = constants(params)
    ij0, ij1, ij2 = c.inv_j
    ng0, ng1, ng2 = c.neg_gyro
    gc0, gc1, gc2 = c.gyro_inv_j
    am0, am1, am2 = c.alloc_moment
    kr0, kr1, kr2 = c.k_r
    kw0, kw1, kw2 = c.k_omega
    alpha = lag_factor(params, h)
    m, g, zg, fmax = params.mass_kg, params.gravity_m_s2, params.ground_height_m, params.max_thrust_n
    roll, pitch, yaw_rate, thrust, armed = cmd[:5]
    rates = cmd[5] if len(cmd) > 5 else None     # rate mode: body rates (p, q, r), FLU
    disarmed = armed is not None and not armed
    (tt00, tt01, tt02, tt10, tt11, tt12, tt20, tt21, tt22), yaw_rate, thrust = _setpoint(
        params, roll, pitch, yaw_rate, thrust, armed)
    if rates is not None:
        rp, rq = rates[0], rates[1]
        yaw_rate = rr = _clip(rates[2], -params.max_yaw_rate_rad_s, params.max_yaw_rate_rad_s)
    thrust_part = [thrust * f for f in c.mix_thrust]
    (p0, p1, p2, v0, v1, v2, r00, r01, r02, r10, r11, r12, r20, r21, r22, w0, w1, w2,
     f0, f1, f2, f3, a0, a1, a2, on_ground, psi_ref) = x[:27]
    has_load = len(x) > 27
    if has_load:
        l0, l1, l2, u0, u1, u2, mode, tension, _ = x[27:]
        mode = int(mode)
        z_lc = contact_height(load_params, zg)
        impulse = 0.0
    if on_ground or disarmed:
        psi_ref = euler_zxy_from_rotation(np.reshape((r00, r01, r02, r10, r11, r12, r20, r21, r22),
                                                     (3, 3)))[2]   # the heading of R
    hh, h2, h6 = 0.5 * h, 0.5 * h * h, h / 6.0
    ext_q = ext_l = None
    if external is not None:
        ext_q, ext_l = external[:3], tuple(external[3:])
    fc = None
    for k in range(n_sub):
        q0, q1, q2 = w1 * w2, w2 * w0, w0 * w1      # -(Omega x J Omega) / gyro coefficients
        if fc is None or k % ctrl_every == 0:
            # attitude law (2.37)-(2.40) with R_des = Rz(psi_ref) Rx(phi) Ry(theta)
            cy, sy = math.cos(psi_ref), math.sin(psi_ref)
            y00, y01, y02 = cy * r00 + sy * r10, cy * r01 + sy * r11, cy * r02 + sy * r12
            y10, y11, y12 = cy * r10 - sy * r00, cy * r11 - sy * r01, cy * r12 - sy * r02
            m01 = tt00 * y01 + tt01 * y11 + tt02 * r21   # R_des^T R, off-diagonal entries
            m02 = tt00 * y02 + tt01 * y12 + tt02 * r22
            m10 = tt10 * y00 + tt11 * y10 + tt12 * r20
            m12 = tt10 * y02 + tt11 * y12 + tt12 * r22
            m20 = tt20 * y00 + tt21 * y10 + tt22 * r20
            m21 = tt20 * y01 + tt21 * y11 + tt22 * r21
            e0, e1, e2 = 0.5 * (m21 - m12), 0.5 * (m02 - m20), 0.5 * (m10 - m01)   # (2.37)
            mc0 = ng0 * q0 - kr0 * e0 - kw0 * (w0 - yaw_rate * r20)             # (2.38)-(2.40)
            mc1 = ng1 * q1 - kr1 * e1 - kw1 * (w1 - yaw_rate * r21)
            mc2 = ng2 * q2 - kr2 * e2 - kw2 * (w2 - yaw_rate * r22)
            if rates is not None:
                # rate mode: M = Omega x J Omega - K_Omega (Omega - Omega_cmd), the FCU's rate loop
                mc0, mc1, mc2 = ng0 * q0 - kw0 * (w0 - rp), ng1 * q1 - kw1 * (w1 - rq), ng2 * q2 - kw2 * (w2 - rr)
            # mixer, each rotor saturated to [0, f_max]
            if disarmed:
                fc = (0.0, 0.0, 0.0, 0.0)
            else:
                fc = [_clip(tp + (mc0 * b0 + mc1 * b1 + mc2 * b2), 0.0, fmax)
                      for tp, (b0, b1, b2) in zip(thrust_part, c.mix_moment)]
        # first-order rotor lag, then thrust F z_B and moment M of the rotors, (2.3)
        f0, f1, f2, f3 = (f0 + alpha * (fc[0] - f0), f1 + alpha * (fc[1] - f1),
                          f2 + alpha * (fc[2] - f2), f3 + alpha * (fc[3] - f3))
        psi_ref = psi_ref + h * yaw_rate
        mo0 = f0 * am0[0] + f1 * am0[1] + f2 * am0[2] + f3 * am0[3]
        mo1 = f0 * am1[0] + f1 * am1[1] + f2 * am1[2] + f3 * am1[3]
        mo2 = f0 * am2[0] + f1 * am2[1] + f2 * am2[2] + f3 * am2[3]
        fm = (f0 + f1 + f2 + f3) / m
        a0, a1, a2 = fm * r02, fm * r12, fm * r22 - g
        if ext_q is not None:
            a0, a1, a2 = a0 + ext_q[0], a1 + ext_q[1], a2 + ext_q[2]
        if has_load:
            tension, mode, a0, a1, a2, la0, la1, la2 = _cable_tension(
                load_params, m, g, mode, a0, a1, a2, p0, p1, p2, v0, v1, v2, l0, l1, l2, u0, u1, u2,
                ext_l)
            if mode == DETACHED and l2 > z_lc:   # released above the ground: falls, T = 0
                la0, la1, la2 = (0.0, 0.0, -g) if ext_l is None else (ext_l[0], ext_l[1], ext_l[2] - g)
        on_ground = p2 <= zg and a2 <= 0.0
        if on_ground:
            # normal force and static friction hold a resting vehicle: no sinking, no jitter
            a0 = a1 = a2 = v0 = v1 = v2 = w0 = w1 = w2 = mo0 = mo1 = mo2 = q0 = q1 = q2 = 0.0
        p0, p1, p2 = p0 + h * v0 + h2 * a0, p1 + h * v1 + h2 * a1, p2 + h * v2 + h2 * a2
        v0, v1, v2 = v0 + h * a0, v1 + h * a1, v2 + h * a2
        # RK4 on Euler's equation J dOmega/dt = -Omega x J Omega + M, (2.3), M held
        j0, j1, j2 = mo0 * ij0, mo1 * ij1, mo2 * ij2
        k10, k11, k12 = j0 + gc0 * q0, j1 + gc1 * q1, j2 + gc2 * q2
        b0, b1, b2 = w0 + hh * k10, w1 + hh * k11, w2 + hh * k12
        k20, k21, k22 = j0 + gc0 * (b1 * b2), j1 + gc1 * (b2 * b0), j2 + gc2 * (b0 * b1)
        b0, b1, b2 = w0 + hh * k20, w1 + hh * k21, w2 + hh * k22
        k30, k31, k32 = j0 + gc0 * (b1 * b2), j1 + gc1 * (b2 * b0), j2 + gc2 * (b0 * b1)
        b0, b1, b2 = w0 + h * k30, w1 + h * k31, w2 + h * k32
        k40, k41, k42 = j0 + gc0 * (b1 * b2), j1 + gc1 * (b2 * b0), j2 + gc2 * (b0 * b1)
        n0 = w0 + h6 * (k10 + k40 + 2.0 * (k20 + k30))
        n1 = w1 + h6 * (k11 + k41 + 2.0 * (k21 + k31))
        n2 = w2 + h6 * (k12 + k42 + 2.0 * (k22 + k32))
        # dR/dt = R hat(Omega), (2.3): R <- R cay(h Omega_mid), vehicles.so3.cayley_so3
        c00, c01, c02, c10, c11, c12, c20, c21, c22 = _cayley(hh * (w0 + n0), hh * (w1 + n1),
                                                              hh * (w2 + n2))
        r00, r01, r02 = (r00 * c00 + r01 * c10 + r02 * c20, r00 * c01 + r01 * c11 + r02 * c21,
                         r00 * c02 + r01 * c12 + r02 * c22)
        r10, r11, r12 = (r10 * c00 + r11 * c10 + r12 * c20, r10 * c01 + r11 * c11 + r12 * c21,
                         r10 * c02 + r11 * c12 + r12 * c22)
        r20, r21, r22 = (r20 * c00 + r21 * c10 + r22 * c20, r20 * c01 + r21 * c11 + r22 * c21,
                         r20 * c02 + r21 * c12 + r22 * c22)
        w0, w1, w2 = n0, n1, n2
        if p2 < zg:
            # touchdown: perfectly inelastic, the vehicle comes to rest flat on the ground
            p2 = zg
            v0 = v1 = v2 = w0 = w1 = w2 = a0 = a1 = a2 = 0.0
            r00, r01, r02, r10, r11, r12, r20, r21, r22 = level_rotation(np.reshape(
                (r00, r01, r02, r10, r11, r12, r20, r21, r22), (3, 3))).ravel().tolist()
            on_ground = True
        if has_load:
            l0, l1, l2 = l0 + h * u0 + h2 * la0, l1 + h * u1 + h2 * la1, l2 + h * u2 + h2 * la2
            u0, u1, u2 = u0 + h * la0, u1 + h * la1, u2 + h * la2
            (p0, p1, p2, v0, v1, v2, l0, l1, l2, u0, u1, u2, mode, dimp) = resolve_cable(
                load_params, m, g * h, z_lc, p0, p1, p2, v0, v1, v2, l0, l1, l2, u0, u1, u2, mode)
            impulse = impulse + dimp
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = _reorthonormalize(
        r00, r01, r02, r10, r11, r12, r20, r21, r22)
    psi_ref = wrap_pi(psi_ref)
    row = [p0, p1, p2, v0, v1, v2, r00, r01, r02, r10, r11, r12, r20, r21, r22, w0, w1, w2,
           f0, f1, f2, f3, a0, a1, a2, on_ground, psi_ref]
    if has_load:
        row += [l0, l1, l2, u0, u1, u2, mode, tension, impulse]
    return row


def _cayley(f0: float, f1: float, f2: float) -> tuple:
    """:func:`vehicles.so3.cayley_so3` of one vector with ``exact_angle``, row-major (9,)."""
    pp = f0 * f0 + f1 * f1 + f2 * f2
    sc = 0.5 + pp * (1.0 / 24.0 + pp / 240.0)
    x0, x1, x2 = sc * f0, sc * f1, sc * f2
    t2 = x0 * x0 + x1 * x1 + x2 * x2
    k = 2.0 / (1.0 + t2)
    y0, y1, y2 = k * x0, k * x1, k * x2
    dg = 1.0 - k * t2
    return (y0 * x0 + dg, y0 * x1 - y2, y0 * x2 + y1,
            y1 * x0 + y2, y1 * x1 + dg, y1 * x2 - y0,
            y2 * x0 - y1, y2 * x1 + y0, y2 * x2 + dg)


def _reorthonormalize(r00, r01, r02, r10, r11, r12, r20, r21, r22) -> tuple:
    """:func:`vehicles.so3.reorthonormalize` of one matrix: R (3 I - R^T R) / 2."""
    s00 = r00 * r00 + r10 * r10 + r20 * r20
    s01 = r00 * r01 + r10 * r11 + r20 * r21
    s02 = r00 * r02 + r10 * r12 + r20 * r22
    s11 = r01 * r01 + r11 * r11 + r21 * r21
    s12 = r01 * r02 + r11 * r12 + r21 * r22
    s22 = r02 * r02 + r12 * r12 + r22 * r22
    n00, n11, n22 = 1.5 - 0.5 * s00, 1.5 - 0.5 * s11, 1.5 - 0.5 * s22
    n01, n02, n12 = -0.5 * s01, -0.5 * s02, -0.5 * s12
    return (r00 * n00 + r01 * n01 + r02 * n02, r00 * n01 + r01 * n11 + r02 * n12,
            r00 * n02 + r01 * n12 + r02 * n22,
            r10 * n00 + r11 * n01 + r12 * n02, r10 * n01 + r11 * n11 + r12 * n12,
            r10 * n02 + r11 * n12 + r12 * n22,
            r20 * n00 + r21 * n01 + r22 * n02, r20 * n01 + r21 * n11 + r22 * n12,
            r20 * n02 + r21 * n12 + r22 * n22)


def resolve_cable(params: LoadParams, m_q: float, hop: float, z_c: float,
                  p0, p1, p2, v0, v1, v2, l0, l1, l2, u0, u1, u2, mode: int) -> tuple:
    """Scalar :func:`vehicles.load.resolve_cable`: (2.20) on a cable or released,
    (2.10)-(2.14), cable projection."""
    m_l, length, el = params.mass_kg, params.cable_length_m, params.elasticity
    if mode >= RAISE and l2 <= z_c and u2 <= 0.0:              # guard (2.20)
        l2, u0, u1, u2 = z_c, 0.0, 0.0, 0.0
        mode = PULL if mode == RAISE else SETUP
    elif mode == DETACHED and l2 <= z_c and u2 <= 0.0:          # a released load lands
        l2, u0, u1, u2 = z_c, 0.0, 0.0, 0.0
    active = mode >= 0
    d0, d1, d2 = p0 - l0, p1 - l1, p2 - l2
    dist = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
    dn = dist if dist > 1e-12 else 1.0
    mu0, mu1, mu2 = d0 / dn, d1 / dn, d2 / dn
    taut = mode == PULL or mode == RAISE
    vr = (v0 - u0) * mu0 + (v1 - u1) * mu1 + (v2 - u2) * mu2
    impulse = 0.0
    if active and (taut or dist >= length) and vr > 0.0:        # guard (2.10)
        grounded = mode == SETUP or mode == PULL
        delta = -(1.0 + el) * m_q * m_l / (m_q + m_l) * vr       # (2.14)
        dl = delta / m_l
        t0, t1, t2 = u0 - dl * mu0, u1 - dl * mu1, u2 - dl * mu2  # (2.12)
        held = grounded and t2 <= hop
        if held:
            delta = -(1.0 + el) * m_q * vr
        else:
            u0, u1, u2 = t0, t1, t2
        dq = delta / m_q
        v0, v1, v2 = v0 + dq * mu0, v1 + dq * mu1, v2 + dq * mu2   # (2.11)
        airborne_now = mode >= RAISE or (not held and grounded)
        stays_taut = el == 0.0
        if airborne_now:
            mode = RAISE if stays_taut else SLACK
        else:
            mode = PULL if stays_taut else SETUP
        impulse = delta
    taut = mode == PULL or mode == RAISE
    if taut:
        vr = (v0 - u0) * mu0 + (v1 - u1) * mu1 + (v2 - u2) * mu2
        if vr < -APPROACH_TOLERANCE_M_S:             # a cable cannot push
            mode = SLACK if mode == RAISE else SETUP
            taut = False
    if active and (taut or dist > length) and dist != length:
        err = length - dist
        w_q = 1.0 if (mode == SETUP or mode == PULL) else m_l / (m_q + m_l)
        eq, el_ = w_q * err, (1.0 - w_q) * err
        p0, p1, p2 = p0 + eq * mu0, p1 + eq * mu1, p2 + eq * mu2
        l0, l1, l2 = l0 - el_ * mu0, l1 - el_ * mu1, l2 - el_ * mu2
    return p0, p1, p2, v0, v1, v2, l0, l1, l2, u0, u1, u2, mode, impulse
