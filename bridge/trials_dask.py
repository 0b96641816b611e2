"""``skyground trials --dask SCHEDULER``: the trials of a sweep as tasks on a Dask cluster.

An executor of :func:`bridge.trials.run_sweep`: the sweep decides which seeds run, resumes,
reports failures and aggregates, as with local jobs; only where a trial runs changes. Each
trial is one ``dask.distributed`` task, which starts the same ``skyground run`` command a
local job starts, as a subprocess of the worker (:func:`bridge.trials.start_trial`: its own
process group, killed if the worker dies), waits for it, and returns its exit code. So
``--in-process`` runs the trial on the in-process bus in that subprocess, as locally: a
trial inside the worker's own process could not be stopped at its timeout, would leave
the participants' modules imported in the worker for the next task, and would not be the
run a local job makes.

The workers write into the sweep folder directly: it must be the same path on every worker
and here (one host, or the folder on storage every host mounts), and every worker runs
the same installation at the same path (this process's interpreter runs the trial). A
trial gets the worker's environment, not this process's.

Timeouts are kept by the task, from the trial's start on the worker (a trial waiting for a
free worker thread is not timed). Ctrl-C or SIGTERM here sets a Dask ``Event`` of the
sweep that every task polls: running trials are stopped as local jobs are (SIGINT, SIGTERM,
SIGKILL to the process group), queued ones do not start. If this process is killed with
SIGKILL, its client leaves the scheduler, which each task asks every ``CLIENT_CHECK_S``:
its trial is stopped the same way. A task whose worker died is run again by Dask on
another worker (its seed folder is started afresh); after the scheduler's
``allowed-failures`` the seed fails with Dask's error. The sweep's lock is held here; the
trials on the workers do not hold it (a lock on another host's file system proves nothing).
"""

from __future__ import annotations

import dataclasses
import logging
import shutil
import subprocess
import time
import uuid
from pathlib import Path

from bridge.sweep_lock import SweepLock
from bridge.trials import POLL_S, SweepPlan, TrialEnd, TrialsError, TrialsLost, seed_folder, start_trial, stop_trials

log = logging.getLogger(__name__)

CONNECT_TIMEOUT_S = 10.0
TASK_POLL_S = 0.2  # how often a task looks at its trial, its timeout and the sweep's stop event
CLIENT_CHECK_S = 2.0  # how often a task asks the scheduler whether the sweep's client is still there
STOP_WAIT_S = 20.0  # longer than stop_trials' SIGINT, SIGTERM, SIGKILL ladder (13 s)


def connect(address: str, timeout_s: float = CONNECT_TIMEOUT_S):
    """A ``distributed.Client`` of the scheduler at ``address``.

    Raises
    ------
    TrialsError
        If dask.distributed is not installed, or no scheduler answers within ``timeout_s``.
    """
    try:
        from distributed import Client
    except ImportError:
        raise TrialsError("--dask needs dask.distributed: pip install 'skyground[dask]'") from None
    try:
        return Client(address, timeout=timeout_s, set_as_default=False)
    except (OSError, TimeoutError, ValueError) as exc:
        reason = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise TrialsError(f"--dask {address}: no scheduler reached within {timeout_s:g} s ({reason})") from None


def _client_connected(client_id: str):
    """A function for ``Client.run_on_scheduler``: is the client ``client_id`` connected?

    Made here, not at module level, so that it is sent by value: the scheduler need not
    import skyground.
    """

    def connected(dask_scheduler=None) -> bool:
        return client_id in dask_scheduler.clients

    return connected


class _SweepGone:
    """Whether the sweep that submitted a task wants its trial stopped: its stop event is set
    (Ctrl-C, SIGTERM), or its client left the scheduler (the command was killed)."""

    def __init__(self, stop_event: str, client_id: str) -> None:
        from distributed import Event, get_client

        self._client = get_client()
        self._stop = Event(stop_event, client=self._client)
        self._connected = _client_connected(client_id)
        self._checked = time.monotonic()

    def __call__(self) -> bool:
        if self._stop.is_set():
            return True
        if time.monotonic() - self._checked < CLIENT_CHECK_S:
            return False
        self._checked = time.monotonic()
        try:
            return not self._client.run_on_scheduler(self._connected)
        except Exception as exc:  # a scheduler that refuses pickled functions: cannot tell
            log.warning("cannot ask the scheduler for the sweep's client (%s): the trial runs on if it is gone", exc)
            self._checked = float("inf")
            return False


def run_trial_task(command: list[str], folder: str, log_path: str, timeout_s: float, stop_event: str,
                   client_id: str) -> TrialEnd:
    """A Dask task: run one trial's ``command`` on this worker; how it ended (``seed`` is -1:
    the sweep knows which seed it submitted)."""
    gone = _SweepGone(stop_event, client_id)
    if gone():
        return TrialEnd(-1, None, "interrupted")
    shutil.rmtree(folder, ignore_errors=True)  # a run again after a lost worker starts afresh
    proc = start_trial(command, Path(log_path))
    started = time.monotonic()
    try:
        while True:
            try:
                return TrialEnd(-1, proc.wait(TASK_POLL_S))
            except subprocess.TimeoutExpired:
                pass
            if time.monotonic() - started >= timeout_s:
                stop_trials([proc])
                return TrialEnd(-1, proc.returncode, f"timed out after {timeout_s:g} s")
            if gone():
                stop_trials([proc])
                return TrialEnd(-1, proc.returncode, "interrupted")
    finally:
        stop_trials([proc])  # the task itself was stopped: leave no trial behind


def _task_error(future) -> str:
    """One line for a task that raised: Dask's error (e.g. KilledWorker, or a worker that
    cannot import this module)."""
    exc = future.exception()
    line = f"Dask task failed: {type(exc).__name__}: {' '.join(str(exc).split())}"
    if exc.__cause__ is not None:
        line += f" ({type(exc.__cause__).__name__}: {' '.join(str(exc.__cause__).split())})"
    return line


class DaskJobs:
    """The trials as tasks on the cluster of ``client``.

    Parameters
    ----------
    client : distributed.Client
        Connected to the cluster's scheduler (:func:`connect`); the caller closes it.
    jobs : int or None
        Trials in flight at most; None: as many as the cluster's worker threads (asked
        again before each start, so workers that join are used).
    """

    def __init__(self, client, jobs: int | None = None) -> None:
        from distributed import Event

        if jobs is not None and jobs < 1:
            raise TrialsError("--jobs must be >= 1")
        self.client = client
        self.address = client.scheduler.address
        self.jobs = jobs
        self.stop_event = f"skyground-trials-stop-{uuid.uuid4().hex}"
        self._stop = Event(self.stop_event, client=client)
        self._futures: dict = {}  # future -> seed

    def room(self) -> int:
        if self.jobs is not None:
            return max(0, self.jobs - len(self._futures))
        try:
            threads = sum(self.client.nthreads().values())
        except OSError:
            raise self._lost() from None
        return max(0, threads - len(self._futures))

    def _lost(self) -> TrialsLost:
        # the client's reconnect and close then log tracebacks that say no more than this error
        logging.getLogger("distributed.client").setLevel(logging.CRITICAL)
        return TrialsLost(f"lost the Dask scheduler {self.address}")

    def start(self, plan: SweepPlan, seed: int, log_path: Path, lock: SweepLock) -> None:
        # the workers' working folder is not this one: absolute paths for the scenario file and outputs
        scenario = str(Path(plan.scenario).resolve()) if Path(plan.scenario).is_file() else plan.scenario
        on_cluster = dataclasses.replace(plan, scenario=scenario, out_dir=plan.out_dir.resolve())
        folder = seed_folder(on_cluster.out_dir, seed)
        future = self.client.submit(run_trial_task, on_cluster.command(seed), str(folder), str(log_path.resolve()),
                                    plan.timeout_s, self.stop_event, self.client.id,
                                    key=f"skyground-trial-{seed}-{uuid.uuid4().hex}", pure=False)
        self._futures[future] = seed

    def ended(self) -> list[TrialEnd]:
        time.sleep(POLL_S)  # Future.done() is local state: polling costs no round trip
        done = [future for future in self._futures if future.done()]
        if any(future.status == "cancelled" for future in done):  # not by this sweep: the scheduler was lost
            raise self._lost()
        return [self._end(future) for future in done]

    def _end(self, future) -> TrialEnd:
        seed = self._futures.pop(future)
        if future.status == "finished":
            return dataclasses.replace(future.result(), seed=seed)
        return TrialEnd(seed, None, _task_error(future))

    def running(self) -> int:
        return len(self._futures)

    def stop(self) -> list[TrialEnd]:
        if not self._futures:
            return []
        if self.client.status == "running":  # else the tasks stop when they see the client gone
            self._stop.set()
            deadline = time.monotonic() + STOP_WAIT_S
            while not all(future.done() for future in self._futures) and time.monotonic() < deadline:
                time.sleep(POLL_S)
            self.client.cancel(list(self._futures))
        ends = [TrialEnd(seed, None, "interrupted") for seed in self._futures.values()]
        self._futures.clear()
        return ends
