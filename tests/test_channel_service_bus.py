"""Channel service on the real bus: drive apart, relay, 10 MB optical bulk, seeds.

Real multi-process scenarios through the CLI (``mission/scenarios/channel-*.toml``):
scripted bodies move, ``channel.probe`` missions send and receive through the channel
service, and the tests judge what the missions saw against the closed-form link model.
"""

import csv
import math

import numpy as np
import pytest
from scipy.optimize import brentq
from scipy.special import ndtri

from channel.params import load_rf
from channel.rf import rss_db
from conftest import read_summary, run_cli

pytestmark = [pytest.mark.slow, pytest.mark.usefixtures("no_leftover_processes")]

DT = 0.01
SIGMA = 0.25  # Table 3.1 shadowing, dB
RF = load_rf("rf_table_3_1")
D_V = brentq(lambda d: float(rss_db(d, RF)) - RF.rss_threshold_db, 1.0, 10.0)  # 4.456 m
# distances where the mean RSS is 5 sigma above / below v (25 dB per decade)
D_SURE = D_V * 10 ** (-5 * SIGMA / 25.0)
D_NEVER = D_V * 10 ** (5 * SIGMA / 25.0)


def separation(t_s):  # b drives from 1 m to 8 m at 1 m/s (channel-apart.toml)
    return 1.0 + min(max(t_s, 0.0), 7.0)


def rows(path):
    with path.open() as f:
        return list(csv.DictReader(f))


def _us(seconds: str) -> int:
    """A CSV time (s sim time, written from integer µs) back to its integer µs."""
    return round(float(seconds) * 1e6)


def _run(tmp_path, scenario, *extra):
    out = tmp_path / scenario
    result = run_cli("run", scenario, "--out", str(out), "--no-progress", *extra)
    assert result.returncode == 0, result.stderr
    (out / "stdout.txt").write_text(result.stdout)
    return out


def test_payloads_stop_when_rss_falls_below_threshold_and_a_relay_restores_them(tmp_path):
    assert D_V == pytest.approx(4.456, abs=1e-3)
    out = _run(tmp_path, "channel-apart")
    rx = rows(out / "b_probe_rx.csv")
    rss = {_us(r["measured_t_s"]): r for r in rows(out / "b_probe_rss.csv")}
    assert rx and all(r["intact"] == "1" and r["hops"] == "1" for r in rx)
    # the RSS the mission read is the model's: mean (4.35)-(4.36) plus sigma = 0.25 dB shadowing
    t = np.array(sorted(rss)) * 1e-6
    resid = np.array([float(rss[k]["pair_rss_dbw"]) for k in sorted(rss)]) - rss_db(
        np.vectorize(separation)(t), RF)
    assert abs(resid.mean()) < 0.05 and 0.2 < resid.std() < 0.3 and np.abs(resid).max() < 5 * SIGMA
    # every payload crossed the link in a step whose reported RSS was at or above v
    for r in rx:
        used = _us(r["delivered_t_s"]) - round(DT * 1e6)
        assert float(rss[used]["pair_rss_dbw"]) >= RF.rss_threshold_db and rss[used]["connected"] == "1"
    delivered = {int(r["message_id"]) for r in rx}
    # a message published in step k is taken at t_{k+1}; b's separation then:
    sent_sep = {k: separation((k + 1) * DT) for k in range(800)}
    assert all(k in delivered for k, d in sent_sep.items() if d < D_SURE)
    assert not any(sent_sep[k] > D_NEVER for k in delivered)
    last = max(_us(r["delivered_t_s"]) for r in rx) * 1e-6
    assert D_SURE < separation(last) < D_NEVER
    summary = read_summary(out)["participants"]["channel"]
    (link,) = [row for row in summary["links"] if row["src"] == "a"]
    assert link["bytes_delivered"] == 100 * len(rx)

    out = _run(tmp_path, "channel-relay")
    rx = rows(out / "b_probe_rx.csv")
    sent = read_summary(out)["participants"]["a_probe"]["sent"]
    assert sent == 800 and len(rx) >= sent - 2  # only the last two are still in flight
    assert all(r["intact"] == "1" for r in rx)
    late = [r for r in rx if separation(_us(r["sent_t_s"]) * 1e-6) > D_NEVER]
    assert len(late) > 250 and all(r["hops"] == "2" for r in late)  # through the relay
    early = [r for r in rx if separation(_us(r["sent_t_s"]) * 1e-6) < D_SURE]
    assert early and all(r["hops"] == "1" for r in early)  # direct while in range
    links = {(row["src"], row["dst"]): row for row in read_summary(out)["participants"]["channel"]["links"]}
    assert links[("relay", "b")]["bytes_delivered"] == 100 * sum(r["hops"] == "2" for r in rx)
    # what a user sees: the result line, and the receiving probe's figure (the sender has none)
    probes = read_summary(out)["participants"]
    assert probes["b_probe"]["received"] == len(rx)
    assert (out / "stdout.txt").read_text().rstrip().endswith(f": b received {len(rx)} payloads ({len(rx)} intact)")
    assert probes["b_probe"]["plots"] == ["b_probe_link.png"]
    assert (out / "b_probe_link.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "plots" not in probes["a_probe"] and not (out / "a_probe_link.png").exists()


def _table_4_1_bit_rate(d):
    # (4.1)-(4.9) by hand, Table 4.1, phi = psi = 0 (down-looking over up-looking)
    p_rx = 0.03 * 3 / (2 * math.pi * d * d) * (1.5**2 / 0.5 * 1e-4)  # m = 2, g = n^2 / sin^2 45
    p_n = 0.058 * 100 * 0.8 * 1e-4 * 1.5**2
    return (0.6 * p_rx / -ndtri(1e-4)) ** 2 / (2 * 1.602176634e-19 * 0.6 * p_n)


def test_10_mb_over_optical_takes_the_time_its_rate_implies(tmp_path):
    out = _run(tmp_path, "channel-bulk")
    (rx,) = rows(out / "quad_probe_rx.csv")
    assert rx["intact"] == "1" and rx["medium"] == "optical" and int(rx["size_bytes"]) == 10_000_000
    rate = _table_4_1_bit_rate(2.0)  # 336.7 Mbit/s at 2 m
    expected = 8 * 10_000_000 / rate  # 0.238 s
    took = (_us(rx["delivered_t_s"]) - _us(rx["sent_t_s"])) * 1e-6
    assert abs(took - expected) <= DT
    assert took == pytest.approx(math.ceil(expected / DT) * DT)
    # the mission got it the step after the channel delivered it
    assert _us(rx["t_s"]) == _us(rx["delivered_t_s"])


def test_same_seed_same_outputs_other_seed_other_rss(tmp_path):
    def outputs(folder):
        names = ("b_probe_rss.csv", "b_probe_rx.csv", "channel_graph.csv")
        return {n: (folder / n).read_bytes() for n in names}

    first = outputs(_run(tmp_path / "1", "channel-apart", "--duration", "1.5"))
    again = outputs(_run(tmp_path / "2", "channel-apart", "--duration", "1.5"))
    other = outputs(_run(tmp_path / "3", "channel-apart", "--duration", "1.5", "--seed", "9"))
    assert first == again
    assert first["b_probe_rss.csv"] != other["b_probe_rss.csv"]
