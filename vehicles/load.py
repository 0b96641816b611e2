"""Cable-suspended point load: the hybrid automaton of Sec. 2.2-2.3, batched.

Modes (``LoadMode``): Setup, Pull, Raise of Fig. 2.3, plus Slack (cable slack with the load
in the air: ballistic load, not in the dissertation) and Detached (no cable on this row:
the hook released the load, or the row never had one).  Placing the load, the extension
Chapter 2 names as future work, adds the release (:func:`release`) and Detached's dynamics:
The massless unstretchable cable is a unilateral distance constraint ||r_q - r_l|| <= l:

* taut (Pull, Raise): the tension T is the constraint force that keeps the distance, from
  (2.4)-(2.5) differentiated twice, T = m (a_rel_free . mu + |v_rel,perp|^2 / l) with m the
  reduced mass m_q m_l / (m_q + m_l) in Raise and m_q in Pull (load held by the ground);
  at rest this is (2.15) in Pull and (2.19) in Raise;
* Pull -> Raise when the tension lifts the load, T mu_z > m_l g (guard (2.16));
* Pull -> Setup, Raise -> Slack when T <= epsilon (guard (2.17));
* Raise -> Pull, Slack -> Setup when the load touches the ground (guard (2.20));
* Setup -> Pull / Raise and Slack -> Raise when ||r_q - r_l|| >= l (guard (2.10)) while
  separating: cable collision reset (2.11)-(2.13) with the impulse (2.14);
* any mode -> Detached when the hook opens (:func:`release`): the tension is zero from
  then on; a load above the ground falls ballistically (gravity and the external forces
  on the load, the last component of (2.18) with T = 0) and lands inelastically, as in
  (2.20); a load on the ground stays where it rests (static friction holds it, no
  sliding);
* Detached -> Setup when an empty hook catches a body resting on the ground within a
  cable length (:func:`attach`, the hooking of docs/vehicles.md): the load starts at the
  body's point with the cable slack, the set Init of Sec. 2.3, and the automaton lifts it
  as any load (Pull, Raise).
"""

from __future__ import annotations

import dataclasses
import enum

import numpy as np

from vehicles.params import LoadParams


class LoadMode(enum.IntEnum):
    """Discrete state q of the hybrid automaton H (Sec. 2.3), as published."""

    DETACHED = -1
    SETUP = 0
    PULL = 1
    RAISE = 2
    SLACK = 3


# Relative approach speed along the cable above which a taut cable goes slack, m/s
# (integration round-off stays far below it).
APPROACH_TOLERANCE_M_S = 1e-4

# the modes as plain ints, for the int8 mode arrays and the per-substep scalar path
DETACHED, SETUP, PULL, RAISE, SLACK = (int(m) for m in LoadMode)


@dataclasses.dataclass(frozen=True, eq=False)
class LoadState:
    """Batched state of the cable-suspended loads, one row per quadrotor.

    Attributes
    ----------
    position : numpy.ndarray
        r_l, load centre, m, ENU, shape (N, 3).
    velocity : numpy.ndarray
        v_l, m/s, ENU, shape (N, 3).
    mode : numpy.ndarray
        ``LoadMode`` values, int8, shape (N,).
    tension_n : numpy.ndarray
        Cable tension T at the end of the step, N, shape (N,).
    impulse_n_s : numpy.ndarray
        Sum of the collision impulses delta (2.14) applied during the step, N s, shape (N,)
        (negative: the quadrotor is pulled back along mu).
    """

    position: np.ndarray
    velocity: np.ndarray
    mode: np.ndarray
    tension_n: np.ndarray
    impulse_n_s: np.ndarray


def contact_height(params: LoadParams, ground_height_m: float) -> float:
    """Height of the load centre resting on the ground, m."""
    return ground_height_m + params.radius_m


def release(state: LoadState, rows: np.ndarray) -> LoadState:
    """The loads of ``rows`` (bool, shape (N,)) after their hooks opened: Detached, T = 0.

    Position and velocity are kept (the release is instantaneous and exerts no impulse);
    from the next substep a load in the air falls, one on the ground stays.
    """
    rows = np.asarray(rows, dtype=bool)
    mode = np.where(rows, DETACHED, state.mode).astype(np.int8)
    return dataclasses.replace(state, mode=mode, tension_n=np.where(rows, 0.0, state.tension_n))


def attach(state: LoadState, rows: np.ndarray, positions: np.ndarray) -> LoadState:
    """The loads of ``rows`` (bool, shape (N,)) after their empty hooks caught a body at
    rest at ``positions`` (load centres, m, ENU, (N, 3); other rows ignored): Setup, at
    rest, T = 0.

    The caller guarantees the geometry of Init (Sec. 2.3): the body rests on the ground
    and lies within a cable length of the quadrotor, so the cable starts slack.
    """
    rows = np.asarray(rows, dtype=bool)
    positions = np.asarray(positions, dtype=float).reshape(-1, 3)
    return dataclasses.replace(
        state, position=np.where(rows[:, None], positions, state.position),
        velocity=np.where(rows[:, None], 0.0, state.velocity),
        mode=np.where(rows, SETUP, state.mode).astype(np.int8),
        tension_n=np.where(rows, 0.0, state.tension_n))


def free_flying(mode: np.ndarray, p_l: np.ndarray, z_contact: float) -> np.ndarray:
    """Rows whose load moves under gravity: in the air on a taut or slack cable (Raise,
    Slack) or released above the ground (Detached), bool, shape (N,)."""
    return (mode >= RAISE) | ((mode == DETACHED) & (p_l[:, 2] > z_contact))


def initial_load_state(params: LoadParams, quad_positions: np.ndarray, load_positions: np.ndarray,
                       ground_height_m: float = 0.0, attached: np.ndarray | None = None) -> LoadState:
    """Loads at rest at ``load_positions`` (N, 3); the mode follows from the geometry.

    A load at rest on the ground with the quadrotor closer than l starts in Setup, the set
    Init of Sec. 2.3; a load in the air starts in Raise if the cable is taut, else Slack.
    """
    p_l = np.array(load_positions, dtype=float).reshape(-1, 3)
    p_q = np.asarray(quad_positions, dtype=float).reshape(-1, 3)
    dist = np.linalg.norm(p_q - p_l, axis=1)
    grounded = p_l[:, 2] <= contact_height(params, ground_height_m) + 1e-9
    taut = dist >= params.cable_length_m - 1e-9
    mode = np.where(grounded, np.where(taut, LoadMode.PULL, LoadMode.SETUP),
                    np.where(taut, LoadMode.RAISE, LoadMode.SLACK))
    if attached is not None:
        mode = np.where(attached, mode, LoadMode.DETACHED)
    n = p_l.shape[0]
    return LoadState(p_l, np.zeros((n, 3)), mode.astype(np.int8), np.zeros(n), np.zeros(n))


def cable_tension(params: LoadParams, mass_q: float, g: float, a_q_free: np.ndarray,
                  p_q: np.ndarray, v_q: np.ndarray, p_l: np.ndarray, v_l: np.ndarray,
                  mode: np.ndarray, a_l_external: np.ndarray | None = None
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Tension T (N,), unit vector mu load -> quadrotor (N, 3) and the updated mode (N,).

    ``a_q_free`` is the quadrotor acceleration without the cable, m/s^2, (N, 3).
    ``a_l_external`` is the load's acceleration by forces other than gravity and the cable
    (drag, wind), m/s^2, (N, 3); it enters the tension with the load in the air.  Applies
    guards (2.16) and (2.17).  T is zero in Setup, Slack and Detached.
    """
    d = p_q - p_l
    if not ((mode == PULL) | (mode == RAISE)).any():
        n = p_q.shape[0]
        return np.zeros(n), np.zeros((n, 3)), mode
    dist = np.sqrt(np.einsum("ij,ij->i", d, d))
    mu = d / np.where(dist > 1e-12, dist, 1.0)[:, None]
    v_rel = v_q - v_l
    vr = np.einsum("ij,ij->i", v_rel, mu)
    centripetal = (np.einsum("ij,ij->i", v_rel, v_rel) - vr * vr) / params.cable_length_m
    aq_mu = np.einsum("ij,ij->i", a_q_free, mu)
    m_l = params.mass_kg
    t_pull = mass_q * (aq_mu + centripetal)                     # load held: (2.15) at rest
    pull = mode == PULL
    lift = pull & (t_pull * mu[:, 2] > m_l * g)                 # guard (2.16)
    rise = (mode == RAISE) | lift
    m_red = mass_q * m_l / (mass_q + m_l)
    relative = aq_mu + g * mu[:, 2]                             # a_q_free - a_l_free along mu
    if a_l_external is not None:
        relative = relative - np.einsum("ij,ij->i", a_l_external, mu)
    t_raise = m_red * (relative + centripetal)                  # (2.19) at rest
    tension = np.where(rise, t_raise, np.where(pull, t_pull, 0.0))
    slack = (pull | rise) & (tension <= params.tension_epsilon_n)  # guard (2.17)
    tension = np.where(slack, 0.0, tension)
    new_mode = np.where(rise, RAISE, mode)
    new_mode = np.where(slack, np.where(rise, SLACK, SETUP), new_mode)
    return tension, mu, new_mode.astype(np.int8)


def collision_impulse(mass_q: float, mass_l: float, v_rel_mu: np.ndarray,
                      elasticity: float = 0.0) -> np.ndarray:
    """Impulse delta of the cable collision, N s, shape (N,), from (2.11)-(2.13).

    delta = -(1 + k_e) m_q m_l / (m_q + m_l) (v_q - v_l) . mu; with the load at rest and
    k_e = 0 this is (2.14).
    """
    return -(1.0 + elasticity) * mass_q * mass_l / (mass_q + mass_l) * v_rel_mu


def resolve_cable(params: LoadParams, mass_q: float, hop_speed_m_s: float, z_contact: float,
                  p_q: np.ndarray, v_q: np.ndarray, p_l: np.ndarray, v_l: np.ndarray,
                  mode: np.ndarray) -> tuple[np.ndarray, ...]:
    """End-of-substep resets: load ground contact (2.20), cable collision (2.10)-(2.14).

    A load landing stops (inelastic, no sliding), on a cable or released (Detached).  A collision that would give a grounded
    load less than ``hop_speed_m_s`` upward (what gravity removes in one substep) is
    absorbed by the ground, so the quadrotor alone loses its radial velocity; this avoids
    Zeno chatter.  Taut cables are projected back to length l (mass-weighted).

    Returns
    -------
    tuple
        p_q, v_q, p_l, v_l, mode, impulse delta (N,) in N s.
    """
    m_l, length = params.mass_kg, params.cable_length_m
    airborne = mode >= RAISE
    landed = airborne & (p_l[:, 2] <= z_contact) & (v_l[:, 2] <= 0.0)
    if landed.any():
        p_l = p_l.copy()
        p_l[:, 2] = np.where(landed, z_contact, p_l[:, 2])
        v_l = np.where(landed[:, None], 0.0, v_l)
        mode = np.where(landed, np.where(mode == RAISE, PULL, SETUP), mode).astype(np.int8)
    dropped = (mode == DETACHED) & (p_l[:, 2] <= z_contact) & (v_l[:, 2] <= 0.0)
    if dropped.any():
        # a released load lands like (2.20): inelastic, no sliding; it stays Detached
        p_l = p_l.copy()
        p_l[:, 2] = np.where(dropped, z_contact, p_l[:, 2])
        v_l = np.where(dropped[:, None], 0.0, v_l)
    active = mode >= 0
    d = p_q - p_l
    dist = np.sqrt(np.einsum("ij,ij->i", d, d))
    mu = d / np.where(dist > 1e-12, dist, 1.0)[:, None]
    taut = (mode == PULL) | (mode == RAISE)
    vr = np.einsum("ij,ij->i", v_q - v_l, mu)
    collide = active & (taut | (dist >= length)) & (vr > 0.0)          # guard (2.10)
    impulse = np.zeros(p_q.shape[0])
    grounded = (mode == SETUP) | (mode == PULL)
    if collide.any():
        delta = np.where(collide, collision_impulse(mass_q, m_l, vr, params.elasticity), 0.0)
        v_l_try = v_l - (delta / m_l)[:, None] * mu                     # (2.12)
        held = collide & grounded & (v_l_try[:, 2] <= hop_speed_m_s)
        delta = np.where(held, -(1.0 + params.elasticity) * mass_q * vr, delta)
        v_q = v_q + (delta / mass_q)[:, None] * mu                      # (2.11)
        v_l = np.where(held[:, None], v_l, v_l_try)
        hop = collide & ~held
        stays_taut = params.elasticity == 0.0
        airborne_now = (mode >= RAISE) | (hop & grounded)
        after = np.where(airborne_now, RAISE if stays_taut else SLACK,
                         PULL if stays_taut else SETUP)
        mode = np.where(collide, after, mode).astype(np.int8)
        impulse = delta
    taut = (mode == PULL) | (mode == RAISE)
    # A cable cannot push: bodies approaching each other along mu leave the taut modes
    # (Raise -> Slack, Pull -> Setup) instead of being projected apart, which would keep
    # the approach velocity forever while the distance stays at l.
    vr = np.einsum("ij,ij->i", v_q - v_l, mu)
    approach = taut & (vr < -APPROACH_TOLERANCE_M_S)
    if approach.any():
        mode = np.where(approach, np.where(mode == RAISE, SLACK, SETUP), mode).astype(np.int8)
        taut = taut & ~approach
    fix = active & (taut | (dist > length)) & (dist != length)
    if fix.any():
        err = np.where(fix, length - dist, 0.0)
        grounded = (mode == SETUP) | (mode == PULL)
        w_q = np.where(grounded, 1.0, m_l / (mass_q + m_l))
        p_q = p_q + (w_q * err)[:, None] * mu
        p_l = p_l - ((1.0 - w_q) * err)[:, None] * mu
    return p_q, v_q, p_l, v_l, mode, impulse
