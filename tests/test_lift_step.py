"""lift_step closed loop on a minimal point-mass quad + cable + load plant (Exp. 1-3 shape)."""

from dataclasses import replace

import numpy as np
import pytest

from mission.lift.cascade import CascadeInput, bumpless_integral, cable_force
from mission.lift.modes import LiftMode
from mission.lift.params import load_params
from mission.lift.step import LiftObservation, initial_memory, lift_step

def _with_cascade_sim3d(params):
    """Add the event-triggered cascade with estimator on Exp. 1's geometry (lift_step's branch
    that holds r_pull until (2.16)); the bundled sim3d now flies the geometric controller."""
    exp = replace(params.experiments["sim3d"], name="cascade_sim3d", controller="cascade",
                  durations=(4.0, 8.0), pull_ramp_n_per_s=0.0)
    return replace(params, experiments={**params.experiments, exp.name: exp})


P = _with_cascade_sim3d(load_params())
G, MQ, ML, L = P.gravity, P.quad_mass, P.load_mass, P.cable_length
E3 = np.array([0.0, 0.0, 1.0])


def simulate(name, t_end=18.0, k_cable=2000.0, c_cable=20.0):
    """Ideal attitude loop; cable = unilateral stiff spring-damper; rigid ground under the load."""
    exp = P.experiments[name]
    mem = initial_memory(P, exp)
    if exp.integral_action:  # hovering at r_q0 under the experiment's controller, as the client hands over
        hover = CascadeInput(exp.r_q0, np.zeros(3), np.eye(3), exp.r_l0, np.zeros(3), LiftMode.SETUP,
                             MQ * G, MQ, ML, G)
        mem = replace(mem, error_integral=bumpless_integral(
            mem.error_integral, cable_force(hover, exp.switching), MQ, P.cascade))
    rq, vq = exp.r_q0.copy(), np.zeros(3)
    rl, vl = exp.r_l0.copy(), np.zeros(3)
    aq, al = np.zeros(3), np.zeros(3)
    z0, dt_bus, n_sub = exp.r_l0[2], 0.01, 10
    log = []
    for k in range(int(t_end / dt_bus)):
        obs = LiftObservation(k * dt_bus, dt_bus, rq, vq, np.eye(3), rl, al, aq)
        mem, out = lift_step(mem, obs, P, exp)
        cmd = out.command
        for _ in range(n_sub):
            d = rq - rl
            dist = np.linalg.norm(d)
            mu = d / dist
            stretch = dist - L
            tension = max(0.0, k_cable * stretch + c_cable * np.dot(vq - vl, mu)) if stretch > 0 else 0.0
            aq = cmd.thrust * cmd.rotation[:, 2] / MQ - G * E3 - tension * mu / MQ
            al = -G * E3 + tension * mu / ML
            if rl[2] <= z0 and al[2] < 0.0:
                al = np.zeros(3)  # resting on the ground (friction holds it in x, y)
            vq, vl = vq + aq * n_sub ** -1 * dt_bus, vl + al * dt_bus / n_sub
            rq, rl = rq + vq * dt_bus / n_sub, rl + vl * dt_bus / n_sub
            if rl[2] < z0:
                rl[2], vl[2] = z0, max(vl[2], 0.0)
        log.append((k * dt_bus, mem.mode, rq.copy(), rl.copy(), out.reference.position, out.mass_estimate))
    return log


def first_time(log, mode):
    return next(t for t, m, *_ in log if m == mode)


def test_experiment_1_mode_sequence_and_final_error():
    log = simulate("exp1")
    t_pull, t_raise = first_time(log, LiftMode.PULL), first_time(log, LiftMode.RAISE)
    # The cable gets within the 1 cm guard tolerance near the end of segment 1 (4 s); the
    # load can rise only once segment 2 has started (5 s): at r_pull with no tracking error
    # (2.15) keeps the tension constant. The dissertation measured 4.8 s and 6.8 s.
    assert 3.0 < t_pull <= 4.8
    assert 5.0 < t_raise < 7.0
    assert log[-1][1] == LiftMode.RAISE
    r_lf = P.experiments["exp1"].r_l0 + E3 * 1.0
    assert np.linalg.norm(log[-1][3] - r_lf) < 0.05  # Fig. 2.15(c): e_zl < 0.05 m at the end


@pytest.mark.slow
def test_no_switching_and_direct_trajectory_still_lift():
    for name in ("exp2", "exp3"):
        log = simulate(name)
        assert log[-1][1] == LiftMode.RAISE
        assert log[-1][3][2] - P.experiments[name].r_l0[2] == pytest.approx(1.0, abs=0.1)


def test_event_triggered_with_estimator_converges_to_system_mass():
    log = simulate("cascade_sim3d", t_end=20.0)
    t_raise = first_time(log, LiftMode.RAISE)
    masses = np.array([m for t, *_, m in log if t > t_raise + 8.0])
    assert masses.size > 0
    assert np.all(np.abs(masses / (MQ + ML) - 1.0) < 0.05)


def test_no_switching_pulls_with_exp1_and_raises_later_in_the_plant():
    # Decision 9 (docs/lift.md) on the minimal plant: same Setup -> Pull, later Pull -> Raise.
    exp1, exp2 = simulate("exp1"), simulate("exp2")
    assert first_time(exp2, LiftMode.PULL) == pytest.approx(first_time(exp1, LiftMode.PULL), abs=0.1)
    assert first_time(exp2, LiftMode.RAISE) > first_time(exp1, LiftMode.RAISE) + 1.0
