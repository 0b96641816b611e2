"""``skyground trials``: one scenario over many seeds, in parallel, sharded, resumable.

Each trial is a real ``skyground run SCENARIO --seed S --out DIR/seed-S`` subprocess (or
``--in-process``), started by an executor: up to ``--jobs`` at a time on this machine
(:class:`LocalJobs`), or as tasks on the workers of a Dask cluster
(:mod:`bridge.trials_dask`); which seeds run, resume, failures and the aggregate are the
same code for both (:func:`run_sweep`). ``--shard K/N`` keeps every N-th seed of
the sorted list, starting at the K-th, so the tasks of a cluster's job array share a sweep;
``skyground trials merge DIR...`` (:mod:`bridge.trials_merge`) makes their folders one
sweep folder, as if one sweep had run. A seed whose folder holds a completed
``summary.json`` is skipped with ``--resume``; any other folder of a seed is removed and
run again. A local trial dies with the sweep, also when the sweep is killed
(:mod:`bridge.parent_death`), and holds the sweep's lock (:mod:`bridge.sweep_lock`): no
second sweep of the shard runs in the folder beside it (a trial on a Dask worker dies with
its worker instead: :mod:`bridge.trials_dask`).
See docs/trials.md.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

from bridge import application, parent_death
from bridge import scenario as scenarios
from bridge.aggregate import read_trials, run_error, write_aggregate
from bridge.figure_files import DEFAULT_PLOT_FORMAT
from bridge.progress import CountProgress
from bridge.sweep_lock import SweepLock

SWEEP_FILE = "sweep.json"
POLL_S = 0.05


class TrialsError(ValueError):
    """Bad input to ``skyground trials``: nothing was run."""


class TrialsLost(RuntimeError):
    """The executor lost the trials it was running (a Dask cluster's scheduler went away):
    the sweep stops as if interrupted, and ``--resume`` runs what is unfinished."""


def parse_seeds(text: str) -> list[int]:
    """``0-19``, ``1,4,7`` or ``0-4,10``: the sorted distinct seeds."""
    seeds: set[int] = set()
    for part in text.split(","):
        lo, sep, hi = part.strip().partition("-")
        try:
            first, last = int(lo), int(hi) if sep else int(lo)
        except ValueError:
            raise TrialsError(f"--seeds {text!r}: expected seeds such as 0-19 or 1,4,7") from None
        if min(first, last) < 0:
            raise TrialsError(f"--seeds {text!r}: {part!r}: seeds are integers >= 0")
        if last < first:
            raise TrialsError(f"--seeds {text!r}: {part!r} is reversed (did you mean {last}-{first}?)")
        seeds.update(range(first, last + 1))
    return sorted(seeds)


def parse_shard(text: str) -> tuple[int, int]:
    """``K/N`` with 1 <= K <= N."""
    k, sep, n = text.partition("/")
    try:
        shard, count = int(k), int(n)
    except ValueError:
        raise TrialsError(f"--shard {text!r}: expected K/N, e.g. 1/4") from None
    if not sep or count < 1 or not 1 <= shard <= count:
        raise TrialsError(f"--shard {text!r}: expected K/N with 1 <= K <= N")
    return shard, count


def shard_seeds(seeds: list[int], shard: tuple[int, int]) -> list[int]:
    k, n = shard
    return seeds[k - 1::n]


def seed_folder(out_dir: Path, seed: int) -> Path:
    return out_dir / f"seed-{seed}"


def seed_folders(out_dir: Path) -> dict[int, Path]:
    """The ``seed-<S>`` folders in ``out_dir``."""
    found = {}
    for path in out_dir.glob("seed-*"):
        suffix = path.name[len("seed-"):]
        if path.is_dir() and suffix.isdigit():
            found[int(suffix)] = path
    return found


def read_sweep(out_dir: Path) -> dict | None:
    try:
        return json.loads((out_dir / SWEEP_FILE).read_text())
    except (OSError, ValueError):
        return None


def write_sweep(out_dir: Path, sweep: dict) -> None:
    tmp = out_dir / f"{SWEEP_FILE}.{os.getpid()}.tmp"  # shards may share the folder
    tmp.write_text(json.dumps(sweep, indent=2, sort_keys=True) + "\n")
    tmp.replace(out_dir / SWEEP_FILE)


@dataclass(frozen=True)
class SweepPlan:
    """What to run: the sweep (identical across its shards) and this invocation's share."""

    scenario: str
    assignments: tuple[str, ...]
    in_process: bool
    seeds: tuple[int, ...]  # of the whole sweep
    mine: tuple[int, ...]  # this shard's
    out_dir: Path
    timeout_s: float
    resume: bool
    shard: tuple[int, int] = (1, 1)
    plot_format: str = DEFAULT_PLOT_FORMAT  # the trials' figures; not part of the sweep's identity

    @property
    def sweep(self) -> dict:
        return {"scenario": self.scenario, "sets": list(self.assignments), "in_process": self.in_process,
                "seeds": list(self.seeds)}

    def command(self, seed: int) -> list[str]:
        cmd = [*application.command(), "run", self.scenario, "--seed", str(seed),
               "--out", str(seed_folder(self.out_dir, seed)), "--no-progress"]
        for assignment in self.assignments:
            cmd += ["--set", assignment]
        if self.plot_format != DEFAULT_PLOT_FORMAT:
            cmd += ["--plot-format", self.plot_format]
        return cmd + (["--in-process"] if self.in_process else [])


def check_plan(plan: SweepPlan) -> None:
    """Refuse bad input before anything runs (the scenario is loaded with every override)."""
    if any(a.split("=", 1)[0].strip() == "seed" for a in plan.assignments):
        raise TrialsError("--set seed=...: the seeds come from --seeds")
    scenario = scenarios.apply_overrides(scenarios.load(plan.scenario), list(plan.assignments))
    if scenario.steps is None:
        raise TrialsError(f"{plan.scenario}: duration_s is inf; a trial must end (--set duration_s=...)")
    out = plan.out_dir
    if out.exists() and not out.is_dir():
        raise TrialsError(f"{out}: not a folder")
    if out.is_dir():
        _refuse_if_running(plan, SweepLock(out, plan.shard).holders())
    if out.exists() and any(out.iterdir()):
        if not plan.resume:
            raise TrialsError(f"{out}: output folder exists and is not empty (--resume continues a sweep)")
        before = read_sweep(out)
        if before is None:
            raise TrialsError(f"{out}: not a trials folder (no {SWEEP_FILE})")
        same = {k: before.get(k) for k in ("scenario", "sets", "in_process")}
        if same != {k: plan.sweep[k] for k in same}:
            raise TrialsError(f"{out}: holds another sweep ({json.dumps(same, sort_keys=True)})")


def _refuse_if_running(plan: SweepPlan, holders: list[int] | None) -> None:
    """A sweep of this shard, or a trial of one, still runs in the folder: touch nothing."""
    if holders is None:
        return
    who = (f"process{'es' if len(holders) > 1 else ''} {', '.join(map(str, holders))}" if holders
           else "its processes are not visible here")
    raise TrialsError(f"{plan.out_dir}: an earlier sweep still runs in this folder ({who}); "
                      "let it end or kill it, then --resume")


def stop_trials(procs: list[subprocess.Popen]) -> None:
    """Ask trials to stop (each launcher stops its participants), then insist."""
    for sig, wait_s in ((signal.SIGINT, 5.0), (signal.SIGTERM, 3.0), (signal.SIGKILL, 5.0)):
        alive = [p for p in procs if p.poll() is None]
        for proc in alive:
            try:
                os.killpg(proc.pid, sig)
            except ProcessLookupError:
                pass
        deadline = time.monotonic() + wait_s
        for proc in alive:
            try:
                proc.wait(max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                pass


def trial_env() -> dict[str, str]:
    """This process's environment for a trial it starts."""
    env = dict(os.environ)
    # trials already fill the cores: BLAS thread pools would only contend
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        env.setdefault(var, "1")
    return env


def start_trial(command: list[str], log_path: Path, pass_fds: tuple[int, ...] = ()) -> subprocess.Popen:
    """Start a trial's ``command``: its own process group, dying with this process, output in ``log_path``.

    The parent-death request is made by the child (``bridge.parent_death``'s command, which
    then execs the trial), not in a ``preexec_fn``: this process has threads (OpenBLAS's
    pool, started when numpy is imported; a Dask worker's), and code between fork and exec
    is not safe then. SIGKILL, not SIGTERM: nobody is left to insist if the trial hangs in
    its stop, and ``--resume`` runs an unfinished trial again anyway. A trial on the
    multi-process bus is a launcher, which starts its participants the same way (SIGTERM:
    bridge.launcher). ``pass_fds``: the sweep's lock, inherited by the trial.
    """
    with open(log_path, "wb") as log:
        return subprocess.Popen(parent_death.command(os.getpid(), signal.SIGKILL, command),
                                stdin=subprocess.DEVNULL, stdout=log, stderr=subprocess.STDOUT, env=trial_env(),
                                process_group=0, pass_fds=pass_fds)


@dataclass(frozen=True)
class TrialEnd:
    """How one trial ended: its exit code, or why it was stopped (``note``, then the error)."""

    seed: int
    returncode: int | None
    note: str | None = None


class Executor(Protocol):
    """Where the trials of a sweep run: local jobs (:class:`LocalJobs`) or a cluster's
    workers (:class:`bridge.trials_dask.DaskJobs`). The sweep (:func:`run_sweep`) decides
    what runs, resumes, reports and aggregates; an executor only starts trials and says
    when they ended. A trial writes its output to ``log_path`` and its run folder to
    ``seed_folder(plan.out_dir, seed)``.
    """

    def room(self) -> int:
        """How many more trials may start now."""

    def start(self, plan: SweepPlan, seed: int, log_path: Path, lock: SweepLock) -> None:
        """Start the trial of ``seed`` (``plan.command(seed)``), timed out after ``plan.timeout_s``."""

    def ended(self) -> list[TrialEnd]:
        """The trials that ended since the last call; waits up to about ``POLL_S`` for one.

        Raises TrialsLost if the trials cannot be followed any more.
        """

    def running(self) -> int:
        """How many trials were started and have not ended."""

    def stop(self) -> list[TrialEnd]:
        """Stop every trial still running (interrupted sweep); how each ended."""


class LocalJobs:
    """Up to ``jobs`` trials at a time as subprocesses of this process, each holding the sweep's lock."""

    def __init__(self, jobs: int) -> None:
        if jobs < 1:
            raise TrialsError("--jobs must be >= 1")
        self.jobs = jobs
        self._procs: dict[int, tuple[subprocess.Popen, float, float]] = {}  # seed -> (trial, start, timeout)

    def room(self) -> int:
        return self.jobs - len(self._procs)

    def start(self, plan: SweepPlan, seed: int, log_path: Path, lock: SweepLock) -> None:
        proc = start_trial(plan.command(seed), log_path, pass_fds=(lock.fd,))
        self._procs[seed] = (proc, time.monotonic(), plan.timeout_s)

    def ended(self) -> list[TrialEnd]:
        time.sleep(POLL_S)
        ends = []
        for seed, (proc, started, timeout_s) in list(self._procs.items()):
            note = None
            if proc.poll() is None:
                if time.monotonic() - started < timeout_s:
                    continue
                stop_trials([proc])
                note = f"timed out after {timeout_s:g} s"
            del self._procs[seed]
            ends.append(TrialEnd(seed, proc.returncode, note))
        return ends

    def running(self) -> int:
        return len(self._procs)

    def stop(self) -> list[TrialEnd]:
        stop_trials([proc for proc, _, _ in self._procs.values()])
        ends = [TrialEnd(seed, proc.returncode, "interrupted") for seed, (proc, _, _) in self._procs.items()]
        self._procs.clear()
        return ends


def trial_log(out_dir: Path, seed: int) -> Path:
    """A running trial's output, moved to ``seed-<S>/trial.log`` when it ends."""
    return out_dir / f".seed-{seed}.log"


def _finish(plan: SweepPlan, end: TrialEnd) -> str | None:
    """Move the trial's output into its folder; its error line, or None if it completed."""
    folder = seed_folder(plan.out_dir, end.seed)
    folder.mkdir(parents=True, exist_ok=True)
    log_path = trial_log(plan.out_dir, end.seed)
    if end.note:
        with open(log_path, "a") as log:
            log.write(f"\n{end.note}\n")
    if log_path.exists():
        log_path.replace(folder / "trial.log")
    error = run_error(folder)
    if end.note:
        return end.note
    if error is None and end.returncode != 0:
        error = f"exit code {end.returncode}"
    return error


def run_sweep(plan: SweepPlan, progress: bool, executor: Executor) -> dict[int, str]:
    """Run this shard's seeds that are not done yet on ``executor``; return seed -> error of the failures.

    Raises TrialsError, having changed nothing, if a process of an earlier sweep of this
    shard still holds the folder's lock; KeyboardInterrupt or TrialsLost after stopping every
    running trial.
    """
    plan.out_dir.mkdir(parents=True, exist_ok=True)
    lock = SweepLock(plan.out_dir, plan.shard)
    _refuse_if_running(plan, lock.acquire())
    try:
        return _run_locked(plan, progress, lock, executor)
    finally:
        lock.release()


def _run_locked(plan: SweepPlan, progress: bool, lock: SweepLock, executor: Executor) -> dict[int, str]:
    write_sweep(plan.out_dir, plan.sweep)
    todo = []
    for seed in plan.mine:
        folder = seed_folder(plan.out_dir, seed)
        if plan.resume and folder.is_dir() and run_error(folder) is None:
            continue
        if folder.exists():
            shutil.rmtree(folder)  # an unfinished run of this seed: run it again
        todo.append(seed)
    bar = CountProgress(total=len(plan.mine), enabled=progress, label="trials",
                        done=len(plan.mine) - len(todo), failed=0, running=0)
    failures: dict[int, str] = {}
    try:
        while todo or executor.running():
            for _ in range(min(len(todo), executor.room()) if todo else 0):
                seed = todo.pop(0)
                executor.start(plan, seed, trial_log(plan.out_dir, seed), lock)
            bar.running = executor.running()
            bar.show()
            for end in executor.ended():
                error = _finish(plan, end)
                bar.done += 1
                if error is not None:
                    failures[end.seed] = error
                    bar.failed += 1
        bar.running = 0
        bar.show()
    finally:
        for end in executor.stop():  # interrupted: leave no trial behind
            _finish(plan, end)
        bar.close()
    return failures


def aggregate_folder(out_dir: Path, seeds, sweep: dict, metrics=(), plot_format: str = DEFAULT_PLOT_FORMAT) -> dict:
    """Aggregate the run folders of ``seeds`` in ``out_dir`` into ``out_dir``."""
    folders = {seed: seed_folder(out_dir, seed) for seed in seeds}
    return write_aggregate(read_trials(folders, sweep), out_dir, metrics, plot_format)
