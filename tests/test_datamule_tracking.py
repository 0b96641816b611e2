"""Data mule Part A (docs/datamule.md): particle filter (Alg. 4.1-4.2), controller (Alg. 4.5), and the
``optical-tracking`` scenario as a whole run on the in-process bus: the transmitter
enters the cone for good and keeps 10 Mbps."""

from __future__ import annotations

import math

import numpy as np
import pytest

from channel.cone import connectivity_cone, in_cone
from channel.params import OpticalParams, load
from conftest import read_summary, run_cli
from mission.datamule.particle_filter import (FilterConfig, ParticleFilter, initial_particles,
                                              particle_filter_loop, systematic_resample_indices)
from mission.datamule.tracking import TrackingGains, inner_cone, tracking_command
from vehicles.point_mass_receiver import TurnProfile, step as receiver_step

CONE = connectivity_cone(load(OpticalParams, "optical_table_4_1", {}), 10e6, math.radians(25.0))


# -- particle filter ---------------------------------------------------------------------

def test_systematic_resampling_copies_each_particle_n_w_times():
    rng = np.random.default_rng(4)
    w = rng.random(1000)
    w /= w.sum()
    for u1 in (0.0, 0.37, 0.999):
        idx = systematic_resample_indices(w, u1 / w.size)
        counts = np.bincount(idx, minlength=w.size)
        assert counts.sum() == w.size
        # systematic resampling: every particle gets floor or ceil of N w_i copies
        assert np.all(np.abs(counts - w.size * w) < 1.0 + 1e-9)
        assert np.all(np.diff(idx) >= 0)


def test_resampling_reads_the_old_set_not_the_overwritten_one():
    """Alg. 4.2 as printed overwrites x_j in place: here x_3 would get x_1 instead of x_2."""
    particles = np.array([[1.0, 0, 0], [2.0, 0, 0], [3.0, 0, 0], [4.0, 0, 0]])
    idx = systematic_resample_indices(np.array([0.5, 0.5, 0.0, 0.0]), 0.1 / 4)
    assert particles[idx][:, 0].tolist() == [1.0, 1.0, 2.0, 2.0]
    config = FilterConfig(n=4, n_threshold=4.5, sigma_r=1e3, sigma_b=1e3)   # flat likelihood
    new, w, resampled = particle_filter_loop(particles.tolist(), [0.5, 0.5, 1e-300, 1e-300], config,
                                             0.0, (1.0, 0.0), (100.0, 100.0), np.zeros(4), 0.1)
    assert resampled and w == [0.25] * 4
    assert [round(p[0] - 0.12, 9) for p in new] == [1.0, 1.0, 2.0, 2.0]


def test_vectorised_filter_equals_the_per_particle_loop():
    config = FilterConfig(n=300)
    rng = np.random.default_rng(11)
    p_tx = np.array([6.0, -6.0, 3.5])
    particles = initial_particles(config, (8.5, 2.36), p_tx, math.radians(45), 0.3, rng)
    pf = ParticleFilter(config, particles)
    loop_p, loop_w = particles.tolist(), [1.0 / config.n] * config.n
    resampled = 0
    for k in range(40):
        noise, u1 = rng.standard_normal(config.n), float(rng.random())
        z = (8.5 + 0.3 * math.sin(k / 5), 2.36 + 0.4 * math.cos(k / 3))
        did = pf.update(0.2, z, p_tx, noise, u1)
        loop_p, loop_w, loop_did = particle_filter_loop(loop_p, loop_w, config, 0.2, z, p_tx, noise, u1)
        assert did == loop_did
        resampled += did
        np.testing.assert_allclose(pf.particles, np.array(loop_p), rtol=0, atol=1e-9)
        np.testing.assert_allclose(pf.weights, np.array(loop_w), rtol=1e-9, atol=1e-15)
    assert resampled >= 3   # the comparison covered resampling


def test_filter_tracks_a_known_receiver_trajectory():
    """(4.12) with the chosen turn profile, Table 4.2's noise, Tx 2 m beside the receiver."""
    config = FilterConfig()
    rng = np.random.default_rng(5)
    profile = TurnProfile()
    x = np.array([0.0, 0.0, math.radians(45.0)])
    sig = math.sqrt(0.5)

    def sense(x, p_tx, omega):
        dx, dy = x[0] - p_tx[0], x[1] - p_tx[1]
        return (omega + sig * rng.standard_normal(), math.hypot(dx, dy) + sig * rng.standard_normal(),
                math.atan2(dy, dx) + sig * rng.standard_normal())

    p_tx = np.array([1.5, -1.5, 2.0])
    z_w, z_r, z_b = sense(x, p_tx, profile.omega(0.0))
    pf = ParticleFilter(config, initial_particles(config, (z_r, z_b), p_tx, math.radians(45), 0.35, rng))
    errors = []
    for k in range(1, 1000):
        x = receiver_step(x, profile.omega((k - 1) * config.dt), config.speed, config.dt)
        p_tx = np.array([x[0] + 1.0, x[1] - 1.0, 2.0])
        z_w_next, z_r, z_b = sense(x, p_tx, profile.omega(k * config.dt))
        est = pf.step(z_w, (z_r, z_b), p_tx, rng)
        z_w = z_w_next
        errors.append((est[0] - x[0], est[1] - x[1], (est[2] - x[2] + math.pi) % (2 * math.pi) - math.pi))
    e = np.abs(np.array(errors))
    after = e[100:]          # from 1 s on
    assert after[:, :2].max() < 1.2 and np.sqrt(np.mean(after[:, :2] ** 2)) < 0.4
    assert after[:, 2].max() < 0.3
    assert pf.resampled > 10


# -- controller --------------------------------------------------------------------------

def test_inside_the_cone_the_reference_is_the_axis_and_the_gimbal_points_at_the_estimate():
    gains = TrackingGains.table_4_2()
    est = np.array([1.0, 2.0, 0.3])
    p_tx = np.array([1.5, 2.2, 2.0])
    cmd = tracking_command(p_tx, np.zeros(3), est, 12.0, CONE, gains)
    assert cmd.in_cone
    np.testing.assert_allclose(cmd.p_ref, [1.0, 2.0, 2.0])                    # (4.27)
    d = np.array([1.0, 2.0, 0.0]) - p_tx
    assert cmd.pan == pytest.approx(math.atan2(d[1], d[0]))                   # (4.28)
    assert cmd.tilt == pytest.approx(math.asin(2.0 / np.linalg.norm(d)))
    np.testing.assert_allclose(cmd.v_ref, [12 * math.cos(0.3), 12 * math.sin(0.3), 0.0])


def test_control_is_negative_feedback_and_zero_on_the_reference():
    gains = TrackingGains.table_4_2()
    est = np.array([0.0, 0.0, 0.0])
    p_tx = np.array([0.0, 0.0, 2.0])
    on_ref = tracking_command(p_tx, np.array([12.0, 0.0, 0.0]), est, 12.0, CONE, gains)
    np.testing.assert_allclose(on_ref.u, 0.0, atol=1e-12)
    fast = tracking_command(p_tx, np.array([13.0, 0.0, 0.5]), est, 12.0, CONE, gains)
    np.testing.assert_allclose(fast.u, [-8.5, 0.0, -4.25])                   # opposes the velocity error


def test_outside_the_cone_the_transmitter_is_pulled_into_it():
    gains = TrackingGains.table_4_2()
    est = np.array([0.0, 0.0, 0.0])
    above = tracking_command(np.array([0.5, 0.0, 3.5]), np.zeros(3), est, 0.0, CONE, gains)
    assert not above.in_cone
    np.testing.assert_allclose(above.p_ref, [0.5, 0.0, CONE.height_m])       # (4.29)
    assert above.u[2] < 0
    side = np.array([6.0, -6.0, 3.5])
    for margin in (0.0, 0.5):
        cmd = tracking_command(side, np.zeros(3), est, 0.0, CONE, gains, approach_margin_m=margin)
        h, r = cmd.p_ref[2], math.hypot(*cmd.p_ref[:2])
        assert in_cone(CONE, h, r - 1e-9)
        # on the cone surface, or the margin inside both its slant and its top
        inside_by = min((h * CONE.radius_m - r * CONE.height_m) / CONE.slant_height_m, CONE.height_m - h)
        assert inside_by == pytest.approx(margin, abs=1e-9)
        assert np.dot(cmd.u, cmd.p_ref - side) > 0


def test_inner_cone_surface_is_the_margin_inside():
    inner, lift = inner_cone(CONE, 0.5)
    # a point on the inner slant: distance to the outer slant line is the margin
    s = np.array([inner.radius_m * 0.5, lift + inner.height_m * 0.5])
    normal = np.array([math.cos(CONE.half_angle_rad), -math.sin(CONE.half_angle_rad)])
    assert float(np.dot(-s, normal)) == pytest.approx(0.5)
    assert lift + inner.height_m == pytest.approx(CONE.height_m - 0.5)
    with pytest.raises(ValueError):
        inner_cone(CONE, 2.0)


# -- the scenario ---------------------------------------------------------------------------

@pytest.fixture(scope="module")
def tracking_run(optical_tracking_run):
    # the full in-process run, shared with test_datamule_tracking_variants.py (conftest.py)
    folder = optical_tracking_run
    summary = read_summary(folder)
    assert summary["completed"] is True
    return folder, summary["participants"]["track"]


@pytest.mark.slow
def test_transmitter_enters_the_cone_for_good_and_keeps_10_mbps(tracking_run):
    folder, s = tracking_run
    assert s["refused_commands"] == [] and s["offboard_since_s"] < 0.2
    assert s["t_s"] is not None and s["stays_in_cone"] is True
    assert s["t_s"] < 9.0                               # at least a second in the cone
    assert s["downlink"]["min_mbps"] >= 10.0            # the acceptance: never below B_min after t_s
    assert s["downlink"]["samples"] >= 100
    assert s["downlink_link_after_t_s"] is True
    assert s["uplink"]["samples"] == s["downlink"]["samples"]
    assert s["pointing_error_after_t_s_deg"]["max"] < 25.0          # phi_max
    rows = np.genfromtxt(folder / "track_optical.csv", delimiter=",", names=True)
    after = rows["t_s"] >= s["t_s"]
    assert np.all(rows["in_cone"][after] == 1) and rows["down_bps"][after].min() >= 10e6
    for name in ("track_fig4_7.png", "track_fig4_8.png", "track_fig4_9.png", "track_fig4_10.png"):
        assert (folder / name).stat().st_size > 10_000


@pytest.mark.slow
def test_filter_errors_of_the_run(tracking_run):
    _, s = tracking_run
    e = s["filter_error"]
    assert e["x_m"]["rms"] < 0.6 and e["y_m"]["rms"] < 0.6 and e["theta_rad"]["rms"] < 0.15
    assert s["filter_updates"] >= 990 and s["filter_resamplings"] > 0
    # in the cone (what the pointing uses) within a metre and 0.3 rad (seed 1: 0.51 m, 0.23 m, 0.14 rad;
    # the dissertation's Fig. 4.8: 0.66 m, 0.91 m, 0.15 rad over its run)
    after = s["filter_error_after_t_s"]
    assert after["x_m"]["max"] < 1.0 and after["y_m"]["max"] < 1.0 and after["theta_rad"]["max"] < 0.3


def test_bad_margin_is_one_line_before_anything_runs(tmp_path):
    result = run_cli("run", "optical-tracking", "--in-process", "--no-progress", "--out", str(tmp_path / "r"),
                     "--set", "track.approach_margin_m=2.0")
    assert result.returncode == 2
    assert "approach_margin_m" in result.stderr and len(result.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "r").exists()



def test_printed_algorithm_on_point_masses_reproduces_the_first_set():
    """Without the vehicle: (4.12) and (4.13) point masses, Alg. 4.5's controller as printed
    (margin 0, (4.22) unbounded), the same filter and the channel's link budget. The
    dissertation: in the cone at 0.92 s, downlink min 17.38 / mean 78.31 Mbit/s, uplink
    min 9.04. With line 12 as printed (no pointing while the *estimate* puts Tx outside the
    cone) the beam goes dark after t_s wherever the estimated and the true cone disagree."""
    from mission.datamule.point_mass import simulate

    s = simulate(seed=1, margin_m=0.0, max_approach_speed_m_s=math.inf)   # pointing kept (C2)
    assert s["t_s"] is not None and s["t_s"] < 1.5
    assert 10.0 < s["downlink"]["min_mbps"] < 30.0 and 50.0 < s["downlink"]["mean_mbps"] < 200.0
    assert s["uplink"]["min_mbps"] < 10.0 < s["uplink"]["mean_mbps"]   # the uplink dips below B_min at entry
    assert s["max_acceleration_m_s2"] > 50.0                           # what no quadrotor can fly
    assert s["beam_lost_after_t_s_s"] == 0.0
    literal = simulate(seed=1, printed=True)
    assert literal["t_s"] == s["t_s"]                                  # the gimbal does not steer Tx
    assert literal["beam_lost_after_t_s_s"] > 0.0 and literal["downlink"]["min_mbps"] == 0.0


def test_sweep_starts_cover_the_12_distances_outside_the_cone():
    from mission.datamule.staging import sweep_start

    rng = np.random.default_rng(0)
    seen = set()
    for seed in range(1, 25):
        k, d, start = sweep_start(seed, np.zeros(3), CONE.slant_height_m, rng)
        assert k == (seed - 1) % 12 + 1 and d == pytest.approx(k * CONE.slant_height_m / 4)
        assert np.linalg.norm(start) == pytest.approx(d)
        elevation = math.degrees(math.asin(start[2] / d))
        assert 10.0 <= elevation <= 40.0
        assert not in_cone(CONE, start[2], math.hypot(start[0], start[1]))
        seen.add(k)
    assert seen == set(range(1, 13))


def test_staging_brings_a_double_integrator_to_rest_at_the_start():
    from mission.datamule.staging import Staging

    target = np.array([3.0, -2.0, 1.5])
    staging, p, v, dt_us = Staging(target), np.array([-2.0, -2.0, 0.0]), np.zeros(3), 10_000
    for k in range(1500):
        u = staging.command(k * dt_us, p, v)
        p, v = p + 0.01 * v, v + 0.01 * (u + np.array([0.0, 0.0, -0.3]))   # a constant bias: the integral
        if staging.done_us is not None:
            break
    assert staging.done_us is not None and staging.done_us < 6_000_000   # 3.3 s path + 1 s hold
    assert np.linalg.norm(p - target) < 0.05 and np.linalg.norm(v) < 0.2
