"""Per-vehicle scalar path of :func:`vehicles.quadrotor.step` for small batches.

The batched numpy step costs about 150 numpy calls per 1 ms substep whatever N is, and on
arrays of 1 to 9 elements each call is dominated by its ~1 us dispatch overhead.  For a few
vehicles the same arithmetic on Python floats is ~10x cheaper.  This module is that
arithmetic, written operation by operation in the order of the batched path (attitude law
(2.37)-(2.40), mixer, rotor lag, (2.3)-(2.4), load automaton (2.10)-(2.20), RK4 on Euler's
equation, Cayley / exponential attitude update), so both paths agree to rounding: the
batched one sums its 3-term dot products and 3x3 products in BLAS / einsum kernels (fused
multiply-adds, other summation order), this one left to right, so single steps differ by a
few ulp (docs/vehicles.md, "Fast path").
"""

from __future__ import annotations

import functools
import math

import numpy as np

from vehicles import load as load_model
from vehicles.params import LoadParams, QuadrotorParams
from vehicles.rotor import allocation_matrix, lag_factor, mixer_matrix
from vehicles.so3 import level_rotation

_PULL, _RAISE, _SLACK, _SETUP = load_model.PULL, load_model.RAISE, load_model.SLACK, load_model.SETUP


@functools.lru_cache(maxsize=16)
def constants(params: QuadrotorParams) -> tuple:
    """Per-parameter-set constants as Python floats (memoised on the params object)."""
    j = params.inertia_kg_m2
    if np.any(np.abs(j - np.diag(np.diag(j))) > 0.0):
        raise ValueError("inertia must be diagonal (principal body axes)")
    jd = np.diag(j).astype(float)
    inv_j = 1.0 / jd
    gc = np.array([jd[1] - jd[2], jd[2] - jd[0], jd[0] - jd[1]])
    gci = gc * inv_j
    alloc = allocation_matrix(params)
    mixer = mixer_matrix(params)
    return (tuple(inv_j.tolist()), tuple((-gc).tolist()), tuple(gci.tolist()),
            tuple(tuple(row) for row in alloc[1:].tolist()),
            tuple(mixer[:, 0].tolist()), tuple(tuple(row) for row in mixer[:, 1:].tolist()),
            tuple(params.k_r.tolist()), tuple(params.k_omega.tolist()))


def _clip(x: float, lo: float, hi: float) -> float:
    return min(max(x, lo), hi)


def _setpoint(params: QuadrotorParams, roll: float, pitch: float, yaw_rate: float, thrust: float,
              armed: bool | None) -> tuple:
    """Scalar :func:`vehicles.attitude_control.prepare_setpoint`: limits and (Rx Ry)^T, (2.48)."""
    tilt = params.max_tilt_rad
    roll, pitch = _clip(roll, -tilt, tilt), _clip(pitch, -tilt, tilt)
    yaw_rate = _clip(yaw_rate, -params.max_yaw_rate_rad_s, params.max_yaw_rate_rad_s)
    thrust = _clip(thrust, 0.0, params.max_total_thrust_n)
    if armed is not None and not armed:
        thrust = 0.0
    cf, sf, ct, st = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
    cp, sp = 1.0, 0.0
    t00, t01, t02 = cp * ct - sf * sp * st, -cf * sp, cp * st + ct * sf * sp
    t10, t11, t12 = ct * sp + cp * sf * st, cf * cp, sp * st - cp * ct * sf
    t20, t21, t22 = -cf * st, sf, cf * ct
    return (t00, t10, t20, t01, t11, t21, t02, t12, t22), yaw_rate, thrust


def step_vehicle(params: QuadrotorParams, load_params: LoadParams | None, n_sub: int, h: float,
                 ctrl_every: int, x: list, cmd: tuple) -> list:
    """Advance one vehicle by ``n_sub`` substeps of ``h`` s (see :func:`vehicles.quadrotor.step`).

    ``x`` is the flat row [p(3), v(3), R(9, row-major), Omega(3), f(4), a(3), on_ground,
    psi_ref, and with a load p_l(3), v_l(3), mode, T, impulse]; ``cmd`` is
    (roll, pitch, yaw_rate, thrust, armed or None).  Returns the row at t + n_sub h.
    """
    inv_j, ngc, gci, alloc_m, mix_f, mix_m, k_r, k_w = constants(params)
    ij0, ij1, ij2 = inv_j
    ng0, ng1, ng2 = ngc
    gc0, gc1, gc2 = gci
    am0, am1, am2 = alloc_m
    kr0, kr1, kr2 = k_r
    kw0, kw1, kw2 = k_w
    alpha = lag_factor(params, h)
    m, g, zg, fmax = params.mass_kg, params.gravity_m_s2, params.ground_height_m, params.max_thrust_n
    tt, yaw_rate, thrust = _setpoint(params, *cmd[:4], cmd[4])
    tt00, tt01, tt02, tt10, tt11, tt12, tt20, tt21, tt22 = tt
    armed = cmd[4]
    tp0, tp1, tp2, tp3 = (thrust * c for c in mix_f)
    (mm00, mm01, mm02), (mm10, mm11, mm12), (mm20, mm21, mm22), (mm30, mm31, mm32) = mix_m
    (p0, p1, p2, v0, v1, v2, r00, r01, r02, r10, r11, r12, r20, r21, r22, w0, w1, w2,
     f0, f1, f2, f3, a0, a1, a2, on_ground, psi_ref) = x[:27]
    has_load = len(x) > 27
    if has_load:
        lp = load_params
        l0, l1, l2, u0, u1, u2, mode, tension, _ = x[27:]
        mode = int(mode)
        m_l, length, eps = lp.mass_kg, lp.cable_length_m, lp.tension_epsilon_n
        m_red = m * m_l / (m + m_l)
        z_lc = load_model.contact_height(lp, zg)
        impulse = 0.0
        la0 = la1 = la2 = 0.0
    if on_ground or (armed is not None and not armed):
        psi_ref = float(np.arctan2(np.array([-r01]), np.array([r11]))[0])  # as euler_from_rotation
    hh, h2, h6 = 0.5 * h, 0.5 * h * h, h / 6.0
    fc = None
    for k in range(n_sub):
        q0, q1, q2 = w1 * w2, w2 * w0, w0 * w1
        if fc is None or k % ctrl_every == 0:
            c, s = math.cos(psi_ref), math.sin(psi_ref)
            y00, y01, y02 = c * r00 + s * r10, c * r01 + s * r11, c * r02 + s * r12
            y10, y11, y12 = c * r10 - s * r00, c * r11 - s * r01, c * r12 - s * r02
            m01 = tt00 * y01 + tt01 * y11 + tt02 * r21
            m02 = tt00 * y02 + tt01 * y12 + tt02 * r22
            m10 = tt10 * y00 + tt11 * y10 + tt12 * r20
            m12 = tt10 * y02 + tt11 * y12 + tt12 * r22
            m20 = tt20 * y00 + tt21 * y10 + tt22 * r20
            m21 = tt20 * y01 + tt21 * y11 + tt22 * r21
            e0, e1, e2 = 0.5 * (m21 - m12), 0.5 * (m02 - m20), 0.5 * (m10 - m01)   # (2.37)
            mc0 = ng0 * q0 - kr0 * e0 - kw0 * (w0 - yaw_rate * r20)             # (2.38)-(2.40)
            mc1 = ng1 * q1 - kr1 * e1 - kw1 * (w1 - yaw_rate * r21)
            mc2 = ng2 * q2 - kr2 * e2 - kw2 * (w2 - yaw_rate * r22)
            # np.clip(tp + mix_m @ mc, 0, f_max), unrolled over the four rotors
            fc = [min(max(tp0 + (mc0 * mm00 + mc1 * mm01 + mc2 * mm02), 0.0), fmax),
                  min(max(tp1 + (mc0 * mm10 + mc1 * mm11 + mc2 * mm12), 0.0), fmax),
                  min(max(tp2 + (mc0 * mm20 + mc1 * mm21 + mc2 * mm22), 0.0), fmax),
                  min(max(tp3 + (mc0 * mm30 + mc1 * mm31 + mc2 * mm32), 0.0), fmax)]
            if armed is not None and not armed:
                fc = [0.0, 0.0, 0.0, 0.0]
        f0, f1, f2, f3 = (f0 + alpha * (fc[0] - f0), f1 + alpha * (fc[1] - f1),
                          f2 + alpha * (fc[2] - f2), f3 + alpha * (fc[3] - f3))
        psi_ref = psi_ref + h * yaw_rate
        mo0 = f0 * am0[0] + f1 * am0[1] + f2 * am0[2] + f3 * am0[3]
        mo1 = f0 * am1[0] + f1 * am1[1] + f2 * am1[2] + f3 * am1[3]
        mo2 = f0 * am2[0] + f1 * am2[1] + f2 * am2[2] + f3 * am2[3]
        fm = (f0 + f1 + f2 + f3) / m
        a0, a1, a2 = fm * r02, fm * r12, fm * r22 - g
        if has_load:
            if mode == _PULL or mode == _RAISE:       # cable_tension, guards (2.16)-(2.17)
                d0, d1, d2 = p0 - l0, p1 - l1, p2 - l2
                dist = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
                dn = dist if dist > 1e-12 else 1.0
                mu0, mu1, mu2 = d0 / dn, d1 / dn, d2 / dn
                e0, e1, e2 = v0 - u0, v1 - u1, v2 - u2
                vr = e0 * mu0 + e1 * mu1 + e2 * mu2
                cen = (e0 * e0 + e1 * e1 + e2 * e2 - vr * vr) / length
                aq_mu = a0 * mu0 + a1 * mu1 + a2 * mu2
                t_pull = m * (aq_mu + cen)                       # (2.15) at rest
                rise = mode == _RAISE or t_pull * mu2 > m_l * g  # guard (2.16)
                tension = m_red * (aq_mu + g * mu2 + cen) if rise else t_pull   # (2.19)
                if tension <= eps:                               # guard (2.17)
                    tension = 0.0
                    mode = _SLACK if rise else _SETUP
                elif rise:
                    mode = _RAISE
                tm, tl = tension / m, tension / m_l
                a0, a1, a2 = a0 - tm * mu0, a1 - tm * mu1, a2 - tm * mu2
                if mode >= _RAISE:
                    la0, la1, la2 = tl * mu0, tl * mu1, tl * mu2 - g
                else:
                    la0 = la1 = la2 = 0.0
            else:
                tension = 0.0
                if mode >= _RAISE:
                    la0, la1, la2 = 0.0, 0.0, -g
                else:
                    la0 = la1 = la2 = 0.0
        on_ground = p2 <= zg and a2 <= 0.0
        if on_ground:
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
        # R <- R cay(h Omega_mid), vehicles.so3.cayley_so3 with exact_angle
        f_0, f_1, f_2 = hh * (w0 + n0), hh * (w1 + n1), hh * (w2 + n2)
        pp = f_0 * f_0 + f_1 * f_1 + f_2 * f_2
        sc = 0.5 + pp * (1.0 / 24.0 + pp / 240.0)
        x0, x1, x2 = sc * f_0, sc * f_1, sc * f_2
        t2 = x0 * x0 + x1 * x1 + x2 * x2
        kk = 2.0 / (1.0 + t2)
        y0, y1, y2 = kk * x0, kk * x1, kk * x2
        dg = 1.0 - kk * t2
        c00, c01, c02 = y0 * x0 + dg, y0 * x1 - y2, y0 * x2 + y1
        c10, c11, c12 = y1 * x0 + y2, y1 * x1 + dg, y1 * x2 - y0
        c20, c21, c22 = y2 * x0 - y1, y2 * x1 + y0, y2 * x2 + dg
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
            flat = level_rotation(np.array([[r00, r01, r02], [r10, r11, r12], [r20, r21, r22]])[None])
            r00, r01, r02, r10, r11, r12, r20, r21, r22 = flat.reshape(9).tolist()
            on_ground = True
        if has_load:
            l0, l1, l2 = l0 + h * u0 + h2 * la0, l1 + h * u1 + h2 * la1, l2 + h * u2 + h2 * la2
            u0, u1, u2 = u0 + h * la0, u1 + h * la1, u2 + h * la2
            (p0, p1, p2, v0, v1, v2, l0, l1, l2, u0, u1, u2, mode, dimp) = resolve_cable(
                lp, m, g * h, z_lc, p0, p1, p2, v0, v1, v2, l0, l1, l2, u0, u1, u2, mode)
            impulse = impulse + dimp
    # one Newton step of the polar decomposition, vehicles.so3.reorthonormalize
    s00 = r00 * r00 + r10 * r10 + r20 * r20
    s01 = r00 * r01 + r10 * r11 + r20 * r21
    s02 = r00 * r02 + r10 * r12 + r20 * r22
    s11 = r01 * r01 + r11 * r11 + r21 * r21
    s12 = r01 * r02 + r11 * r12 + r21 * r22
    s22 = r02 * r02 + r12 * r12 + r22 * r22
    n00, n11, n22 = 1.5 - 0.5 * s00, 1.5 - 0.5 * s11, 1.5 - 0.5 * s22
    n01, n02, n12 = -(0.5 * s01), -(0.5 * s02), -(0.5 * s12)
    r00, r01, r02 = (r00 * n00 + r01 * n01 + r02 * n02, r00 * n01 + r01 * n11 + r02 * n12,
                     r00 * n02 + r01 * n12 + r02 * n22)
    r10, r11, r12 = (r10 * n00 + r11 * n01 + r12 * n02, r10 * n01 + r11 * n11 + r12 * n12,
                     r10 * n02 + r11 * n12 + r12 * n22)
    r20, r21, r22 = (r20 * n00 + r21 * n01 + r22 * n02, r20 * n01 + r21 * n11 + r22 * n12,
                     r20 * n02 + r21 * n12 + r22 * n22)
    psi_ref = (psi_ref + math.pi) % (2.0 * math.pi) - math.pi
    row = [p0, p1, p2, v0, v1, v2, r00, r01, r02, r10, r11, r12, r20, r21, r22, w0, w1, w2,
           f0, f1, f2, f3, a0, a1, a2, on_ground, psi_ref]
    if has_load:
        row += [l0, l1, l2, u0, u1, u2, mode, tension, impulse]
    return row


def resolve_cable(params: LoadParams, m_q: float, hop: float, z_c: float,
                  p0, p1, p2, v0, v1, v2, l0, l1, l2, u0, u1, u2, mode: int) -> tuple:
    """Scalar :func:`vehicles.load.resolve_cable`: (2.20), (2.10)-(2.14), cable projection."""
    m_l, length, el = params.mass_kg, params.cable_length_m, params.elasticity
    if mode >= _RAISE and l2 <= z_c and u2 <= 0.0:              # guard (2.20)
        l2, u0, u1, u2 = z_c, 0.0, 0.0, 0.0
        mode = _PULL if mode == _RAISE else _SETUP
    active = mode >= 0
    d0, d1, d2 = p0 - l0, p1 - l1, p2 - l2
    dist = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
    dn = dist if dist > 1e-12 else 1.0
    mu0, mu1, mu2 = d0 / dn, d1 / dn, d2 / dn
    taut = mode == _PULL or mode == _RAISE
    vr = (v0 - u0) * mu0 + (v1 - u1) * mu1 + (v2 - u2) * mu2
    impulse = 0.0
    if active and (taut or dist >= length) and vr > 0.0:        # guard (2.10)
        grounded = mode == _SETUP or mode == _PULL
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
        airborne_now = mode >= _RAISE or (not held and grounded)
        stays_taut = el == 0.0
        if airborne_now:
            mode = _RAISE if stays_taut else _SLACK
        else:
            mode = _PULL if stays_taut else _SETUP
        impulse = delta
    taut = mode == _PULL or mode == _RAISE
    if taut:
        vr = (v0 - u0) * mu0 + (v1 - u1) * mu1 + (v2 - u2) * mu2
        if vr < -load_model.APPROACH_TOLERANCE_M_S:             # a cable cannot push
            mode = _SLACK if mode == _RAISE else _SETUP
            taut = False
    if active and (taut or dist > length) and dist != length:
        err = length - dist
        w_q = 1.0 if (mode == _SETUP or mode == _PULL) else m_l / (m_q + m_l)
        eq, el_ = w_q * err, (1.0 - w_q) * err
        p0, p1, p2 = p0 + eq * mu0, p1 + eq * mu1, p2 + eq * mu2
        l0, l1, l2 = l0 - el_ * mu0, l1 - el_ * mu1, l2 - el_ * mu2
    return p0, p1, p2, v0, v1, v2, l0, l1, l2, u0, u1, u2, mode, impulse
