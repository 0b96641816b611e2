"""The Fig. 5.4 sweep's means: infeasible trials have no coalition weight and stay out of w's mean."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from mission.coalition import sweep
from mission.coalition.model import Problem, surplus


def _row(value, feasible, c=0, w=None, H=0.0):
    return {"value": value, "trial": 0, "feasible": int(feasible), "c": c, "w": w, "H": H,
            "c_opt": c, "w_opt": w, "H_opt": H, "opt_proven": 1, "w_fleet": None if w is None else 10 * w,
            "redrawn": 0}


def test_the_empty_coalition_would_weigh_minus_m_not_zero():
    # why an infeasible trial cannot count w = 0: Sec. 5.4's w on C = {} is -M
    problem = Problem([10.0, 20.0, 5.0, 7.0, 9.0], np.ones((3, 5)))
    assert surplus(problem, []) == -5.0


def test_w_is_averaged_over_the_feasible_trials_and_c_h_over_every_trial():
    rows = [_row(0.8, True, c=4, w=2.0, H=6.0), _row(0.8, True, c=6, w=4.0, H=10.0), _row(0.8, False),
            _row(0.8, False), _row(0.9, False), _row(0.9, False)]
    sparse, empty = sweep.means(rows)
    assert sparse["feasible"] == 2 and sparse["feasible_fraction"] == 0.5
    assert sparse["w_mean_feasible"] == 3.0  # (2 + 4) / 2; counting the infeasible as 0 would give 1.5
    assert sparse["w_fleet_mean_feasible"] == 30.0
    assert sparse["c_mean"] == 2.5 and sparse["c_mean_feasible"] == 5.0  # the text's c_mean counts |{}| = 0
    assert sparse["H_mean"] == 4.0 and sparse["H_mean_feasible"] == 8.0  # (5.21) with n = 0 is 0
    assert empty["feasible_fraction"] == 0.0 and empty["c_mean"] == 0.0
    assert np.isnan(empty["w_mean_feasible"]) and np.isnan(empty["c_mean_feasible"])


def test_the_sweep_csvs_carry_the_feasible_fraction_and_leave_an_infeasible_w_empty(tmp_path):
    experiment = sweep.Experiment("epsilon", (0.8, 0.9), trials=6)
    rows = sweep.run(experiment, seed=0)
    assert {r["feasible"] for r in rows} == {0, 1}  # seed 0 has both kinds at these points
    sweep.write_csv(tmp_path / "trials.csv", sweep.TRIAL_FIELDS, rows)
    sweep.write_csv(tmp_path / "means.csv", sweep.MEAN_FIELDS, sweep.means(rows))
    trials = list(csv.DictReader(open(tmp_path / "trials.csv")))
    for t in trials:
        if t["feasible"] == "0":
            assert t["w"] == t["w_opt"] == t["w_fleet"] == "" and t["c"] == "0"
        else:  # the whole fleet holds every member's resources: the most surplus of any coalition
            assert float(t["c"]) >= 2 and float(t["w_opt"]) <= float(t["w_fleet"]) >= float(t["w"])
    for point in csv.DictReader(open(tmp_path / "means.csv")):
        mine = [t for t in trials if t["value"] == point["value"]]
        feasible = [float(t["w"]) for t in mine if t["feasible"] == "1"]
        assert float(point["feasible_fraction"]) == pytest.approx(len(feasible) / len(mine))
        if feasible:
            assert float(point["w_mean_feasible"]) == pytest.approx(np.mean(feasible))
        else:
            assert point["w_mean_feasible"] == "" and point["c_mean"] == "0"


def test_the_as_run_reading_is_the_generator_and_the_printed_one_its_mirror():
    from mission.coalition.readings import READINGS, feasible_fraction, text_outcome_probability

    rng = np.random.default_rng(3)
    as_run, as_printed = (READINGS[k] for k in ("as run: P(0) = eps, integers 1..w_j", "as printed: P(0) = 1 - eps"))
    vectorised = feasible_fraction(rng, 0.8, 4000, *as_run)
    (_, generator), = sweep.feasibility([0.8], draws=300, seed=3)
    assert abs(vectorised - generator) < 0.12  # 4 standard errors of the 300 generator draws
    assert 0.3 < vectorised < 0.55  # the reading decides: as printed, 0.8 is the dense end
    assert feasible_fraction(rng, 0.2, 4000, *as_printed) == pytest.approx(vectorised, abs=0.05)
    assert text_outcome_probability({0.8: 1.0, 0.85: 0.0, 0.9: 0.0}) == 1.0
    assert text_outcome_probability({0.8: 0.43, 0.85: 0.16, 0.9: 0.02}) == pytest.approx(0.143, abs=0.002)
