"""Launch a scenario: one OS process per participant, the coordinator in this one.

The launcher opens the hub zenoh session, declares the coordinator, starts every
participant as ``python -m bridge.runner`` (its config on standard input, its standard
error in ``<run>/logs/<name>.log``), runs the coordinator, and always ends with every child
gone and ``summary.json`` written, also when the run fails.
"""

from __future__ import annotations

import logging
import os
import secrets
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO

from bridge import parent_death
from bridge.barrier import BarrierMode, barrier_mode
from bridge.connection import FAILED_CLOSE_WAIT_S, hub_and_spokes, open_session
from bridge.coordinator import Coordinator, CoordinatorError, RunResult
from bridge.exit_codes import EXIT_BAD_INPUT, EXIT_FAILED, EXIT_OK
from bridge.figure_files import DEFAULT_PLOT_FORMAT
from bridge.provenance import write_scenario
from bridge.runner import Faults, RunnerConfig
from bridge.scenario import Scenario
from bridge.schemas.clock import DEFAULT_EPOCH_US
from bridge.schemas.keys import RunKeys
from bridge.security.run import secure_run
from bridge.stop_signals import LaunchStops, handling
from bridge.summary import build_summary, format_rtf, real_time_factor, write_summary

log = logging.getLogger(__name__)

GRACE_S = 5.0
# /proc/<pid>/stat states of a process that is alive but does not run
_STOPPED_STATES = {"T": "stopped by SIGSTOP or Ctrl-Z", "t": "stopped by a debugger"}


@dataclass
class LaunchOptions:
    """How to launch, beyond what the scenario says."""

    out_dir: Path
    connect: tuple[str, ...] = ()
    listen: tuple[str, ...] = ()
    progress: bool = False
    progress_lines: bool = False  # a line every 10 s (ProgressLines): for logs, when progress is off
    run_id: str = field(default_factory=lambda: secrets.token_hex(6))
    mirror_data: bool = True
    record: str = ""  # "mcap": <out_dir>/run.mcap (bridge.recording)
    view_port: int = 0  # serve the run to Foxglove on this port (bridge.live_view); 0: no
    # pace at this real-time factor instead of the scenario's (--view: real time); unlike
    # --rtf it is not the scenario's, so scenario.toml does not record it
    pace_rtf: float | None = None
    faults: Faults | None = None  # test-only fault injection (bridge.runner.faults); never set in a real run
    tls: Path | None = None  # certificate folder of a secure run (bridge.security); None: the scenario's
    # the participant a Python caller's own process is (skyground.api): started by nobody,
    # joined like an external one, its done awaited without timeout, the run on ticks
    caller: str = ""
    plot_format: str = DEFAULT_PLOT_FORMAT  # file type of the participants' figures (bridge.figure_files)


@dataclass
class LaunchOutcome:
    """What :func:`launch` did: exit code, summary written, error if any."""

    exit_code: int
    summary: dict
    error: str | None = None
    result: RunResult | None = None


class _Children:
    """The participant processes of one run, and their health."""

    def __init__(self) -> None:
        self.procs: dict[str, subprocess.Popen] = {}
        self.bad_input = False  # a participant refused its parameters
        self._logs: list[IO[bytes]] = []

    def start(self, config: RunnerConfig, log_path: Path) -> None:
        log_file = open(log_path, "wb")  # noqa: SIM115 - closed in stop_all
        self._logs.append(log_file)
        env = dict(os.environ, SKYGROUND_RUN_ID=config.run_id, SKYGROUND_PARTICIPANT=config.name)
        # Every participant is one process among many on few cores: BLAS thread pools only
        # contend (200-radio channel step: 9-21 ms threaded vs 0.3-0.6 ms single-threaded).
        for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
            env.setdefault(var, "1")
        proc = subprocess.Popen(
            parent_death.command(os.getpid(), signal.SIGTERM, [sys.executable, "-m", "bridge.runner"]),
            env=env,
            stdin=subprocess.PIPE,
            stdout=log_file,
            stderr=log_file,
            # Own process group: a terminal's Ctrl-C reaches the launcher only, which stops
            # them. Not a new session: with CFS autogroup each session is scheduled as its
            # own group, which measurably slows the lockstep round trip.
            process_group=0,
        )
        assert proc.stdin is not None
        proc.stdin.write(config.to_json().encode())
        proc.stdin.close()
        self.procs[config.name] = proc

    def health(self, stopping: bool) -> str | None:
        for name, proc in sorted(self.procs.items()):
            code = proc.poll()
            if code is None or (code == 0 and stopping):
                continue
            if code == EXIT_BAD_INPUT:
                self.bad_input = True
            if code < 0:
                how = f"was killed by {signal.Signals(-code).name}"
            else:
                how = f"exited with code {code}"
            return f"participant {name!r} {how}"
        return None

    def frozen(self, name: str) -> str | None:
        """How participant ``name``'s live process is stopped (``/proc/<pid>/stat``), or None
        when it runs, has exited or is not a child of this launcher."""
        proc = self.procs.get(name)
        if proc is None or proc.poll() is not None:
            return None
        try:
            state = Path(f"/proc/{proc.pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
        except (OSError, IndexError):
            return None
        return _STOPPED_STATES.get(state)

    def stop_all(self, grace_s: float = GRACE_S) -> None:
        """Wait a moment for clean exits, then terminate, then kill.

        SIGTERM is followed by SIGCONT, so that a child frozen by SIGSTOP handles it and
        exits closing its files instead of waiting for SIGKILL."""
        deadline = time.monotonic() + grace_s
        for proc in self.procs.values():
            try:
                proc.wait(max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                pass
        for sig, wait_s in ((signal.SIGTERM, 3.0), (signal.SIGKILL, 5.0)):
            alive = [p for p in self.procs.values() if p.poll() is None]
            for proc in alive:
                try:
                    os.killpg(proc.pid, sig)
                    if sig == signal.SIGTERM:
                        os.killpg(proc.pid, signal.SIGCONT)
                except ProcessLookupError:
                    pass
            for proc in alive:
                try:
                    proc.wait(wait_s)
                except subprocess.TimeoutExpired:
                    pass
        for log_file in self._logs:
            log_file.close()

    def log_tail(self, name: str, out_dir: Path, lines: int = 5) -> str:
        path = out_dir / "logs" / f"{name}.log"
        try:
            text = path.read_text(errors="replace").strip().splitlines()
        except OSError:
            return ""
        return "\n".join(text[-lines:])


class ProgressBar:
    """One line on standard error: sim time, real-time factor (:func:`real_time_factor`)."""

    def __init__(self, scenario: Scenario, stream=sys.stderr) -> None:
        self.total = scenario.steps
        self.step_s = scenario.step_s
        self.stream = stream

    def __call__(self, step: int, loop_s: float) -> None:
        """Show ``step`` steps done in ``loop_s`` s of wall time of the step loop."""
        self._draw(step, real_time_factor(step * self.step_s, loop_s))

    def _draw(self, step: int, rtf: float) -> None:
        sim = step * self.step_s
        if self.total:
            frac = step / self.total
            bar = "#" * int(30 * frac) + "-" * (30 - int(30 * frac))
            text = f"\r[{bar}] sim {sim:8.2f}/{self.total * self.step_s:.2f} s  rtf {format_rtf(rtf):>8}"
        else:
            text = f"\rsim {sim:10.2f} s  rtf {format_rtf(rtf):>8}  (Ctrl-C stops)"
        self.stream.write(text)
        self.stream.flush()

    def close(self, summary: dict | None = None) -> None:
        """End the line; with the run's ``summary`` it shows last its steps and ``rtf``, the
        figure the result line prints."""
        if summary is not None:
            self._draw(summary["steps"], summary["rtf"])
        self.stream.write("\n")
        self.stream.flush()


class ProgressLines:
    """Progress for a log, not a terminal: one line every ``every_s`` of wall time."""

    def __init__(self, scenario: Scenario, stream=sys.stderr, every_s: float = 10.0) -> None:
        self.total_s = scenario.steps * scenario.step_s if scenario.steps else None
        self.step_s = scenario.step_s
        self.stream = stream
        self.every_s = every_s
        self.next_s = every_s

    def __call__(self, step: int, loop_s: float) -> None:
        """Log ``step`` steps done in ``loop_s`` s of wall time of the step loop, every ``every_s``."""
        if loop_s < self.next_s:
            return
        self.next_s = loop_s + self.every_s
        self._write(step, loop_s, real_time_factor(step * self.step_s, loop_s))

    def _write(self, step: int, loop_s: float, rtf: float) -> None:
        of = f"/{self.total_s:.2f}" if self.total_s else ""
        self.stream.write(f"skyground: sim {step * self.step_s:.2f}{of} s, wall {loop_s:.0f} s, "
                          f"rtf {format_rtf(rtf)}\n")
        self.stream.flush()

    def close(self, summary: dict | None = None) -> None:
        """With the run's ``summary``, after lines were logged: a last line with its ``rtf``."""
        if summary is not None and self.next_s > self.every_s:
            self._write(summary["steps"], summary["wall_time_s"] - summary["startup_s"], summary["rtf"])


def _summary(scenario: Scenario, result: RunResult | None, error: str | None, mode: BarrierMode,
             stopped_by: str | None) -> dict:
    barrier = {
        "mode": mode,
        "ticks_sent": result.ticks_sent if result else 0,
        "grants_sent": result.grants_sent if result else 0,
        "report_requests": result.report_requests if result else 0,
        "dones_received": result.dones_received if result else 0,
        # a secure run's dones with messages on keys their sender did not declare, by sender
        "dones_refused": dict(sorted(result.refused.items())) if result else {},
    }
    return build_summary(
        scenario,
        steps=result.steps if result else 0,
        wall_s=result.wall_time_s if result else 0.0,
        loop_s=result.loop_wall_s if result else 0.0,
        summaries=result.summaries if result else {},
        error=error,
        stopped_by_user=bool(result and result.stopped_by_user),
        barrier=barrier,
        stopped_by=stopped_by,
    )


def launch(scenario: Scenario, options: LaunchOptions, stops: LaunchStops | None = None) -> LaunchOutcome:
    """Run ``scenario`` to the end; never leaves a child process behind.

    SIGINT, SIGTERM and SIGHUP stop the run at a step boundary (:mod:`bridge.stop_signals`),
    and so does ``stops``'s :meth:`~bridge.stop_signals.LaunchStops.caller_stop` (the
    Python API closing the run, :mod:`skyground.api_launcher`).
    """
    stops = stops or LaunchStops()
    with handling(stops):
        return _launch(scenario, options, stops)


def _launch(scenario: Scenario, options: LaunchOptions, stops: LaunchStops) -> LaunchOutcome:
    out_dir = options.out_dir
    keys = RunKeys(options.run_id)
    security = secure_run(scenario, options.tls, options.run_id)  # CertError before any output
    hub, spoke = hub_and_spokes(options.connect, options.listen, *security.hub_arguments())
    children = _Children()
    bar = (ProgressBar(scenario) if options.progress
           else ProgressLines(scenario) if options.progress_lines else None)
    result: RunResult | None = None
    error: str | None = None
    bus = open_session(hub)
    # the caller's process follows ticks one at a time (bridge.runner.tick_loop.TickStepper)
    mode = security.barrier(BarrierMode.TICK if options.caller else barrier_mode(scenario))
    with bus as session:  # a bus that cannot be reached raises BusError before any output exists
        (out_dir / "logs").mkdir(parents=True, exist_ok=True)
        write_scenario(out_dir, scenario)
        coordinator = Coordinator(
            session,
            keys,
            [p.name for p in scenario.participants],
            scenario.step_us,
            scenario.steps,
            rtf=scenario.rtf if options.pace_rtf is None else options.pace_rtf,
            timeout_s=scenario.timeout_s,
            join_timeout_s=scenario.join_timeout_s,
            health_check=children.health,
            frozen=children.frozen,
            progress=bar,
            barrier=mode,
            done_keys=security.done_keys,
            untimed=(options.caller,) if options.caller else (),
        )
        stops.attach(coordinator)
        # one participant records and serves the live view: every one is handed every
        # message of the run
        local = sorted(p.name for p in scenario.participants if not p.external and p.name != options.caller)
        recorder_name = local[0] if (options.record or options.view_port) and local else None
        epoch_us = DEFAULT_EPOCH_US
        if recorder_name is not None:
            from bridge.recording import run_epoch_us  # here: a run that is not tapped never loads it

            epoch_us = run_epoch_us([p.params for p in scenario.participants])
        try:
            for spec in scenario.participants:
                if stops.stopped_by is not None:  # stopped already: the coordinator says so
                    break
                config = RunnerConfig(
                    run_id=options.run_id,
                    name=spec.name,
                    module=spec.module,
                    module_dir=spec.module_dir,
                    params=spec.params,
                    seed=scenario.seed,
                    step_us=scenario.step_us,
                    out_dir=str(out_dir.resolve()),
                    scenario=scenario.name,
                    participants=tuple(p.name for p in scenario.participants),
                    connection=spoke.as_identity(spec.name).to_json(),
                    timeout_s=scenario.timeout_s,
                    join_timeout_s=scenario.join_timeout_s,
                    mirror_data=options.mirror_data,
                    barrier=mode,
                    faults=options.faults,
                    record=options.record if spec.name == recorder_name else "",
                    plot_format=options.plot_format,
                    view_port=options.view_port if spec.name == recorder_name else 0,
                    epoch_us=epoch_us,
                )
                if spec.external or spec.name == options.caller:
                    _announce_external(config, out_dir, how=spec.name != options.caller)
                    continue
                children.start(config, out_dir / "logs" / f"{spec.name}.log")
            result = coordinator.run()
        except CoordinatorError as exc:
            error = str(exc)
            result = coordinator.result
        except KeyboardInterrupt:  # Ctrl-C where launch could not set handlers (not the main thread)
            error = "interrupted"
            result = coordinator.result
        except BaseException as exc:  # recorded in summary.json, then re-raised
            error = f"internal error in the launcher: {exc!r}"
            result = coordinator.result
            raise
        finally:
            stops.run_over()
            children.stop_all(GRACE_S if error is None else 0.5)
            # a signal after the last step stops nothing
            ran_out = result is not None and scenario.steps is not None and result.steps >= scenario.steps
            summary = _summary(scenario, result, error, mode, None if ran_out else stops.stopped_by)
            write_summary(out_dir, summary)  # before the session closes, which may stall
            if bar:
                bar.close(summary)
            if error is not None:
                bus.close_wait_s = FAILED_CLOSE_WAIT_S
    security.report(result)
    if error:
        for name in children.procs:
            tail = children.log_tail(name, out_dir, lines=1)
            if tail and repr(name) in error:
                error = f"{error}: {tail} (log: {out_dir / 'logs' / (name + '.log')})"
    if error is None:
        code = EXIT_OK if summary["completed"] else EXIT_FAILED  # SIGTERM, SIGHUP: not completed
    elif children.bad_input and not (result and result.steps):
        code = EXIT_BAD_INPUT
    else:
        code = EXIT_FAILED
    return LaunchOutcome(code, summary, error, result)


def _announce_external(config: RunnerConfig, out_dir: Path, how: bool = True) -> None:
    """Write the config an external participant needs and (``how``; not to a Python caller,
    which reads the config itself) say how to start it."""
    path = out_dir / "logs" / f"{config.name}.config.json"
    tmp = path.with_suffix(".tmp")
    tmp.write_text(config.to_json())
    tmp.replace(path)  # a watcher never reads it half-written
    if not how:
        return
    tls = " --tls <its certificate folder>" if config.connection.get("tls") else ""
    log.warning(
        "waiting for external participant %s: start it with "
        "`python -m bridge.runner --config %s --connect <this coordinator's endpoint>%s "
        "--out-dir <folder>` on its host",
        config.name,
        path,
        tls,
    )


def default_out_dir(scenario: Scenario, root: Path = Path("runs")) -> Path:
    stamp = time.strftime("%Y%m%d-%H%M%S")
    path = root / f"{scenario.name}-{stamp}"
    suffix = 1
    while path.exists():
        suffix += 1
        path = root / f"{scenario.name}-{stamp}-{suffix}"
    return path

