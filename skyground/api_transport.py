"""The two buses a :class:`skyground.api.Simulation` steps: one small transport object each.

Both hold the API participant (:class:`skyground.api_participant.ApiParticipant`) and do
the same four things: compute one step of every participant, then show the API
participant the next step's input (:meth:`step`); say how many steps are computed and
whether the run is over; finish the run (:meth:`finish`). Only the way there differs:

* :class:`InProcessTransport`: every participant in this process, on
  :class:`bridge.local_bus.LocalBus`; no process, no zenoh session.
* :class:`ProcessTransport`: the multi-process bus of ``skyground run``. A launcher process
  (:mod:`skyground.api_launcher`) runs the coordinator and starts every other participant
  as a process; this process joins as the external participant ``api`` over a real zenoh
  session, set up as every participant process is (:func:`bridge.runner.process.joined`),
  and follows the ticks one at a time (:class:`bridge.runner.tick_loop.TickStepper`): it
  holds tick ``k`` (whose messages it shows the caller) until the caller steps, then
  computes step ``k``, sends its done and waits for tick ``k + 1``. The other
  participants compute step ``k`` as soon as tick ``k`` comes, so when the caller closes
  the run early it ends one step later than on the in-process bus (step ``k + 1``).
"""

from __future__ import annotations

import contextlib
import json
import logging
import os
import pickle
import select
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import IO, Protocol

import zenoh

from bridge import parent_death
from bridge.connection import BusError
from bridge.exit_codes import EXIT_BAD_INPUT
from bridge.figure_files import DEFAULT_PLOT_FORMAT
from bridge.launcher import LaunchOptions
from bridge.local_bus import LocalBus, ParticipantFailed
from bridge.participant import Mounted, StepInfo
from bridge.runner.config import BadParameters, RunAborted, RunnerConfig
from bridge.runner.process import joined
from bridge.runner.tick_loop import Tick, TickStepper
from bridge.scenario import Scenario, ScenarioError
from skyground.api_launcher import RUN_FAILED, STOPPING
from skyground.api_participant import ApiParticipant

log = logging.getLogger(__name__)

SUMMARY_FILE = "summary.json"
LAUNCHER_LOG = "launcher.log"
"""The launcher process's standard error, in the run's ``logs/``."""
CLOCK_RING = 64
"""Clock messages the API process keeps unread while its caller does not step: the
coordinator re-sends the held tick every second and the poker wakes the reader five times
a second, all of them stale by then (:class:`bridge.runner.link.ClockLink`)."""
STOP_ANSWER_S = 5.0
"""How long the launcher may take to acknowledge the caller's stop."""
REAP_S = 15.0
"""How long the launcher may take, beyond the run's ``timeout_s``, to stop its participants
(``bridge.launcher.GRACE_S`` and its SIGTERM and SIGKILL waits) and exit, before it is
terminated, then killed."""


class RunFailed(RuntimeError):
    """A participant failed: the run is over (``summary.json`` says why, outputs so far stay)."""


class Transport(Protocol):
    """What :class:`skyground.api.Simulation` needs of a bus (see the module docstring)."""

    api: ApiParticipant

    @property
    def steps(self) -> int:
        """Steps computed."""

    @property
    def ended(self) -> bool:
        """Whether no further step is due (duration run, run finished or failed)."""

    def step(self) -> None:
        """Compute one step; the API participant then holds the next step's input.

        Raises :class:`RunFailed` (the run is finished) when a participant failed."""

    def finish(self) -> dict:
        """Finish the run at the last step computed, or tear it down; its summary (the
        same on later calls). Nothing of the run stays open or running."""


@contextlib.contextmanager
def _ctrl_c_after_the_step():
    """Hold a Ctrl-C back while a step is answered, then raise it.

    Answering is computing the step and sending its done, then counting it; a
    KeyboardInterrupt between the done and the count left the count one step behind the
    bus, so the stop that :meth:`ProcessTransport.finish` waits for came as "a tick of a
    later step" and the run ended as "participant 'api' left the bus". Only in the main
    thread with Python's own Ctrl-C handler in place (signal handlers belong to it).
    """
    if threading.current_thread() is not threading.main_thread() or \
            signal.getsignal(signal.SIGINT) is not signal.default_int_handler:
        yield
        return
    held: list[int] = []
    signal.signal(signal.SIGINT, lambda signum, frame: held.append(signum))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    if held:
        raise KeyboardInterrupt


class InProcessTransport:
    """Every participant in this process (:class:`bridge.local_bus.LocalBus`).

    Raises
    ------
    ScenarioError
        A participant refused its parameters.
    RunFailed
        A participant failed to start.
    """

    def __init__(self, scenario: Scenario, out_dir: Path, name: str, record: str = "", view: int = 0,
                 plot_format: str = DEFAULT_PLOT_FORMAT) -> None:
        self._bus = LocalBus(scenario, out_dir, record=record, view_port=view, plot_format=plot_format)
        self._step_us = scenario.step_us
        self._summary: dict | None = None
        try:
            self._bus.start()
        except ScenarioError:
            self.finish()
            raise
        except ParticipantFailed as exc:
            self.finish()
            raise RunFailed(str(exc)) from exc
        self._mounted: Mounted = next(m for m in self._bus.mounted if m.name == name)
        self.api: ApiParticipant = self._mounted.participant

    @property
    def steps(self) -> int:
        return self._bus.steps

    @property
    def ended(self) -> bool:
        return self._summary is not None or self._bus.ended

    def step(self) -> None:
        bus = self._bus
        try:
            bus.step()
        except ParticipantFailed as exc:
            self.finish()
            raise RunFailed(str(exc)) from exc
        self.api.observe(StepInfo(bus.steps, bus.steps * self._step_us, self._step_us),
                         self._mounted.router.inbox(bus.inbox))
        bus.pace()

    def finish(self) -> dict:
        if self._summary is None:
            self._summary = self._bus.finish(stopped_by_user=True).summary
        return self._summary


class ProcessTransport:
    """The multi-process bus, this process one participant of it (module docstring).

    Raises
    ------
    ScenarioError
        A participant refused its parameters (its process exited with code 2 before the
        first step), as on the in-process bus.
    RunFailed
        The run could not start (the launcher's or a participant's reason); it is torn down.
    """

    def __init__(self, scenario: Scenario, out_dir: Path, name: str, record: str = "", view: int = 0,
                 plot_format: str = DEFAULT_PLOT_FORMAT) -> None:
        self.scenario = scenario
        self.out_dir = Path(out_dir)
        self.name = name
        self._summary: dict | None = None
        self._tick: Tick | None = None  # the tick held: the next step's input
        self._stepper: TickStepper | None = None
        self._steps = 0  # steps computed, once the stepper is gone
        self._joined = contextlib.ExitStack()
        (self.out_dir / "logs").mkdir(parents=True, exist_ok=True)
        self._log: IO[bytes] = open(self.out_dir / "logs" / LAUNCHER_LOG, "wb")  # noqa: SIM115 - closed in finish
        self._launcher = subprocess.Popen(
            parent_death.command(os.getpid(), signal.SIGTERM, [sys.executable, "-m", "skyground.api_launcher"]),
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=self._log,
            # Its own process group, as the launcher gives each participant: the terminal's
            # Ctrl-C reaches the caller only, whose KeyboardInterrupt closes the run.
            process_group=0,
        )
        try:
            assert self._launcher.stdin is not None
            self._launcher.stdin.write(pickle.dumps((scenario, LaunchOptions(
                out_dir=self.out_dir, caller=name, record=record, view_port=view, plot_format=plot_format))))
            self._launcher.stdin.flush()
            config = self._config()
            part = self._joined.enter_context(joined(config, clock_handler=zenoh.handlers.RingChannel(CLOCK_RING)))
            self._mounted = part.participant
            self.api = part.participant.participant
            self._stepper = TickStepper(config, part.link, part.tail, on_poke=self._launcher_alive)
            self._tick = self._stepper.next_tick()
        except (BadParameters, RunAborted, BusError, OSError) as exc:
            why = self._failure(exc)
            if self._launcher.returncode == EXIT_BAD_INPUT:
                raise ScenarioError(f"{scenario.source}: {why}") from None
            raise RunFailed(why) from exc
        except BaseException:
            self.finish()
            raise
        self._observe()

    # -- the run ------------------------------------------------------------------------------
    @property
    def steps(self) -> int:
        return self._stepper.expected if self._stepper is not None else self._steps

    @property
    def ended(self) -> bool:
        return self._summary is not None or (self._tick is not None and self._tick.stop)

    def step(self) -> None:
        assert self._stepper is not None and self._tick is not None
        try:
            tick, self._tick = self._tick, None
            with _ctrl_c_after_the_step():
                self._stepper.answer(tick)
            self._tick = self._stepper.next_tick()
        except (RunAborted, BusError) as exc:
            raise RunFailed(self._failure(exc)) from exc
        self._observe()

    def _observe(self) -> None:
        """Show the API participant the input of the held tick's step."""
        assert self._tick is not None
        self.api.observe(self._tick.info, self._mounted.router.inbox(self._tick.messages))

    def _config(self) -> RunnerConfig:
        """The API participant's config, once the launcher wrote it (as for any external one)."""
        path = self.out_dir / "logs" / f"{self.name}.config.json"
        deadline = time.monotonic() + self.scenario.join_timeout_s
        while not path.exists():
            self._launcher_alive()
            if time.monotonic() > deadline:
                raise RunAborted(f"the launcher wrote no {path.name} within {self.scenario.join_timeout_s:g} s")
            time.sleep(0.02)
        return RunnerConfig.from_json(path.read_text())

    def _launcher_alive(self) -> None:
        code = self._launcher.poll()
        if code is not None:
            raise RunAborted(f"the run's launcher exited with code {code}")

    def _failure(self, exc: BaseException) -> str:
        """Tear the run down after ``exc``; why it failed: the launcher's own account (its
        ``run failed`` line, which adds the end of the failed participant's log), else
        ``summary.json``'s error, else ``exc`` and the end of ``logs/launcher.log``."""
        try:
            summary = self.finish()
        except RunFailed as no_summary:
            summary = {"error": f"{exc}; {no_summary}"}
        log_path = self.out_dir / "logs" / LAUNCHER_LOG
        lines = log_path.read_text(errors="replace").strip().splitlines()
        failed = [line.split(RUN_FAILED, 1)[1] for line in lines if line.startswith(RUN_FAILED)]
        if failed:
            return failed[-1]
        if summary.get("error"):
            return str(summary["error"])
        return f"{exc}{': ' + lines[-1] if lines else ''} (log: {log_path})"

    # -- the end ------------------------------------------------------------------------------
    def finish(self) -> dict:
        if self._summary is not None:
            return self._summary
        try:
            if self._stepper is not None and self._launcher.poll() is None:
                self._stop_at_step_boundary()
        except (RunAborted, BusError) as exc:  # the run failed meanwhile: torn down below
            log.warning("%s: the run ended without its stop: %s", self.out_dir, exc)
        finally:
            if self._stepper is not None:
                self._steps, self._stepper = self._stepper.expected, None
            try:
                self._joined.close()  # leave the bus: the session closes
            finally:
                self._reap()
        self._summary = self._read_summary()
        self._steps = self._summary.get("steps", self._steps)
        return self._summary

    def _stop_at_step_boundary(self) -> None:
        """Ask the launcher to stop (unless the stop tick is held), answer the ticks up to
        the stop tick, answer that one: every participant's summary, ``summary.json``."""
        assert self._stepper is not None
        if self._tick is None or not self._tick.stop:
            self._ask_stop()
            while self._tick is None or not self._tick.stop:
                if self._tick is not None:
                    tick, self._tick = self._tick, None
                    self._stepper.answer(tick)
                self._tick = self._stepper.next_tick()
        self._stepper.finish(self._tick)

    def _ask_stop(self) -> None:
        """End the launcher's standard input; wait (bounded) for its ``stopping``."""
        launcher = self._launcher
        assert launcher.stdin is not None and launcher.stdout is not None
        launcher.stdin.close()
        ready, _, _ = select.select([launcher.stdout], [], [], STOP_ANSWER_S)
        if not ready or launcher.stdout.readline().decode().strip() != STOPPING:
            raise RunAborted(f"the launcher did not acknowledge the stop within {STOP_ANSWER_S:g} s")

    def _reap(self) -> None:
        """Wait for the launcher to end the run and exit; terminate, then kill it, if it does
        not in time (its participants then get their parent-death SIGTERM)."""
        launcher = self._launcher
        for stream in (launcher.stdin, launcher.stdout):
            if stream is not None:
                with contextlib.suppress(OSError):
                    stream.close()
        try:
            launcher.wait(self.scenario.timeout_s + REAP_S)
        except subprocess.TimeoutExpired:
            log.warning("%s: the launcher did not exit in time: terminating it", self.out_dir)
            launcher.terminate()
            try:
                launcher.wait(5.0)
            except subprocess.TimeoutExpired:
                launcher.kill()
                launcher.wait()
        finally:
            self._log.close()

    def _read_summary(self) -> dict:
        """``summary.json``, which the launcher writes whatever happened, unless it was killed.

        Raises
        ------
        RunFailed
            There is none.
        """
        try:
            return json.loads((self.out_dir / SUMMARY_FILE).read_text())
        except (OSError, ValueError) as exc:
            raise RunFailed(f"the launcher left no readable {SUMMARY_FILE} in {self.out_dir}: {exc} "
                            f"(log: {self.out_dir / 'logs' / LAUNCHER_LOG})") from None
