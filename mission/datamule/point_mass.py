"""The first set of Sec. 4.2.5 as the dissertation simulated it: point masses, no bus.

A check of the algorithms apart from the vehicle: the receiver (4.12), the transmitter
the double integrator (4.13) flown by u of Algorithm 4.5 with no limit, the measurements
(4.14)-(4.16), the SIR filter (Alg. 4.1-4.2) and the link budget (4.1)-(4.9) of the
channel's own functions, all in one numpy loop at tau = 0.01 s (Sec. 4.2.5: ``--step``
changes it), pointing and sensing without latency. The same functions as the ``optical-tracking`` run (its filter, its
``tracking_command``, the channel's ``optical_links`` and ``in_cone``), so the difference
between this and the flown run is the vehicle, the bus timing and the lab realism.

``python -m mission.datamule.point_mass [--printed] [--true-receiver] [--seed S] [--step TAU]``
prints the summary. ``--printed`` runs Algorithm 4.5 as printed: (4.27)/(4.33) with margin 0,
(4.22) without a bound, and line 12, pan = tilt = 0 whenever the *estimated* receiver puts
Tx outside the cone, so the beam is lost wherever the estimated and the true cone disagree
(``beam_lost_after_t_s_s``). ``--true-receiver`` points at the true receiver (line 8's
x_Rx, y_Rx; the tilt of line 9 then also uses the truth, decision C7).
"""

from __future__ import annotations

import argparse
import json
import math

import numpy as np

from bridge.geometry import wrap_pi
from channel.cone import connectivity_cone, in_cone
from channel.params import OpticalParams, load
from channel.pointing import gimbal_axis, optical_links
from mission.datamule import metrics
from mission.datamule.particle_filter import FilterConfig, ParticleFilter, initial_particles
from mission.datamule.tracking import TrackingGains, tracking_command
from vehicles.point_mass_receiver import TurnProfile, step as receiver_step


def simulate(seed: int = 1, duration_s: float = 10.0, printed: bool = False, margin_m: float = 0.5,
             max_approach_speed_m_s: float = 4.0, speed: float = 12.0, tx0=(6.0, -6.0, 3.5),
             heading_deg: float = 45.0, profile: TurnProfile = TurnProfile(),
             min_bit_rate_bps: float = 10e6, true_receiver: bool = False, step_s: float = 0.01) -> dict:
    """One run; the summary figures of the tracking mission (same keys where they apply).

    ``printed``: margin 0, (4.22) unbounded and Alg. 4.5 line 12 (no pointing outside the
    estimated cone); ``true_receiver``: point at the true receiver (line 8, decision C7);
    ``step_s``: tau of (4.12), (4.13) and the filter.
    """
    optical = load(OpticalParams, "optical_table_4_1", {})
    cone = connectivity_cone(optical, min_bit_rate_bps, math.radians(25.0))
    config = FilterConfig(speed=speed, dt=step_s)
    gains = TrackingGains.table_4_2()
    point_outside_cone = not printed
    if printed:
        margin_m, max_approach_speed_m_s = 0.0, math.inf
    rng_meas = np.random.default_rng([seed, 1])
    rng_pf = np.random.default_rng([seed, 2])
    sig = math.sqrt(0.5)
    x = np.array([0.0, 0.0, math.radians(heading_deg)])
    p, v = np.array(tx0, float), np.zeros(3)
    pf = None
    rows, errors, u_max = [], [], 0.0
    last_w = 0.0
    for k in range(int(round(duration_s / config.dt))):
        t = k * config.dt
        omega = profile.omega(t)
        dx, dy = x[0] - p[0], x[1] - p[1]
        n = rng_meas.standard_normal(3)
        z_w, z = omega + sig * n[0], (math.hypot(dx, dy) + sig * n[1], math.atan2(dy, dx) + sig * n[2])
        if pf is None:
            pf = ParticleFilter(config, initial_particles(config, z, p, x[2], math.radians(20.0), rng_pf))
        else:
            pf.update(last_w, z, p, rng_pf.standard_normal(config.n), float(rng_pf.random()))
        last_w = z_w
        est = pf.estimate()
        errors.append((t, est[0] - x[0], est[1] - x[1], float(wrap_pi(est[2] - x[2]))))
        rx = np.array([x[0], x[1], 0.0])
        cmd = tracking_command(p, v, est, speed, cone, gains, rx if true_receiver else None, point_outside_cone,
                               margin_m, max_approach_speed_m_s)
        axes = np.stack([gimbal_axis(cmd.pan, cmd.tilt), np.array([0.0, 0.0, 1.0])])
        links = optical_links(np.stack([p, rx]), axes, optical)
        h, r = p[2] - 0.0, math.hypot(p[0] - x[0], p[1] - x[1])
        rows.append((t, bool(in_cone(cone, h, r)), float(links.bit_rate[0, 1]), float(links.bit_rate[1, 0]),
                     float(links.phi[0, 1])))
        u_max = max(u_max, float(np.linalg.norm(cmd.u)))
        # (4.13) and (4.12) one step on
        p, v = p + config.dt * v, v + config.dt * cmd.u
        x = receiver_step(x, omega, speed, config.dt)
    o = np.array(rows, float)
    e = np.array(errors, float)
    t_s = metrics.time_in_cone_for_good(o[:, 0], o[:, 1].astype(bool))
    after = o[:, 0] >= t_s if t_s is not None else np.zeros(len(o), bool)
    return {
        "printed": printed, "true_receiver": true_receiver, "step_s": step_s, "seed": seed, "t_s": t_s,
        "downlink": metrics.rate_stats(o[:, 0], o[:, 2], t_s),
        "uplink": metrics.rate_stats(o[:, 0], o[:, 3], t_s),
        "beam_lost_after_t_s_s": round(float(np.count_nonzero(o[after, 2] < min_bit_rate_bps)) * step_s, 6),
        "filter_error": {name: metrics.error_stats(e[:, i]) for i, name in ((1, "x_m"), (2, "y_m"), (3, "theta_rad"))},
        "pointing_error_after_t_s_deg": (round(math.degrees(float(o[after, 4].max())), 4) if after.any() else None),
        "max_acceleration_m_s2": round(u_max, 2),
    }


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m mission.datamule.point_mass", description=__doc__.splitlines()[0])
    parser.add_argument("--printed", action="store_true",
                        help="Alg. 4.5 as printed: (4.27), (4.33), (4.22) unbounded, line 12")
    parser.add_argument("--true-receiver", action="store_true", help="point at the true receiver (line 8)")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--step", type=float, default=0.01, help="tau, s (Sec. 4.2.5: 0.01)")
    args = parser.parse_args(argv)
    print(json.dumps(simulate(args.seed, printed=args.printed, true_receiver=args.true_receiver,
                              step_s=args.step), indent=2))


if __name__ == "__main__":
    main()
