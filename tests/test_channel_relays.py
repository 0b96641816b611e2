"""Channel decisions of the several-relays scenario (Sec. 3.2): pattern normalisation,
a sensor below a relay, and the vicinity (3.15) gating the edges of (3.22)."""

import math

import numpy as np
import pytest

from bridge.participant import StepInfo
from bridge.participant import in_process
from bridge.schemas import net
from bridge.schemas.state import BodyKind
from channel import service
from channel.antenna import RadioBatch, antenna_geometry, directional_gain_db
from channel.measurement import measure_rf
from channel.params import load_antenna, load_rf, pattern_directivity_db
from channel.rf import neighbours, rss_matrix
from test_channel_service import DT, decoded, state

RF31, ANT = load_rf("rf_table_3_1", shadowing_sigma_db=0.0), load_antenna()


def test_lossless_pattern_radiates_its_input_power():
    # mean of the linear gain over the sphere is 1 (0 dBi) once scaled by the directivity
    theta = np.linspace(0.0, np.pi, 40001)
    g = 10 ** (directional_gain_db(np.cos(theta), ANT) / 10)
    assert np.trapezoid(g * np.sin(theta), theta) / 2 == pytest.approx(1.0, rel=1e-4)
    assert ANT.peak_gain_dbi == pytest.approx(12.15, abs=0.01)
    # Kraus's beam-area estimate 41253 deg^2 / (45 deg)^2 = 13.1 dBi is the same order
    assert abs(pattern_directivity_db(45.0, 20.0) - 10 * math.log10(41253 / 45**2)) < 1.5
    assert load_antenna(normalisation="peak").peak_gain_dbi == 0.0


@pytest.mark.parametrize("aside_m, below_m", [(0.5, 1.0), (0.0, 1.0), (0.0, 1.4), (1.0, 1.0)])
def test_sensor_below_a_relay_keeps_its_link(aside_m, below_m):
    radios = RadioBatch.level(np.array([[0, 0, 1.5], [aside_m, 0.0, 1.5 - below_m]]), ("quad4", "omni"))
    lossless = rss_matrix(antenna_geometry(radios, ANT), RF31, ANT)[0, 1].max()
    peak_ant = load_antenna(normalisation="peak")
    peak = rss_matrix(antenna_geometry(radios, peak_ant), RF31, peak_ant)[0, 1].max()
    assert lossless >= RF31.rss_threshold_db > peak  # with G <= 1 the relay could not hear it
    assert lossless - peak == pytest.approx(ANT.peak_gain_dbi, abs=1e-4)


def test_peak_normalisation_reproduces_minus_75_dbw_below():
    peak_ant = load_antenna(normalisation="peak")
    radios = RadioBatch.level(np.array([[0, 0, 1.0], [0.5, 0.0, 0.0]]), ("quad4", "omni"))
    assert rss_matrix(antenna_geometry(radios, peak_ant), RF31, peak_ant)[0, 1].max() == pytest.approx(-74.3, abs=0.1)


def test_horizontal_vicinity_ignores_height():
    pos = np.array([[0, 0, 1.0], [0.8, 0, 0.0], [1.2, 0, 0.0]])
    np.testing.assert_array_equal(neighbours(pos, 1.0, horizontal=True)[0], [False, True, False])
    np.testing.assert_array_equal(neighbours(pos, 1.0)[0], [False, False, False])  # 3-D: 1.28 m


def test_vicinity_gates_the_edges_only_when_asked():
    # omni pair 2 m apart: RSS -61 dBW >= v, but outside a 1 m vicinity
    radios = RadioBatch.level(np.array([[0, 0, 0], [2.0, 0, 0]]), ("omni", "omni"))
    rng = np.random.default_rng(0)
    assert measure_rf(radios, RF31, ANT, rng).graph.matrix[0, 1] == 1
    gated = load_rf("rf_table_3_1", shadowing_sigma_db=0.0, vicinity_gates_links=True)
    assert measure_rf(radios, gated, ANT, rng).graph.matrix[0, 1] == 0
    # per node: the link needs each end inside the other's vicinity, so min(delta_i, delta_j)
    assert measure_rf(radios, gated, ANT, rng, vicinity_m=np.array([np.inf, 3.0])).graph.matrix[0, 1] == 1
    assert measure_rf(radios, gated, ANT, rng, vicinity_m=np.array([np.inf, 1.0])).graph.matrix[0, 1] == 0


def test_service_vicinity_per_node(tmp_path):
    params = {"nodes": ["base", "relay", "s"], "vicinity": {"base": math.inf, "relay": math.inf},
              "rf_overrides": {"shadowing_sigma_db": 0.0, "vicinity_gates_links": True,
                               "vicinity_horizontal": True}}
    svc = in_process(service, "channel", params, tmp_path, DT, 0)
    try:
        bodies = [("base", BodyKind.BASE_STATION, (0, 0, 0)), ("relay", BodyKind.QUADROTOR, (1.5, 0, 1.0)),
                  ("s", BodyKind.SENSOR, (2.3, 0, 0))]
        svc.step(StepInfo(0, 0, DT), [state(*b) for b in bodies])
        (graph,) = decoded(svc.context.take_outbox()[2], "net/graph", net.GraphReport)
        # base-relay 1.8 m: both unbounded; relay-sensor 0.8 m aside; base-sensor 2.3 m > 1 m
        assert graph.matrix[0, 1] == 1 and graph.matrix[1, 2] == 1 and graph.matrix[0, 2] == 0
        assert graph.index == 1.0
    finally:
        svc.close()
