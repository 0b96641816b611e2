"""``summary.json``: what a run reports, the same for the multi-process and in-process bus."""

from __future__ import annotations

import importlib.metadata
import json
import platform
import resource
from collections.abc import Mapping
from pathlib import Path

from bridge.scenario import Scenario
from bridge.schemas.clock import RUNNER_SUMMARY_KEY
from bridge.source_commit import source_commit

# keys of summary.json that depend on the machine, not on the scenario and seed
NONDETERMINISTIC_KEYS = ("wall_time_s", "startup_s", "rtf", "barrier", "cpu", "software")

# distributions whose versions summary.json records (``software``)
_DISTRIBUTIONS = ("skyground", "eclipse-zenoh", "pymavlink", "numpy", "scipy", "fmpy", "mcap")
# signals that end a run early as a failure to finish (a service manager's stop), unlike Ctrl-C
_ABORTING_SIGNALS = ("SIGTERM", "SIGHUP")


def software_report() -> dict:
    """Versions of Python, skyground and its key dependencies, and the git commit skyground's
    code comes from (:func:`bridge.source_commit.source_commit`)."""
    versions = {}
    for name in _DISTRIBUTIONS:
        try:
            versions[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            versions[name] = None
    return {"python": platform.python_version(), "versions": versions, "git_commit": source_commit()}


def cpu_report(steps: int, step_ns: int, deferred_ns: int) -> dict:
    """A participant's own CPU per step over ``steps`` steps, us (``summary.json`` ``cpu``).

    ``step_ns`` is this thread's CPU in its ``step`` calls, the work on the critical path;
    ``deferred_ns`` in what it deferred until after its done (file output). The bus's work
    is in neither.
    """
    per_step = 1e-3 / steps if steps else 0.0
    return {"steps": steps, "step_us": round(step_ns * per_step, 1),
            "deferred_us": round(deferred_ns * per_step, 1)}


def process_cpu_s() -> float:
    """This process's CPU so far, every thread (the participant's, zenoh's), user + system, s."""
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime


def process_report(cpu_at_start_s: float) -> dict:
    """A participant process's CPU since ``cpu_at_start_s`` (a :func:`process_cpu_s`) and its
    peak resident memory, for ``summary.json`` ``cpu`` of a multi-process run.

    Unlike ``step_us`` the CPU counts the bus's work too: zenoh's threads and the step loop.
    The memory is ``VmHWM`` of ``/proc/self/status``, not ``ru_maxrss``: Linux carries
    ``ru_maxrss`` over ``fork`` and ``exec``, so every participant would report at least the
    launcher's size.
    """
    return {"process_cpu_s": round(process_cpu_s() - cpu_at_start_s, 3), "max_rss_mb": peak_rss_mb()}


def peak_rss_mb(status: Path = Path("/proc/self/status")) -> float | None:
    """Peak resident memory (``VmHWM``) of the process whose ``status`` file this is, MB;
    None where there is no such line (not Linux)."""
    try:
        for line in status.read_text().splitlines():
            if line.startswith("VmHWM:"):
                return round(int(line.split()[1]) / 1024.0, 1)  # kB
    except OSError:
        pass
    return None


def real_time_factor(sim_s: float, loop_s: float) -> float:
    """The run's ``rtf``: sim s per wall s of the step loop (start-up left out), to 0.01.

    The one definition: summary.json's ``rtf``, the progress bar or lines (over the loop so
    far) and the result line all show this figure, as :func:`format_rtf` writes it.
    """
    return round(sim_s / loop_s, 2) if loop_s > 0 else 0.0


def format_rtf(rtf: float) -> str:
    """``rtf`` as every line of a run shows it: ``"2.44x"``."""
    return f"{rtf:.2f}x"


def build_summary(scenario: Scenario, *, steps: int, wall_s: float, loop_s: float,
                  summaries: Mapping[str, dict], error: str | None, stopped_by_user: bool,
                  barrier: dict, stopped_by: str | None = None) -> dict:
    """The summary of a run of ``scenario`` that completed ``steps`` steps.

    Parameters
    ----------
    wall_s, loop_s : float
        Wall time of the whole run and of its step loop, s.
    summaries : mapping
        Participant name -> what its ``finish`` returned (with the runner's CPU figures
        under ``RUNNER_SUMMARY_KEY``, which move to ``cpu``).
    barrier : dict
        How the run was stepped (``mode`` and its counters).
    stopped_by : str, optional
        The signal that stopped the run before its end (``"SIGINT"``, ``"SIGTERM"``,
        ``"SIGHUP"``). SIGTERM and SIGHUP (docker, systemd, a closed terminal) leave the
        run ``completed: false``; Ctrl-C is the user's own stop and does not.
    """
    sim = steps * scenario.step_s
    participants, cpu = {}, {}
    for spec in scenario.participants:
        entry = {"module": spec.module}
        if spec.name in summaries:
            own = dict(summaries[spec.name])
            runner = own.pop(RUNNER_SUMMARY_KEY, None)
            if isinstance(runner, dict) and "cpu" in runner:
                cpu[spec.name] = runner["cpu"]
            entry.update(own)
        participants[spec.name] = entry
    return {
        "scenario": scenario.name,
        "seed": scenario.seed,
        "step_s": scenario.step_s,
        "steps": steps,
        "sim_time_s": round(sim, 9),
        "wall_time_s": round(wall_s, 3),
        "startup_s": round(wall_s - loop_s, 3),
        "rtf": real_time_factor(sim, loop_s),
        "completed": error is None and stopped_by not in _ABORTING_SIGNALS,
        "error": error,
        "stopped_by_user": stopped_by_user,
        "stopped_by": stopped_by,
        "barrier": barrier,
        "participants": participants,
        "cpu": cpu,
        "software": software_report(),
        "nondeterministic_keys": list(NONDETERMINISTIC_KEYS),
    }


def write_summary(out_dir: Path, summary: dict) -> None:
    """Write ``summary.json`` atomically (a reader never sees half of it)."""
    tmp = out_dir / "summary.json.tmp"
    tmp.write_text(json.dumps(summary, indent=2, sort_keys=True, allow_nan=False) + "\n")
    tmp.replace(out_dir / "summary.json")
