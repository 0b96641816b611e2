"""Traffic engine: rate-limited, store-and-forward, bounded, counted."""

import json
import math

import numpy as np
import pytest

from channel.optical import bit_rate, received_power
from channel.params import load_optical
from channel.traffic import BROADCAST, TrafficEngine


def _rates(n, links, medium="optical"):
    r = np.zeros((n, n))
    for (i, j), v in links.items():
        r[i, j] = v
    return {medium: r}


def test_10_mb_over_optical_takes_the_time_its_rate_implies():
    p = load_optical("optical_table_4_1")
    # transmitter 2 m straight above the receiver, perfectly pointed: phi = psi = 0
    rate_bps = float(bit_rate(received_power(2.0, 0.0, 0.0, p), p))
    rate = {"optical": np.array([[0.0, rate_bps / 8.0], [0.0, 0.0]])}
    dt, nbytes = 0.01, 10_000_000
    eng = TrafficEngine(2)
    eng.enqueue(0, 1, nbytes, "bulk", medium="optical")
    t, got = 0.0, []
    while not got:
        got = eng.step(rate, dt)
        t += dt
        assert t < 100.0
    expected = nbytes * 8 / rate_bps
    assert abs(t - expected) <= dt + 1e-9
    assert got[0].payload == "bulk" and got[0].hops == 1
    s = eng.summary()["links"][0]
    assert s["bytes_delivered"] == nbytes and s["bytes_sent"] == pytest.approx(nbytes)


def test_small_message_arrives_at_the_next_step_not_the_same():
    eng = TrafficEngine(2)
    eng.enqueue(0, 1, 10, {"q": 1}, medium="rf")
    out = eng.step(_rates(2, {(0, 1): 1e6}, "rf"), 0.01)
    assert len(out) == 1 and out[0].delivered_step == out[0].sent_step + 1


def test_no_link_no_delivery_then_ttl_drop():
    eng = TrafficEngine(2, ttl_steps=3)
    eng.enqueue(0, 1, 10, medium="rf")
    for _ in range(5):
        assert eng.step(_rates(2, {}, "rf"), 0.01) == []
    assert eng.summary()["node_drops"] == [{"medium": "rf", "node": 0, "bytes_dropped": 10.0}]


def test_multi_hop_through_relay_one_hop_per_step():
    eng = TrafficEngine(3)
    eng.enqueue(0, 2, 100, medium="rf")
    rates = _rates(3, {(0, 1): 1e6, (1, 2): 1e6}, "rf")
    assert eng.step(rates, 0.01) == []
    out = eng.step(rates, 0.01)
    assert len(out) == 1 and out[0].hops == 2 and out[0].dst == 2


def test_route_minimises_store_and_forward_time():
    # direct 1 kB/s (0.5 s for 500 B) versus two hops at 100 kB/s (0.01 s): the relay wins
    rates = _rates(3, {(0, 2): 1e3, (0, 1): 1e5, (1, 2): 1e5}, "rf")
    eng = TrafficEngine(3)
    eng.enqueue(0, 2, 500, medium="rf")
    eng.step(rates, 0.01)
    counters = {(l["src"], l["dst"]): l for l in eng.summary()["links"]}
    assert (0, 1) in counters and (0, 2) not in counters


def test_link_capacity_is_shared_fifo():
    eng = TrafficEngine(2)
    eng.enqueue(0, 1, 600, "a", medium="rf")
    eng.enqueue(0, 1, 600, "b", medium="rf")
    rates = _rates(2, {(0, 1): 1e5}, "rf")  # 1000 bytes per 10 ms step
    first = eng.step(rates, 0.01)
    second = eng.step(rates, 0.01)
    assert [d.payload for d in first] == ["a"] and [d.payload for d in second] == ["b"]


def test_bounded_queue_drops_and_counts():
    eng = TrafficEngine(2, queue_limit_bytes=1000)
    assert eng.enqueue(0, 1, 800, medium="rf") is not None
    assert eng.enqueue(0, 1, 300, medium="rf") is None
    assert eng.summary()["node_drops"][0]["bytes_dropped"] == 300


def test_broadcast_reaches_current_neighbours_only():
    eng = TrafficEngine(4)
    eng.enqueue(0, BROADCAST, 20, "hello", medium="rf")
    out = eng.step(_rates(4, {(0, 1): 1e6, (0, 3): 1e6}, "rf"), 0.01)
    assert sorted(d.dst for d in out) == [1, 3]


def test_media_are_separate():
    eng = TrafficEngine(2)
    eng.enqueue(0, 1, 10, medium="optical")
    assert eng.step(_rates(2, {(0, 1): 1e6}, "rf"), 0.01) == []
    assert len(eng.step(_rates(2, {(0, 1): 1e6}, "optical"), 0.01)) == 1


def test_unreliable_loss_rate_follows_the_probability_and_is_seeded():
    def run(seed):
        eng = TrafficEngine(2)
        for i in range(2000):
            eng.enqueue(0, 1, 10, i, medium="rf", reliable=False)
        rates = _rates(2, {(0, 1): 1e9}, "rf")
        loss = {"rf": np.array([[0.0, 0.3], [0.0, 0.0]])}
        out = eng.step(rates, 0.01, loss, np.random.default_rng(seed))
        return {d.payload for d in out}, eng.summary()
    delivered, summary = run(1)
    n = len(delivered)
    assert abs(n / 2000 - 0.7) < 4 * math.sqrt(0.21 / 2000)
    assert summary["links"][0]["bytes_dropped"] == (2000 - n) * 10
    assert run(2)[0] != delivered  # the losses are drawn from the generator passed in
    json.dumps(summary)
