"""Lift mission in process: LiftClient + VehicleEndpoint + quadrotor/load physics, one step latency."""

from __future__ import annotations

import numpy as np
import pytest

from mission.lift.harness import HarnessSetup, run_closed_loop
from mission.lift.metrics import lift_series, summarize
from mission.lift.params import load_params

pytestmark = pytest.mark.slow

P = load_params()


class IdealSetup(HarnessSetup):
    """The harness rig on the ``ideal`` profile: the bundled ``lift`` flies ``lab`` now, whose
    thrust-map gain error biases the estimate by the same few percent (the estimator reads the
    commanded thrust), which is not what these closed-form bounds test."""

    def overrides(self, experiment: str) -> list[str]:
        return super().overrides(experiment) + ['quad1.realism="ideal"']


@pytest.fixture(scope="module")
def exp1():
    rows, client = run_closed_loop("exp1", IdealSetup(duration_s=19.0))
    e = P.experiments["exp1"]
    return summarize(lift_series(rows), e.r_l0, e.height), client


def test_experiment_1_in_process(exp1):
    s, client = exp1
    assert client.armed_ack and client.offboard_ack and client.imu_missing == 0
    assert 3.0 < s["pull_after_start_s"] < s["raise_after_start_s"] < 7.0
    assert max(s["max_quad_pos_error_m"][:2]) < 0.05 and s["max_quad_pos_error_m"][2] < 0.03  # Fig. 2.15(a)
    assert np.all(np.abs(s["final_load_error_m"]) < [0.1, 0.1, 0.05])
    assert s["lifted"]


def test_estimator_tracks_system_mass_without_being_used(exp1):
    # Frozen in Pull (docs/lift.md): the estimate does not run away while the ground holds the load.
    s, _ = exp1
    assert s["estimated_mass_kg"] == pytest.approx(P.quad_mass + P.load_mass, rel=0.02)
