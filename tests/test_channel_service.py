"""Channel service in-process: measurements against closed forms, traffic, optical, seeds."""

import math

import numpy as np
import pytest
from scipy.special import ndtri

from bridge.geometry import quaternion_from_euler_zyx
from bridge.participant import StepInfo
from bridge.schemas import net
from bridge.schemas.clock import Message
from bridge.schemas.state import BodyKind, BodyState
from channel import service
from bridge.participant import in_process
from channel.bench import naive_rf
from channel.params import load_antenna, load_rf
from channel.pointing import pan_tilt_towards
from channel.rf import rss_db

DT = 10_000
NOISE_FREE = {"shadowing_sigma_db": 0.0, "vicinity_m": math.inf}  # aggregate over every node


def state(name, kind, position, yaw=0.0, t_us=0):
    body = BodyState(kind, t_us, np.asarray(position, float), attitude_q=quaternion_from_euler_zyx(0, 0, yaw))
    return Message(name, 0, f"state/{name}", body.encode())


def run(svc, context, steps, bodies, extra=None):
    """Step the mounted service; ``extra(step) -> list[Message]``; returns the outbox per step."""
    outs = []
    for k in range(steps):
        messages = [state(*b, t_us=k * DT) for b in bodies] + (extra(k) if extra else [])
        svc.step(StepInfo(k, k * DT, DT), messages)
        outs.append(context.take_outbox()[2])
        context.run_deferred()
    return outs


def decoded(outbox, key, cls):
    return [cls.decode(p) for _, k, p in outbox if k == key]


@pytest.fixture
def make(tmp_path):
    made = []

    def _make(params, seed=0):
        folder = tmp_path / f"c{len(made)}"
        folder.mkdir()
        mounted = in_process(service, "channel", params, folder, DT, seed)
        made.append(mounted)
        return mounted.context, mounted
    yield _make
    for svc in made:
        svc.close()


def test_rss_and_graph_match_the_closed_form(make):
    ctx, svc = make({"nodes": ["a", "b", "c"], "rf_overrides": NOISE_FREE})
    bodies = [("a", BodyKind.SENSOR, (0, 0, 0)), ("b", BodyKind.ROVER, (3, 0, 0)),
              ("c", BodyKind.BASE_STATION, (0, 30, 0))]
    out = run(svc, ctx, 1, bodies)[0]
    rf = load_rf("rf_table_3_1")
    (a,) = decoded(out, "net/rss/a", net.RssReport)
    assert a.neighbours == ("b", "c") and a.n_antennas == 1
    # (4.35)-(4.36) / (3.16)-(3.17), omni G = 1, no shadowing
    np.testing.assert_allclose(a.pair_rss, [rss_db(3.0, rf), rss_db(30.0, rf)], atol=1e-4)
    assert list(a.connected) == [True, False]  # -70 dBW threshold at 4.46 m
    # (3.19): aggregate = 10 log10 of the sum of linear powers
    lin = 10 ** (rss_db(3.0, rf) / 10) + 10 ** (rss_db(30.0, rf) / 10)
    assert a.aggregate == pytest.approx(10 * math.log10(lin), abs=1e-4)
    (g,) = decoded(out, net.GRAPH_KEY, net.GraphReport)
    np.testing.assert_array_equal(g.matrix, [[0, 1, 0], [1, 0, 0], [0, 0, 0]])
    assert g.n_components == 2 and g.rank == 1 and g.index == pytest.approx(0.5)  # (3.24)


def test_a_node_without_state_is_off_the_air(make):
    ctx, svc = make({"nodes": ["a", "b", "late"], "rf_overrides": NOISE_FREE})
    out = run(svc, ctx, 1, [("a", BodyKind.SENSOR, (0, 0, 0)), ("b", BodyKind.SENSOR, (1, 0, 0))])[0]
    assert decoded(out, "net/rss/late", net.RssReport) == []
    (a,) = decoded(out, "net/rss/a", net.RssReport)
    assert a.neighbours == ("b",)
    (g,) = decoded(out, net.GRAPH_KEY, net.GraphReport)
    assert g.matrix[2].sum() == 0 and g.n_components == 2


def test_connectivity_summary_counts_only_steps_with_a_measured_graph(make):
    """As on the bus: no pose at step 0, then one node's, then both, 1 m apart (linked)."""
    ctx, svc = make({"nodes": ["a", "b"], "rf_overrides": NOISE_FREE})
    a, b = ("a", BodyKind.SENSOR, (0, 0, 0)), ("b", BodyKind.SENSOR, (1, 0, 0))
    indices = []
    for k, bodies in enumerate([[], [a], [a, b], [a, b]]):
        svc.step(StepInfo(k, k * DT, DT), [state(*body, t_us=k * DT) for body in bodies])
        indices += [g.index for g in decoded(ctx.take_outbox()[2], net.GRAPH_KEY, net.GraphReport)]
        ctx.run_deferred()
    assert indices == [0.0, 0.0, 1.0, 1.0]  # every step has its graph report and CSV row
    summary = svc.finish(StepInfo(4, 4 * DT, DT), [])
    assert summary["connectivity"] == {"steps": 2, "min_index": 1.0, "mean_index": 1.0}


def test_connectivity_summary_without_a_measured_graph_is_null(make):
    ctx, svc = make({"nodes": ["a", "never"], "rf_overrides": NOISE_FREE})
    run(svc, ctx, 3, [("a", BodyKind.SENSOR, (0, 0, 0))])
    summary = svc.finish(StepInfo(3, 3 * DT, DT), [])
    assert summary["connectivity"] == {"steps": 0, "min_index": None, "mean_index": None}


@pytest.mark.parametrize("where, antenna", [((5, 0, 0), 0), ((0, 5, 0), 1), ((-5, 0, 0), 2),
                                            ((0, -5, 0), 3)])
def test_quadrotor_reports_four_antennas_and_the_one_facing_the_source(make, where, antenna):
    ctx, svc = make({"nodes": ["q", "s"], "rf_overrides": NOISE_FREE})
    out = run(svc, ctx, 1, [("q", BodyKind.QUADROTOR, (0, 0, 1)), ("s", BodyKind.SENSOR, (*where[:2], 1))])[0]
    (q,) = decoded(out, "net/rss/q", net.RssReport)
    assert q.n_antennas == 4 and q.rss_per_antenna.shape == (1, 4)
    assert q.best_antenna[0] == antenna  # selection diversity (3.21)
    assert q.aggregate_antenna == antenna  # (3.28)
    assert q.pair_rss[0] == q.rss_per_antenna[0].max()


def test_service_rss_equals_the_naive_per_pair_model(make):
    rng = np.random.default_rng(4)
    n = 5
    pos, yaw = rng.uniform(0, 8, (n, 3)), rng.uniform(-np.pi, np.pi, n)
    kinds = tuple("quad4" if i % 2 == 0 else "omni" for i in range(n))
    names = [f"n{i}" for i in range(n)]
    ctx, svc = make({"nodes": names, "rf_overrides": NOISE_FREE})
    bodies = [(names[i], BodyKind.QUADROTOR if kinds[i] == "quad4" else BodyKind.ROVER, pos[i], yaw[i])
              for i in range(n)]
    out = run(svc, ctx, 1, bodies)[0]
    expected, c = naive_rf(pos, yaw, kinds, load_rf("rf_table_3_1"), load_antenna())
    for i in range(n):
        (r,) = decoded(out, f"net/rss/{names[i]}", net.RssReport)
        others = [j for j in range(n) if j != i]
        np.testing.assert_allclose(r.rss_per_antenna, expected[i, others, : r.n_antennas], atol=2e-3)
        np.testing.assert_array_equal(r.connected, c[i, others].astype(bool))


def test_same_seed_same_bytes_other_seed_other_shadowing(make):
    bodies = [("a", BodyKind.QUADROTOR, (0, 0, 1)), ("b", BodyKind.ROVER, (3, 1, 0)),
              ("c", BodyKind.SENSOR, (1, 4, 0))]
    params = {"nodes": ["a", "b", "c"], "shadowing": "temporal", "shadowing_tau_s": 0.1}
    runs = []
    for seed in (1, 1, 2):
        ctx, svc = make(params, seed)
        runs.append(run(svc, ctx, 20, bodies))
    assert runs[0] == runs[1]
    assert runs[0] != runs[2]


def _tx(node, mid, dst, size, medium=net.Medium.RF):
    return Message(f"{node}_m", mid, f"net/tx/{node}",
                   net.PayloadTx(mid, dst, medium, bytes(16), size).encode())


def test_rf_payload_moves_at_the_link_rate(make):
    ctx, svc = make({"nodes": ["a", "b"], "rf_overrides": NOISE_FREE, "rf_rate_bps": 250e3})
    bodies = [("a", BodyKind.SENSOR, (0, 0, 0)), ("b", BodyKind.SENSOR, (2, 0, 0))]
    outs = run(svc, ctx, 60, bodies, lambda k: [_tx("a", 7, "b", 10_000)] if k == 5 else [])
    got = [(k, rx) for k, o in enumerate(outs) for rx in decoded(o, "net/rx/b", net.PayloadRx)]
    assert len(got) == 1
    k, rx = got[0]
    # 250 kbit/s x 10 ms = 312.5 bytes per step: 10 kB need ceil(32.0) = 32 steps
    assert rx.sent_t_us == 5 * DT and rx.delivered_t_us - rx.sent_t_us == 32 * DT
    assert k == 5 + 31 and rx.src == "a" and rx.hops == 1 and rx.message_id == 7
    summary = svc.finish(StepInfo(60, 60 * DT, DT), [])
    (link,) = summary["links"]
    assert (link["src"], link["dst"], link["bytes_delivered"]) == ("a", "b", 10_000)


def test_relay_carries_what_the_direct_link_cannot_and_unknown_nodes_are_rejected(make):
    ctx, svc = make({"nodes": ["a", "r", "b"], "rf_overrides": NOISE_FREE})
    bodies = [("a", BodyKind.SENSOR, (0, 0, 0)), ("r", BodyKind.SENSOR, (4, 0, 0)),
              ("b", BodyKind.SENSOR, (8, 0, 0))]
    outs = run(svc, ctx, 5, bodies, lambda k: [_tx("a", 1, "b", 100), _tx("a", 2, "zz", 100)] if k == 0 else [])
    got = [(k, rx) for k, o in enumerate(outs) for rx in decoded(o, "net/rx/b", net.PayloadRx)]
    assert [(k, rx.hops) for k, rx in got] == [(1, 2)]  # one hop per step, through r
    counts = svc.participant.counts
    assert counts["rejected"] == 1 and counts["accepted"] == 1


def test_a_malformed_payload_is_rejected_and_the_channel_goes_on(make):
    ctx, svc = make({"nodes": ["a", "b"], "rf_overrides": NOISE_FREE})
    bodies = [("a", BodyKind.SENSOR, (0, 0, 0)), ("b", BodyKind.SENSOR, (2, 0, 0))]
    broken = Message("a_m", 0, "net/tx/a", _tx("a", 1, "b", 100).payload[:5])
    outs = run(svc, ctx, 3, bodies, lambda k: [broken, _tx("a", 2, "b", 100)] if k == 0 else [])
    got = [rx.message_id for o in outs for rx in decoded(o, "net/rx/b", net.PayloadRx)]
    assert got == [2]
    counts = svc.participant.counts
    assert counts["rejected"] == 1 and counts["accepted"] == 1


def _optical_bit_rate(d, phi, psi):
    # (4.1)-(4.9) by hand with Table 4.1
    m = -math.log(2) / math.log(math.cos(math.radians(45)))
    a_eff = 1.5**2 / math.sin(math.radians(45)) ** 2 * 1e-4 * math.cos(psi)
    p_rx = 0.03 * (m + 1) / (2 * math.pi * d * d) * math.cos(phi) ** m * a_eff
    p_n = 0.058 * 100 * 0.8 * 1e-4 * 1.5**2
    return (0.6 * p_rx / -ndtri(1e-4)) ** 2 / (2 * 1.602176634e-19 * 0.6 * p_n)


def test_gimbal_pointing_sets_phi_and_the_bit_rate(make):
    params = {"nodes": ["q", "s", "far"], "optical": {"nodes": {"q": "gimbal", "s": "up", "far": "up"}}}
    ctx, svc = make(params)
    bodies = [("q", BodyKind.QUADROTOR, (0, 0, 2)), ("s", BodyKind.SENSOR, (1, 0, 0)),
              ("far", BodyKind.SENSOR, (3, 0, 0))]
    pan, tilt = pan_tilt_towards(np.array([0, 0, 2.0]), np.array([1, 0, 0.0]))
    point = lambda k: [Message("qm", 0, "mission/q/gimbal",  # noqa: E731
                               net.GimbalReport(0, float(pan), float(tilt)).encode())] if k == 1 else []
    outs = run(svc, ctx, 3, bodies, point)
    off = math.atan(0.5)  # default gimbal looks straight down; the sensor is 1 m aside, 2 m below
    (before,) = decoded(outs[0], "net/optical/q/s", net.OpticalReport)
    (after,) = decoded(outs[2], "net/optical/q/s", net.OpticalReport)
    d = math.sqrt(5)
    assert before.phi_rad == pytest.approx(off) and after.phi_rad == pytest.approx(0, abs=1e-7)
    assert before.psi_rad == pytest.approx(off) and after.psi_rad == pytest.approx(off)
    assert before.bit_rate_bps == pytest.approx(_optical_bit_rate(d, off, off), rel=1e-9)
    assert after.bit_rate_bps == pytest.approx(_optical_bit_rate(d, 0, off), rel=1e-9)
    assert after.link and after.in_cone  # h = 2 < h_C = 2.59 m, r = 1 < rho = 2 m
    (far,) = decoded(outs[2], "net/optical/q/far", net.OpticalReport)
    assert not far.in_cone  # r = 3 m > rho = 2 m (Alg. 4.3)
    # SNR at B_min = 10 Mbit/s, (4.8): SNR / SNR(BER 1e-4) = B(4.9) / B_min
    assert after.snr_db == pytest.approx(10 * math.log10(ndtri(1e-4) ** 2 * after.bit_rate_bps / 10e6))


def test_zeta_noise_moves_only_the_reported_strength_by_its_sigma(make):
    """(4.37): P_OW = 10 log10(I_s A_eff) + zeta; the bit rate (4.9) keeps the noise-free power."""
    bodies = [("q", BodyKind.QUADROTOR, (0, 0, 2)), ("s", BodyKind.SENSOR, (0.5, 0, 0))]

    def reports(sigma):
        optical = {"nodes": {"q": "down", "s": "up"}, "strength_noise_sigma_db": sigma}
        ctx, svc = make({"nodes": ["q", "s"], "optical": optical})
        return [r for out in run(svc, ctx, 400, bodies) for r in decoded(out, "net/optical/s/q", net.OpticalReport)]

    clean, noisy = reports(0.0), reports(1.5)
    assert len({r.strength_db for r in clean}) == 1  # a still pair, no noise: one value
    zeta = np.array([n.strength_db - c.strength_db for n, c in zip(noisy, clean)])
    assert abs(zeta.mean()) < 3 * 1.5 / math.sqrt(zeta.size) and 1.35 < zeta.std() < 1.65
    assert [n.bit_rate_bps for n in noisy] == [c.bit_rate_bps for c in clean]
    assert [n.power_w for n in noisy] == [c.power_w for c in clean]


def test_scripted_waypoints_interpolate_and_hold():
    from vehicles.scripted_participant import Waypoints

    path = Waypoints.from_rows([[1.0, 0, 0, 0], [3.0, 4, 2, 0]])
    p, v = path.sample(2.0)
    np.testing.assert_allclose(p, [2, 1, 0])
    np.testing.assert_allclose(v, [2, 1, 0])
    p, v = path.sample(5.0)
    np.testing.assert_allclose(p, [4, 2, 0])
    np.testing.assert_allclose(v, 0)
    with pytest.raises(ValueError, match="increasing"):
        Waypoints.from_rows([[1.0, 0, 0, 0], [1.0, 1, 0, 0]])
