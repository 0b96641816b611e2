"""``skyground trials``: parallel seeds, aggregate, failures by seed, shards, resume, Ctrl-C."""

import csv
import json
import os
import shutil
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from bridge.trials import TrialsError, parse_seeds, parse_shard, shard_seeds
from conftest import REPO, read_summary, run_cli

# A participant whose run fails for the seeds listed in FLAKY_FAIL_SEEDS, counts its runs
# in FLAKY_COUNTER and writes a seeded time series.
FLAKY = '''
import os

from bridge.timeseries import TimeSeriesWriter


class Flaky:
    publishes = ()
    subscribes = ()

    def __init__(self, context):
        self.context = context
        self.fail = str(context.seed) in os.environ.get("FLAKY_FAIL_SEEDS", "").split(",")
        with open(os.environ["FLAKY_COUNTER"], "a") as f:
            f.write(f"{context.seed}\\n")
        self.rng = context.rng("x")
        self.csv = TimeSeriesWriter(context.out_dir / f"{context.name}.csv", ["t_s", "x_m", "step"])

    def step(self, info, inbox):
        if self.fail and info.step == 3:
            raise RuntimeError(f"seed {self.context.seed} fails on purpose")
        self.csv.write([info.t_us * 1e-6, float(self.rng.normal()), info.step])

    def finish(self, info, inbox):
        return {"value": float(self.rng.normal()), "ok": True, "vec": [self.context.seed, 0.5]}

    def close(self):
        self.csv.close()


def create(context):
    return Flaky(context)
'''

SCENARIO = """
seed = 0
step_s = 0.01
duration_s = 0.1
[[participants]]
name = "flaky"
module = "flaky"
"""


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    """Seeds 0-3 of the flaky scenario in process, seed 2 failing; unsharded and in two shards."""
    root = tmp_path_factory.mktemp("trials")
    (root / "flaky.py").write_text(FLAKY)
    (root / "flaky.toml").write_text(SCENARIO)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, (str(root), os.environ.get("PYTHONPATH")))),
           "FLAKY_FAIL_SEEDS": "2", "FLAKY_COUNTER": str(root / "count")}
    args = ["trials", str(root / "flaky.toml"), "--seeds", "0-3", "--in-process", "--jobs", "2"]
    results = {"all": run_cli(*args, "--out", str(root / "all"), env=env, timeout=120)}
    for k in (1, 2):
        results[k] = run_cli(*args, "--shard", f"{k}/2", "--out", str(root / f"s{k}"), env=env, timeout=120)
    results["merge"] = run_cli("trials", "merge", str(root / "s1"), str(root / "s2"), "--out", str(root / "merged"),
                               env=env, timeout=60)
    return root, env, results


def test_seed_and_shard_syntax():
    assert parse_seeds("0-4,10,3") == [0, 1, 2, 3, 4, 10]
    assert parse_seeds("7") == [7]
    seeds = parse_seeds("0-19")
    shards = [shard_seeds(seeds, (k, 3)) for k in (1, 2, 3)]
    assert sorted(sum(shards, [])) == seeds and shards[0][:3] == [0, 3, 6]
    for bad in ("", "a-b", "5-1", "-3", "1,,2"):
        with pytest.raises(TrialsError):
            parse_seeds(bad)
    for bad in ("0/2", "3/2", "1", "x/y", "1/0"):
        with pytest.raises(TrialsError):
            parse_shard(bad)


@pytest.mark.parametrize("option", [("--seeds", "5-1"), ("--seeds", "0-3", "--shard", "3/2"),
                                    ("--seeds", "0-3", "--set", "seed=4"), ("--seeds", "0-3", "--set", "alpha.bursty=2")])
def test_bad_input_is_one_line_and_exit_2_before_anything_runs(tmp_path, option):
    out = tmp_path / "out"
    result = run_cli("trials", "pingpong", *option, "--out", str(out), timeout=60)
    assert result.returncode == 2
    assert len(result.stderr.strip().splitlines()) == 1, result.stderr
    assert not out.exists()


@pytest.mark.slow
def test_a_failing_seed_is_reported_and_the_others_finish(sweep):
    root, _env, results = sweep
    result = results["all"]
    assert result.returncode == 1, result.stderr
    assert "seed 2 failed" in result.stderr and "fails on purpose" in result.stderr
    aggregate = json.loads((root / "all" / "aggregate.json").read_text())
    assert aggregate["seeds"] == [0, 1, 3]
    assert [f["seed"] for f in aggregate["failed"]] == [2]
    assert "fails on purpose" in aggregate["failed"][0]["error"]
    assert (root / "all" / "seed-2" / "trial.log").exists()
    for seed in (0, 1, 3):
        assert read_summary(root / "all" / f"seed-{seed}")["completed"]


@pytest.mark.slow
def test_aggregate_statistics_match_the_seeds(sweep):
    root, _env, _results = sweep
    aggregate = json.loads((root / "all" / "aggregate.json").read_text())
    metrics = aggregate["metrics"]
    values = [read_summary(root / "all" / f"seed-{s}")["participants"]["flaky"]["value"] for s in (0, 1, 3)]
    row = metrics["participants.flaky.value"]
    assert row["values"] == values and row["n"] == 3
    assert row["mean"] == pytest.approx(np.mean(values))
    assert row["std"] == pytest.approx(np.std(values, ddof=1))
    assert (row["min"], row["max"]) == (min(values), max(values))
    assert len(set(values)) == 3  # the seeds drew different numbers
    assert metrics["participants.flaky.vec[0]"]["values"] == [0, 1, 3]
    assert metrics["participants.flaky.ok"]["mean"] == 1.0
    assert not any(k.startswith(("cpu", "participants.flaky.module")) for k in metrics)
    with open(root / "all" / "aggregate.csv") as f:
        rows = {r["metric"]: r for r in csv.DictReader(f)}
    assert float(rows["participants.flaky.value"]["seed_3"]) == values[2]
    # time series: mean and std per t_s bin over the completed seeds
    series = np.genfromtxt(root / "all" / "timeseries" / "flaky.csv", delimiter=",", names=True)
    runs = [np.genfromtxt(root / "all" / f"seed-{s}" / "flaky.csv", delimiter=",", names=True) for s in (0, 1, 3)]
    x = np.array([r["x_m"] for r in runs])
    assert np.array_equal(series["t_s"], runs[0]["t_s"]) and set(series["n"]) == {3}
    assert np.allclose(series["x_m_mean"], x.mean(axis=0))
    assert np.allclose(series["x_m_std"], x.std(axis=0, ddof=1))
    assert (root / "all" / "distributions.png").stat().st_size > 1000


@pytest.mark.slow
def test_shards_merged_give_the_same_aggregate_bytes(sweep):
    root, _env, results = sweep
    assert results[1].returncode == 1 and results[2].returncode == 0  # seed 2 is in shard 1/2
    assert results["merge"].returncode == 1, results["merge"].stderr
    assert sorted(p.name for p in (root / "s1").glob("seed-*")) == ["seed-0", "seed-2"]
    for name in ("aggregate.json", "aggregate.csv", "distributions.png", "timeseries/flaky.csv"):
        assert (root / "merged" / name).read_bytes() == (root / "all" / name).read_bytes(), name
    assert (root / "s1" / "aggregate.json").read_bytes() != (root / "all" / "aggregate.json").read_bytes()


@pytest.mark.slow
def test_a_merged_folder_is_a_complete_sweep_folder(sweep, tmp_path):
    root, env, _results = sweep
    merged = tmp_path / "merged"
    shutil.copytree(root / "merged", merged)  # the module's merged folder stays as it is
    assert (merged / "sweep.json").read_bytes() == (root / "all" / "sweep.json").read_bytes()
    assert sorted(p.name for p in merged.glob("seed-*")) == ["seed-0", "seed-1", "seed-2", "seed-3"]
    for seed in (0, 1, 3):
        assert read_summary(merged / f"seed-{seed}")["completed"]
        run = f"seed-{seed}/flaky.csv"
        assert (merged / run).read_bytes() == (root / "all" / run).read_bytes()
    assert (root / "s1" / "seed-0" / "flaky.csv").exists()  # the shards keep their runs
    again = run_cli("trials", "merge", str(merged), env=env, timeout=60)  # a sweep folder merges alone
    assert again.returncode == 1, again.stderr  # seed 2 still failed
    assert (merged / "aggregate.json").read_bytes() == (root / "all" / "aggregate.json").read_bytes()
    counter = tmp_path / "count"
    resumed = run_cli("trials", str(root / "flaky.toml"), "--seeds", "0-3", "--in-process", "--out", str(merged),
                      "--resume", env={**env, "FLAKY_FAIL_SEEDS": "", "FLAKY_COUNTER": str(counter)}, timeout=120)
    assert resumed.returncode == 0, resumed.stderr
    assert counter.read_text().split() == ["2"]  # only the failed seed ran again
    assert "fails on purpose" in (root / "s1" / "seed-2" / "trial.log").read_text()  # not the shard's run
    other = tmp_path / "other"
    (other / "x").mkdir(parents=True)
    refused = run_cli("trials", "merge", str(root / "s1"), str(root / "s2"), "--out", str(other), env=env)
    assert refused.returncode == 2 and "not a trials folder" in refused.stderr, refused.stderr


@pytest.mark.slow
def test_resume_runs_only_the_unfinished_seeds(sweep, tmp_path):
    root, env, _results = sweep
    out = tmp_path / "sweep"
    shutil.copytree(root / "all", out)
    shutil.rmtree(out / "seed-3")  # as if the sweep was killed before seed 3 ran
    counter = tmp_path / "count"
    env = {**env, "FLAKY_FAIL_SEEDS": "", "FLAKY_COUNTER": str(counter)}
    args = ["trials", str(root / "flaky.toml"), "--seeds", "0-3", "--in-process", "--out", str(out)]
    refused = run_cli(*args, env=env, timeout=60)
    assert refused.returncode == 2 and "--resume" in refused.stderr
    result = run_cli(*args, "--resume", env=env, timeout=120)
    assert result.returncode == 0, result.stderr
    assert sorted(counter.read_text().split()) == ["2", "3"]  # seeds 0 and 1 were not run again
    aggregate = json.loads((out / "aggregate.json").read_text())
    assert aggregate["seeds"] == [0, 1, 2, 3] and aggregate["failed"] == []
    other = run_cli("trials", str(root / "flaky.toml"), "--seeds", "0-3", "--out", str(out), "--resume", env=env)
    assert other.returncode == 2 and "another sweep" in other.stderr  # not --in-process: another sweep


@pytest.mark.slow
def test_multi_process_sweep_and_ctrl_c_leaves_nothing_behind(tmp_path, no_leftover_processes):
    out = tmp_path / "sweep"
    cmd = [sys.executable, "-m", "skyground", "trials", "pingpong", "--seeds", "0-2", "--jobs", "2",
           "--set", "duration_s=0.3", "--out", str(out)]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=120, cwd=REPO)
    assert done.returncode == 0, done.stderr
    assert json.loads((out / "aggregate.json").read_text())["seeds"] == [0, 1, 2]
    assert read_summary(out / "seed-1")["barrier"]["mode"] != "in-process"
    slow = tmp_path / "slow"
    proc = subprocess.Popen([*cmd[:-4], "--set", "duration_s=60", "--set", "rtf=1", "--out", str(slow)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=REPO)
    deadline = time.monotonic() + 30
    # both running seeds past start-up (a seed interrupted while still importing has not
    # begun its run: no summary to write, and --resume runs it)
    while len(list(slow.glob("seed-*/logs"))) < 2 and time.monotonic() < deadline:
        time.sleep(0.1)
    time.sleep(1.0)
    proc.send_signal(signal.SIGINT)
    _out, err = proc.communicate(timeout=60)
    assert proc.returncode == 1 and "--resume" in err
    for folder in slow.glob("seed-*"):
        assert not read_summary(folder)["completed"] or read_summary(folder)["stopped_by_user"]


@pytest.mark.slow
def test_a_hung_trial_times_out_by_seed(tmp_path, no_leftover_processes):
    out = tmp_path / "sweep"
    result = run_cli("trials", "pingpong", "--seeds", "0-1", "--in-process", "--set", "duration_s=0.2",
                     "--set", "alpha.hang_at_step=2", "--timeout", "2", "--out", str(out), timeout=60)
    assert result.returncode == 1
    failed = json.loads((out / "aggregate.json").read_text())["failed"]
    assert [f["seed"] for f in failed] == [0, 1]
    assert all(f["error"] == "timed out after 2 s" for f in failed)
