"""net/... schemas: encode/decode round trips (hypothesis), batch encoding, bad input."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bridge.schemas import net
from bridge.schemas.clock import SchemaError

names = st.text(st.characters(whitelist_categories=("L", "N"), max_codepoint=0x2FF),
                min_size=1, max_size=12)
f32 = st.floats(width=32, allow_nan=False)
f64 = st.floats(allow_nan=False)
u64 = st.integers(0, 2**64 - 1)


@st.composite
def rss_reports(draw):
    m = draw(st.integers(0, 6))
    a = draw(st.sampled_from([1, 4]))
    neighbours = tuple(draw(st.lists(names, min_size=m, max_size=m, unique=True)))
    arr = lambda shape: np.array(draw(st.lists(f32, min_size=int(np.prod(shape)),  # noqa: E731
                                               max_size=int(np.prod(shape)))), np.float32).reshape(shape)
    return net.RssReport(
        draw(u64), draw(names), neighbours, arr((m, a)), arr((m,)),
        np.array(draw(st.lists(st.integers(0, a - 1), min_size=m, max_size=m)), np.uint8),
        np.array(draw(st.lists(st.booleans(), min_size=m, max_size=m)), bool),
        arr((a,)), float(draw(f32)), draw(st.integers(0, a - 1)))


@given(rss_reports())
def test_rss_report_round_trip(report):
    back = net.RssReport.decode(report.encode())
    assert back.neighbours == report.neighbours and back.node == report.node
    assert back.t_us == report.t_us and back.n_antennas == report.aggregate_per_antenna.shape[0]
    np.testing.assert_array_equal(back.rss_per_antenna, report.rss_per_antenna)
    np.testing.assert_array_equal(back.pair_rss, report.pair_rss)
    np.testing.assert_array_equal(back.best_antenna, report.best_antenna)
    np.testing.assert_array_equal(back.connected, report.connected)
    assert back.aggregate == report.aggregate and back == report


@given(st.builds(net.OpticalReport, u64, names, names, f64, f64, f64, f64, f64, f64, f64,
                 st.booleans(), st.booleans()))
def test_optical_report_round_trip(report):
    assert net.OpticalReport.decode(report.encode()) == report


@st.composite
def graphs(draw):
    n = draw(st.integers(0, 8))
    nodes = tuple(draw(st.lists(names, min_size=n, max_size=n, unique=True)))
    upper = np.triu(np.array(draw(st.lists(st.booleans(), min_size=n * n, max_size=n * n)),
                             bool).reshape(n, n), 1)
    c = (upper | upper.T).astype(np.uint8)
    labels = np.array(draw(st.lists(st.integers(0, 65535), min_size=n, max_size=n)), np.uint16)
    return net.GraphReport(draw(u64), nodes, c, draw(st.integers(0, 2**32 - 1)), draw(f64),
                           labels, draw(st.integers(0, 65535)))


@given(graphs())
def test_graph_report_round_trip_and_laplacian(report):
    back = net.GraphReport.decode(report.encode())
    assert back == report and back.nodes == report.nodes
    np.testing.assert_array_equal(back.matrix, report.matrix)
    lap = back.laplacian
    # (3.23): rows sum to zero, degrees on the diagonal
    np.testing.assert_array_equal(lap.sum(axis=1), np.zeros(len(report.nodes)))
    np.testing.assert_array_equal(np.diag(lap), report.matrix.sum(axis=1))


@given(st.builds(net.PayloadTx, u64, st.one_of(names, st.just(net.BROADCAST)),
                 st.sampled_from(net.Medium), st.binary(max_size=300), st.just(0), st.booleans()))
def test_payload_tx_round_trip(tx):
    assert net.PayloadTx.decode(tx.encode()) == tx


@given(st.builds(net.PayloadRx, u64, names, names, st.sampled_from(net.Medium),
                 st.integers(0, 255), u64, u64, u64, st.binary(max_size=300)))
def test_payload_rx_round_trip(rx):
    assert net.PayloadRx.decode(rx.encode()) == rx


@given(st.builds(net.GimbalReport, u64, f64, f64, st.sampled_from(net.GimbalFrame)))
def test_gimbal_round_trip(report):
    assert net.GimbalReport.decode(report.encode()) == report


def test_bulk_size_must_cover_the_payload():
    tx = net.PayloadTx(1, "b", net.Medium.OPTICAL, b"x" * 16, 10_000_000)
    assert net.PayloadTx.decode(tx.encode()).link_bytes == 10_000_000
    with pytest.raises(ValueError):
        net.PayloadTx(1, "b", net.Medium.RF, b"x" * 16, 8).encode()


@settings(max_examples=30)
@given(st.integers(2, 7), st.integers(0, 2**31), st.booleans())
def test_batch_encoding_equals_one_report_per_node(n, seed, only_heard):
    """Every active node's table, or (the cutoff) only the neighbours it hears."""
    rng = np.random.default_rng(seed)
    names_ = tuple(f"node{i}" for i in range(n))
    active = np.flatnonzero(rng.random(n) < 0.8)
    antennas = rng.choice([1, 4], n)
    per_antenna = rng.normal(-60, 10, (n, n, 4)).astype(np.float32)
    pair = per_antenna.max(axis=2)
    best = per_antenna.argmax(axis=2)
    conn = (rng.random((n, n)) < 0.5).astype(np.int8)
    agg_k = rng.normal(-55, 5, (n, 4))
    agg = agg_k.max(axis=1)
    heard = rng.random((n, n)) < 0.5 if only_heard else None
    batch = net.encode_rss_batch(7, names_, active, antennas, per_antenna, pair, best, conn, agg_k, agg,
                                 heard)
    assert len(batch) == len(active)
    for payload, i in zip(batch, active):
        nb = [j for j in active if j != i and (heard is None or heard[i, j])]
        a = antennas[i]
        one = net.RssReport(7, names_[i], tuple(names_[j] for j in nb), per_antenna[i, nb, :a],
                            pair[i, nb], best[i, nb].astype(np.uint8), conn[i, nb].astype(bool),
                            agg_k[i, :a].astype(np.float32), float(agg[i]),
                            int(np.argmax(agg_k[i, :a])))
        assert payload == one.encode()


@pytest.mark.parametrize("cls", [net.RssReport, net.OpticalReport, net.GraphReport, net.PayloadTx,
                                 net.PayloadRx, net.GimbalReport])
def test_wrong_version_tag_or_truncation_is_a_schema_error(cls):
    good = {
        net.RssReport: net.RssReport(1, "a", ("b",), np.zeros((1, 1), np.float32), np.zeros(1, np.float32),
                                     np.zeros(1, np.uint8), np.ones(1, bool), np.zeros(1, np.float32), 0.0, 0),
        net.OpticalReport: net.OpticalReport(1, "a", "b", 1, 0, 0, 1e-6, -60, 20, 1e7, True, True),
        net.GraphReport: net.GraphReport(1, ("a", "b"), np.array([[0, 1], [1, 0]], np.uint8), 1, 1.0,
                                         np.zeros(2, np.uint16), 1),
        net.PayloadTx: net.PayloadTx(1, "b", net.Medium.RF, b""),
        net.PayloadRx: net.PayloadRx(1, "a", "b", net.Medium.RF, 1, 0, 0, 0, b""),
        net.GimbalReport: net.GimbalReport(1, 0.0, 1.0),
    }[cls].encode()
    with pytest.raises(SchemaError, match="version"):
        cls.decode(bytes([net.VERSION + 1]) + good[1:])
    other = net.GimbalReport(1, 0.0, 0.0).encode() if cls is not net.GimbalReport else good[:1] + b"\x01" + good[2:]
    with pytest.raises(SchemaError):
        cls.decode(other)
    if cls not in (net.PayloadTx, net.PayloadRx):  # their payload runs to the end
        with pytest.raises(SchemaError):
            cls.decode(good[:-1])
        with pytest.raises(SchemaError):
            cls.decode(good + b"\x00")
