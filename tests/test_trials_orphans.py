"""A killed ``skyground trials`` leaves nothing behind, and a sweep never runs beside a live one."""

import json
import os
import signal
import subprocess
import sys
import time

import pytest

from bridge.sweep_lock import lock_name
from conftest import REPO, run_cli, skyground_processes

# A participant that marks its start in the run folder and naps NAP_S seconds a step: the
# environment, not the scenario, makes a trial slow, so a resume is the same sweep and fast.
NAPPER = '''
import os
import time

if os.environ.get("SKYGROUND_PARTICIPANT"):  # a participant process slow to import (not the checks)
    time.sleep(float(os.environ.get("NAPPER_IMPORT_S", "0")))


class Napper:
    publishes = ()
    subscribes = ()

    def __init__(self, context):
        self.nap_s = float(os.environ.get("NAP_S", "0"))
        (context.out_dir / f"started-{context.name}").write_text(str(os.getpid()))

    def step(self, info, inbox):
        time.sleep(self.nap_s)

    def finish(self, info, inbox):
        return {"steps": info.step}

    def close(self):
        pass


def create(context):
    return Napper(context)
'''

SCENARIO = """
seed = 0
step_s = 0.1
duration_s = 4.0
[[participants]]
name = "a"
module = "napper"
[[participants]]
name = "b"
module = "napper"
"""

RUNNING = 2  # trials at a time (--jobs)
GONE_WITHIN_S = 2.0


@pytest.fixture
def napper(tmp_path, no_leftover_processes):
    """(scenario file, environment of a slow sweep, test mark) in ``tmp_path``."""
    (tmp_path / "napper.py").write_text(NAPPER)
    (tmp_path / "napper.toml").write_text(SCENARIO)
    path = os.pathsep.join(filter(None, (str(tmp_path), os.environ.get("PYTHONPATH"))))
    env = {**os.environ, "PYTHONPATH": path, "NAP_S": "0.5"}
    return tmp_path / "napper.toml", env, env["SKYGROUND_TEST_MARK"]


def _start_sweep(scenario, out, env, *bus) -> subprocess.Popen:
    """A sweep of seeds 0-3, returned once its first trials have all their participants up."""
    proc = subprocess.Popen([sys.executable, "-m", "skyground", "trials", str(scenario), "--seeds", "0-3",
                             "--jobs", str(RUNNING), *bus, "--out", str(out), "--no-progress"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env, cwd=REPO)
    deadline = time.monotonic() + 60
    while len(list(out.glob("seed-*/started-*"))) < 2 * RUNNING:
        assert proc.poll() is None and time.monotonic() < deadline, "the sweep did not get its trials running"
        time.sleep(0.1)
    return proc


def _gone_within(mark: str, seconds: float) -> list[int]:
    """The processes of the test still alive ``seconds`` from now (returns once none is)."""
    deadline = time.monotonic() + seconds
    while (left := skyground_processes(mark)) and time.monotonic() < deadline:
        time.sleep(0.05)
    return left


def _kill(pids) -> None:
    for pid in pids:
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass


def _kill_9_leaves_nothing(proc: subprocess.Popen, mark: str) -> None:
    proc.kill()
    proc.wait(10)
    left = _gone_within(mark, GONE_WITHIN_S)
    _kill(left)  # so a failure leaves no orphan to later tests
    assert not left, f"processes of the killed sweep alive {GONE_WITHIN_S} s later: {left}"


@pytest.mark.slow
def test_kill_9_of_a_multi_process_sweep_leaves_no_launcher_or_participant(napper, tmp_path):
    scenario, env, mark = napper
    proc = _start_sweep(scenario, tmp_path / "sweep", env)
    assert len(skyground_processes(mark)) == 1 + RUNNING * 3  # trials, launchers, two runners each
    _kill_9_leaves_nothing(proc, mark)


@pytest.mark.slow
def test_kill_9_of_an_in_process_sweep_refuses_a_resume_beside_it_then_resumes(napper, tmp_path):
    scenario, env, mark = napper
    out = tmp_path / "sweep"
    proc = _start_sweep(scenario, out, env, "--in-process")
    assert len(skyground_processes(mark)) == 1 + RUNNING
    sweep_json = (out / "sweep.json").read_bytes()
    before = sorted(p.relative_to(out) for p in out.rglob("*"))
    args = ["trials", str(scenario), "--seeds", "0-3", "--in-process", "--out", str(out)]
    # the sweep and the trials it started hold the lock: a second sweep is refused, naming them
    for extra in (("--resume",), ()):
        refused = run_cli(*args, *extra, env=env, timeout=60)
        assert refused.returncode == 2, refused.stderr
        assert refused.stderr.count("\n") == 1 and str(out) in refused.stderr, refused.stderr
        named = {int(word) for word in refused.stderr.replace(",", " ").replace(")", " ").split() if word.isdigit()}
        assert named == set(skyground_processes(mark)), refused.stderr
    assert (out / "sweep.json").read_bytes() == sweep_json
    assert set(before) <= {p.relative_to(out) for p in out.rglob("*")}  # nothing removed
    _kill_9_leaves_nothing(proc, mark)
    assert not any(out.glob("seed-*/summary.json"))  # killed mid-run: every trial is unfinished

    # an orphan the parent-death signal missed (another OS, or a trial of an older version)
    holder = subprocess.Popen([sys.executable, "-c", "import fcntl, sys, time; f = open(sys.argv[1]); "
                               "fcntl.flock(f, fcntl.LOCK_EX); print(flush=True); time.sleep(60)",
                               str(out / lock_name((1, 1)))], stdout=subprocess.PIPE, text=True)
    try:
        holder.stdout.readline()
        refused = run_cli(*args, "--resume", env=env, timeout=60)
        assert refused.returncode == 2 and f"(process {holder.pid})" in refused.stderr, refused.stderr
    finally:
        holder.kill()
        holder.wait(10)
    resumed = run_cli(*args, "--resume", env={**env, "NAP_S": "0"}, timeout=120)
    assert resumed.returncode == 0, resumed.stderr
    aggregate = json.loads((out / "aggregate.json").read_text())
    assert aggregate["seeds"] == [0, 1, 2, 3] and aggregate["failed"] == []


@pytest.mark.slow
def test_shards_sharing_a_folder_do_not_lock_each_other_out(napper, tmp_path):
    scenario, env, _mark = napper
    out = tmp_path / "sweep"
    proc = _start_sweep(scenario, out, env, "--in-process", "--shard", "1/2")
    try:
        other = run_cli("trials", str(scenario), "--seeds", "0-3", "--in-process", "--shard", "2/2", "--resume",
                        "--out", str(out), env={**env, "NAP_S": "0"}, timeout=120)
        assert other.returncode == 0, other.stderr
    finally:
        proc.send_signal(signal.SIGINT)
        proc.communicate(timeout=60)
    assert sorted(json.loads((out / "aggregate.json").read_text())["seeds"]) == [1, 3]


def test_a_child_whose_parent_died_before_it_asked_for_the_signal_gets_it_at_once():
    """The race prctl(2) warns of: the parent gone before the request took effect."""
    not_my_parent = 1
    child = subprocess.run([sys.executable, "-m", "bridge.parent_death", str(not_my_parent), "SIGKILL",
                            sys.executable, "-c", "import time; time.sleep(30)"], cwd=REPO, timeout=20)
    assert child.returncode == -signal.SIGKILL


@pytest.mark.slow
def test_kill_9_while_the_participants_start_leaves_none(napper, tmp_path):
    """Killed before the runners got past their imports (about 1 s), the chain still holds."""
    scenario, env, mark = napper
    env = {**env, "NAPPER_IMPORT_S": "30"}  # the runners are still importing when the sweep is killed
    proc = subprocess.Popen([sys.executable, "-m", "skyground", "trials", str(scenario), "--seeds", "0-1",
                             "--jobs", str(RUNNING), "--out", str(tmp_path / "sweep"), "--no-progress"],
                            env=env, cwd=REPO)
    deadline = time.monotonic() + 60
    while len(skyground_processes(mark)) < 1 + RUNNING * 3:  # trials, launchers, two runners each
        assert proc.poll() is None and time.monotonic() < deadline, "the participants did not start"
        time.sleep(0.01)
    time.sleep(0.1)  # each runner has its config (a runner without one exits anyway)
    assert not list(tmp_path.glob("sweep/seed-*/started-*"))  # ... and is still importing
    _kill_9_leaves_nothing(proc, mark)
