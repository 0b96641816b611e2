"""``skyground coalition solve / sweep-*`` and ``skyground bench coalition`` through the real CLI
(the bad-input cases but one through its main() in this process)."""

from __future__ import annotations

import csv
import json

import pytest

from conftest import run_cli

HAND = """
[task]
name = "hand"
requires = { lift = 4, radio = 3 }

[agents]
a1 = { lift = 3 }
a2 = { radio = 2.5 }
a3 = { lift = 1, radio = 1 }
a4 = { lift = 2, radio = 1.5 }
"""


def _write(tmp_path, text, name="fleet.toml"):
    path = tmp_path / name
    path.write_text(text)
    return str(path)


def test_solve_prints_the_coalition_table(tmp_path):
    result = run_cli("coalition", "solve", _write(tmp_path, HAND))
    assert result.returncode == 0, result.stderr
    out = result.stdout
    assert "task 'hand': coalition of 3 of 4 agents (Algorithm 5.2)" in out
    heuristic_part = out.split("optimum")[0]
    assert [line.split()[0] for line in heuristic_part.splitlines()[2:5]] == ["a1", "a2", "a4"]
    assert "surplus w = 0.583333" in out and "heterogeneity H (5.21, ln)" in out
    assert "optimality gap of Algorithm 5.2: 0 agent(s)" in out


def test_solve_json_gives_both_coalitions(tmp_path):
    result = run_cli("coalition", "solve", _write(tmp_path, HAND), "--json")
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout)
    assert report["heuristic"]["members"] == ["a1", "a2", "a4"]
    assert report["heuristic"]["capability_vector"] == {"lift": 5.0, "radio": 4.0}
    assert report["optimum"]["members"] == ["a1", "a2", "a3"] and report["optimum"]["proven"]
    assert report["optimum"]["surplus"] == pytest.approx(0.5 / 3)
    assert report["gap_agents"] == 0


@pytest.mark.parametrize("text, words", [
    (HAND.replace("a3 = { lift = 1, radio = 1 }", "a3 = { lift = 1 }").replace("radio = 2.5", "radio = 1"),
     "infeasible task: no coalition can cover resource 'radio'"),
    (HAND.replace("a1 = { lift = 3 }", "a1 = { lift = 5 }"), "exceeds the requirement 4, breaks (5.9)"),
    (HAND.replace("a1 = { lift = 3 }", "a1 = { lift = 4, radio = 3 }"), "covers every requirement alone, breaks (5.10)"),
    (HAND.replace("a1 = { lift = 3 }", "a1 = { lift = -1 }"), "< 0 breaks (5.9)"),
    (HAND.replace("a1 = { lift = 3 }", "a1 = { lfit = 3 }"), "agents.a1.lfit: not a resource of the task"),
    (HAND.replace("a1 = { lift = 3 }", 'a1 = { lift = "x" }'), "agents.a1.lift: expected a finite number"),
    (HAND.replace("requires = {", "requires = ["), "not valid TOML"),
])
def test_bad_or_infeasible_input_is_one_line_and_exit_2(tmp_path, text, words, request):
    # the first case through the real command, the others through main() in this process
    real = "infeasible task" in words
    cli = run_cli if real else request.getfixturevalue("cli_here")
    result = cli("coalition", "solve", _write(tmp_path, text))
    assert result.returncode == 2
    assert result.stdout == ""
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and words in lines[0] and lines[0].startswith("skyground coalition: "), result.stderr


def test_missing_file_is_exit_2(tmp_path):
    result = run_cli("coalition", "solve", str(tmp_path / "nope.toml"))
    assert result.returncode == 2 and "no such file" in result.stderr and "Traceback" not in result.stderr


@pytest.mark.slow
def test_a_small_sweep_writes_csv_and_png_and_repeats_its_bytes(tmp_path):
    outs = []
    for k in range(2):
        out = tmp_path / f"run{k}"
        result = run_cli("coalition", "sweep-epsilon", "--start", "0.5", "--stop", "0.9", "--step", "0.4",
                         "--trials", "3", "--seed", "4", "--out", str(out))
        assert result.returncode == 0, result.stderr
        outs.append(out)
    names = ["sweep_epsilon.csv", "sweep_epsilon_trials.csv", "sweep_epsilon.png"]
    for name in names:
        assert (outs[0] / name).read_bytes() == (outs[1] / name).read_bytes(), name
    rows = list(csv.DictReader(open(outs[0] / "sweep_epsilon.csv")))
    assert [r["value"] for r in rows] == ["0.5", "0.9"]
    assert all(float(r["c_opt_mean"]) <= float(r["c_mean"]) for r in rows)
    assert (outs[0] / "sweep_epsilon.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    trials = list(csv.DictReader(open(outs[0] / "sweep_epsilon_trials.csv")))
    assert len(trials) == 6


@pytest.mark.slow
def test_sweep_diameter_runs_and_refuses_bad_options(tmp_path):
    result = run_cli("coalition", "sweep-diameter", "--start", "5", "--stop", "150", "--step", "145",
                     "--trials", "2", "--out", str(tmp_path))
    assert result.returncode == 0, result.stderr
    rows = list(csv.DictReader(open(tmp_path / "sweep_diameter.csv")))
    assert [r["value"] for r in rows] == ["5", "150"]
    bad = run_cli("coalition", "sweep-diameter", "--trials", "0", "--out", str(tmp_path))
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1


@pytest.mark.bench
def test_bench_coalition_reports_heuristic_and_milp():
    result = run_cli("bench", "coalition", "--json", "--agents", "60", "--resources", "6", "--time-limit", "5",
                     "--repeats", "2")
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout)
    assert report["heuristic"]["cardinality"] >= report["milp"]["cardinality"] >= report["milp"]["cardinality_lower_bound"]
    assert report["gap_agents"] == report["heuristic"]["cardinality"] - report["milp"]["cardinality"]


def test_feasibility_falls_with_epsilon():
    result = run_cli("coalition", "feasibility", "--draws", "40", "--seed", "1")
    assert result.returncode == 0, result.stderr
    lines = result.stdout.splitlines()
    assert len(lines) == 17 and lines[0].startswith("epsilon 0.10: a coalition exists in 100.0% of 40")
    fractions = [float(line.split(" in ")[1].split("%")[0]) for line in lines]
    assert fractions[-1] < 20.0 < 99.0 < fractions[0]


def test_the_sweep_progress_bar_counts_trials_on_stderr(capsys):
    from mission.coalition import sweep

    experiment = sweep.Experiment("epsilon", (0.3, 0.6), trials=2)
    rows = sweep.run(experiment, seed=0, progress=True)
    err = capsys.readouterr().err
    assert len(rows) == 4
    assert "sweep-epsilon [" in err and "4/4 trials" in err and err.endswith("\n")
    sweep.run(experiment, seed=0, progress=False)
    assert capsys.readouterr().err == ""
