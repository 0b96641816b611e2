"""The in-process bus: a scenario's participants stepped in one process, same delivery rule.

``skyground run SCENARIO --in-process`` runs the very participant objects the
multi-process bus runs, created the same way (:func:`bridge.participant.create_context`,
:class:`bridge.participant.Mounted`), with the lockstep contract of the coordinator: the
messages every participant publishes during step ``k`` reach every subscriber at step
``k + 1``, grouped by sender (sorted by name), each sender's in publication order; the
stop step hands the last step's messages to ``finish``. Outputs are byte-identical to a
multi-process run of the same scenario and seed (tests/test_local_bus.py checks it).

The run comes in pieces, which :meth:`LocalBus.run` is built from and the Python API
(``skyground.open``) drives one by one: :meth:`LocalBus.start` mounts everyone,
:meth:`LocalBus.step` computes one step (:meth:`LocalBus.pace` keeps ``rtf``),
:meth:`LocalBus.finish` finishes, closes and writes ``summary.json``.

What it is for: fast sweeps (no process start-up, no zenoh), a debugger with breakpoints
in any participant, and unit tests of several participants together. What it is not: a
way to attach observers or ground tools from other processes (there is no zenoh session),
or to run participants on other hosts.

Stops: :meth:`LocalBus.stop_signal` is the handler of SIGINT, SIGTERM and SIGHUP (the
``skyground`` command installs it). The first signal ends the run at the next step
boundary: the step in progress completes with its deferred work (CSV rows, tlogs), then
every participant finishes there, as at the end of the duration. A later signal while
the participants compute a step gives that step up as a whole: what it queued is
dropped and they finish at the last whole step. Either way every file holds exactly the
steps ``summary.json`` reports.
"""

from __future__ import annotations

import logging
import signal
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from bridge.barrier import BarrierMode
from bridge.figure_files import DEFAULT_PLOT_FORMAT
from bridge.inbox import Fanout
from bridge.modules import load_participant_module
from bridge.params import ParamError
from bridge.participant import Mounted, StepInfo, create_context
from bridge.provenance import write_scenario
from bridge.runner.config import RunAborted
from bridge.scenario import Scenario, ScenarioError
from bridge.schemas.clock import RUNNER_SUMMARY_KEY, Message
from bridge.summary import build_summary, cpu_report, peak_rss_mb, write_summary

if TYPE_CHECKING:
    from bridge.recording import RunTap

log = logging.getLogger(__name__)
IN_PROCESS_MODE = BarrierMode.IN_PROCESS


class StopSignal(KeyboardInterrupt):
    """A stop signal turned into an interrupt: of a step in progress (a second signal,
    :meth:`LocalBus.stop_signal`), or of the command before its run started."""

    def __init__(self, signal_name: str) -> None:
        super().__init__(signal_name)
        self.signal_name = signal_name


class ParticipantFailed(RuntimeError):
    """A participant raised; ``step`` is the step it was computing."""

    def __init__(self, name: str, step: int, exc: BaseException) -> None:
        # a RunAborted is a participant ending the run on purpose with its own one-line
        # reason (an FMU returning Error): that line, without a traceback, as on the bus
        reason = str(exc) if isinstance(exc, RunAborted) else repr(exc)
        super().__init__(f"participant {name!r} failed at step {step}: {reason}")
        self.name, self.step = name, step
        self.traceback_wanted = not isinstance(exc, RunAborted)


@dataclass(frozen=True)
class LocalOutcome:
    """What an in-process run produced.

    Attributes
    ----------
    summary : dict
        What was written to ``summary.json``.
    error : str or None
        Why the run stopped early, or None.
    steps : int
        Steps completed.
    """

    summary: dict
    error: str | None
    steps: int


class LocalBus:
    """The participants of ``scenario`` in this process (see the module docstring).

    Parameters
    ----------
    scenario : Scenario
        A validated scenario; external participants cannot join an in-process run.
    out_dir : Path
        Output folder (created); participants write their files here.
    record : str
        ``"mcap"``: every message into ``run.mcap`` too (:mod:`bridge.recording`).
    view_port : int
        Serve the run to Foxglove on this port (``--view``, :mod:`bridge.live_view`); 0: no.
    pace_rtf : float, optional
        Pace at this real-time factor instead of the scenario's (``--view``: real time); not
        written into ``scenario.toml``.
    plot_format : str
        File type of the participants' figures (:mod:`bridge.figure_files`).
    """

    def __init__(self, scenario: Scenario, out_dir: Path, record: str = "", view_port: int = 0,
                 pace_rtf: float | None = None, plot_format: str = DEFAULT_PLOT_FORMAT) -> None:
        external = [p.name for p in scenario.participants if p.external]
        if external:
            raise ScenarioError(f"{scenario.source}: {', '.join(external)}: external participants "
                                "cannot join an in-process run")
        self.scenario = scenario
        self.out_dir = Path(out_dir)
        self.mounted: list[Mounted] = []
        self.fanout = Fanout([])  # routes a step's messages to the mounted participants
        self.record = record  # "mcap": every message into run.mcap (bridge.recording)
        self.view_port = view_port  # serve the run to Foxglove on this port (bridge.live_view); 0: no
        self.rtf = scenario.rtf if pace_rtf is None else pace_rtf
        self.plot_format = plot_format
        self.recorder: RunTap | None = None
        self.cpu_ns = {spec.name: 0 for spec in scenario.participants}
        self.deferred_ns = dict(self.cpu_ns)
        self.stop_requested: str | None = None  # the first stop signal's name
        self._computing = False  # participants are in step(): a later signal may give it up
        self._gave_up = False  # a step was given up (at most one interrupt is raised)
        self.steps = 0  # steps computed
        self.inbox: list[Message] = []  # the last step's messages: every participant's next input
        self.error: str | None = None  # why the run ended early (a participant failed or refused)
        self._started = self._loop_start = time.perf_counter()

    def stop_signal(self, signum: int, frame: object = None) -> None:
        """Signal handler: stop at the next step boundary; a later signal gives up the step
        in progress (see the module docstring).

        Raises
        ------
        StopSignal
            Only on a later signal, only while the participants compute a step, and once:
            so the interrupt lands inside :meth:`_step_all`, never in deferred work,
            ``finish``, ``close`` or the writing of ``summary.json``.
        """
        if self.stop_requested is None:
            self.stop_requested = signal.Signals(signum).name
        elif self._computing and not self._gave_up:
            self._gave_up = True
            raise StopSignal(signal.Signals(signum).name)

    def _mount(self) -> None:
        scenario = self.scenario
        names = tuple(p.name for p in scenario.participants)
        for spec in scenario.participants:
            module = load_participant_module(spec.module, spec.module_dir)
            try:
                context = create_context(module, spec.name, spec.params, seed=scenario.seed,
                                         step_us=scenario.step_us, out_dir=self.out_dir,
                                         scenario=scenario.name, participants=names,
                                         plot_format=self.plot_format)
                self.mounted.append(Mounted(module, context))
            except (ParamError, ValueError, TypeError, KeyError, OSError) as exc:
                # as the runner's exit 2: the participant refused its parameters
                raise ScenarioError(f"{scenario.source}: participant {spec.name!r} cannot start "
                                    f"with these parameters: {exc}") from None
            except Exception as exc:  # as the runner's exit 1: a participant that fails to start
                raise ParticipantFailed(spec.name, 0, exc) from exc
        self.fanout = Fanout([mounted.router for mounted in self.mounted])

    def _step_all(self, info: StepInfo, inbox: list[Message]) -> list[Message]:
        """Step every participant on ``inbox``; return the step's messages in delivery order."""
        published: dict[str, list[Message]] = {}
        cpu = time.thread_time_ns
        self._computing = True
        try:
            for mounted, routed in zip(self.mounted, self.fanout.split(inbox), strict=True):
                name = mounted.name
                t0 = cpu()
                try:
                    mounted.step_routed(info, routed)
                except Exception as exc:
                    raise ParticipantFailed(name, info.step, exc) from exc
                self.cpu_ns[name] += cpu() - t0
                published[name] = [Message(name, seq, key, payload)
                                   for seq, key, payload in mounted.context.take_published()]
        finally:
            self._computing = False
        # the step is whole from here on: its file output runs even when a stop is requested
        if self.recorder is not None:
            self.recorder.record(info.t_us, inbox)
        for mounted in self.mounted:  # file output, after every step of this tick, as on the bus
            t0 = cpu()
            try:
                mounted.context.run_deferred()
            except Exception as exc:
                raise ParticipantFailed(mounted.name, info.step, exc) from exc
            self.deferred_ns[mounted.name] += cpu() - t0
        return [message for name in sorted(published) for message in published[name]]

    def _finish_all(self, info: StepInfo, inbox: list[Message]) -> dict[str, dict]:
        summaries = {}
        if self.recorder is not None:
            self.recorder.record(info.t_us, inbox)
        for mounted, routed in zip(self.mounted, self.fanout.split(inbox), strict=True):
            try:
                summary = mounted.finish_routed(info, routed)
                mounted.context.run_deferred()
                mounted.context.take_published()  # nobody steps after the stop
            except Exception as exc:
                raise ParticipantFailed(mounted.name, info.step, exc) from exc
            summary[RUNNER_SUMMARY_KEY] = {"cpu": {**cpu_report(
                info.step, self.cpu_ns[mounted.name], self.deferred_ns[mounted.name]),
                "max_rss_mb": peak_rss_mb()}}  # of the one process they all run in
            summaries[mounted.name] = summary
        return summaries

    # -- the run in pieces: start(), step() and pace() as often as wanted, finish() ------------
    def start(self) -> None:
        """Create the output folder (``scenario.toml``, the recorder) and mount every participant.

        Raises
        ------
        ScenarioError
            A participant refused its parameters, or the live view's port is taken.
        ParticipantFailed
            A participant failed to start.

        After a raise, :meth:`finish` still writes ``summary.json`` (with the error) and
        closes what was mounted.
        """
        self._started = self._loop_start = time.perf_counter()
        self.out_dir.mkdir(parents=True, exist_ok=True)
        write_scenario(self.out_dir, self.scenario)
        try:
            if self.record or self.view_port:
                self._tap()
            self._mount()
        except (ParticipantFailed, ScenarioError) as exc:
            self.error = str(exc)
            raise
        self._loop_start = time.perf_counter()

    def _tap(self) -> None:
        from bridge.live_view import ViewUnavailable  # here: a run that is not tapped never loads them
        from bridge.recording import RunTap, run_epoch_us

        try:
            self.recorder = RunTap(self.out_dir, self.record, self.view_port,
                                   run_epoch_us([p.params for p in self.scenario.participants]))
        except ViewUnavailable as exc:
            raise ScenarioError(str(exc)) from None

    @property
    def ended(self) -> bool:
        """Whether no further step is due: the duration is run, a stop was asked, or a
        participant failed."""
        total = self.scenario.steps
        run_out = total is not None and self.steps >= total
        return run_out or self.stop_requested is not None or self.error is not None

    def step(self) -> StepInfo:
        """Compute the next step; :attr:`inbox` then holds its messages (the next step's input).

        Returns
        -------
        StepInfo
            The step computed.

        Raises
        ------
        ParticipantFailed
            A participant raised (the run is over: :meth:`finish` next).
        KeyboardInterrupt
            A later stop signal or Ctrl-C during the step: the step is given up as a whole
            (what it queued is dropped) and the run stops at the last whole step.
        """
        info = StepInfo(self.steps, self.steps * self.scenario.step_us, self.scenario.step_us)
        try:
            self.inbox = self._step_all(info, self.inbox)
        except KeyboardInterrupt:  # a later stop signal, or Ctrl-C without stop_signal
            for mounted in self.mounted:  # give the partial step up as a whole
                mounted.context.drop_step()
            self.stop_requested = self.stop_requested or "SIGINT"
            raise
        except ParticipantFailed as exc:
            self.error = str(exc)
            raise
        self.steps += 1
        return info

    def pace(self) -> None:
        """With ``rtf > 0``, sleep until step ``k`` ends no earlier than ``k dt / rtf`` after the start."""
        rtf = self.rtf
        if rtf > 0:
            lag = self._loop_start + self.steps * self.scenario.step_us * 1e-6 / rtf - time.perf_counter()
            if lag > 0:
                time.sleep(lag)

    def finish(self, stopped_by_user: bool = False) -> LocalOutcome:
        """Finish every participant at the last whole step, close everyone, write ``summary.json``.

        Parameters
        ----------
        stopped_by_user : bool
            The caller ends the run before its duration on purpose (the Python API's
            ``close``): the summary says ``stopped_by_user`` as after Ctrl-C.
        """
        scenario, k = self.scenario, self.steps
        loop_s = time.perf_counter() - self._loop_start
        total = scenario.steps
        early = total is None or k < total
        stopped_by = self.stop_requested if early else None  # a signal after the last step stops nothing
        summaries: dict[str, dict] = {}
        try:
            if self.error is None:
                summaries = self._finish_all(StepInfo(k, k * scenario.step_us, scenario.step_us), self.inbox)
        except ParticipantFailed as exc:
            log.error("%s", exc, exc_info=exc.__cause__ if exc.traceback_wanted else None)
            self.error = str(exc)
        finally:
            if self.recorder is not None:
                self.recorder.close()
            for mounted in self.mounted:
                try:
                    mounted.close()
                except Exception:  # one participant's close must not keep the others open
                    log.exception("closing %s failed", mounted.name)
            user = stopped_by is not None or (stopped_by_user and early and self.error is None)
            summary = build_summary(scenario, steps=k, wall_s=time.perf_counter() - self._started, loop_s=loop_s,
                                    summaries=summaries, error=self.error, stopped_by_user=user,
                                    barrier={"mode": IN_PROCESS_MODE}, stopped_by=stopped_by)
            write_summary(self.out_dir, summary)
        return LocalOutcome(summary, self.error, k)

    def run(self, progress: Callable[[int, float], None] | None = None) -> LocalOutcome:
        """Run to the scenario's duration (or a stop, :meth:`stop_signal`); write
        ``summary.json``; close everyone.

        Parameters
        ----------
        progress : callable, optional
            Called as ``progress(step, wall_s)`` after every step.
        """
        refused = None
        try:
            self.start()
            while not self.ended:
                self.step()
                if progress is not None:
                    progress(self.steps, time.perf_counter() - self._loop_start)
                self.pace()
        except KeyboardInterrupt:  # a given-up step, or Ctrl-C while mounting or pacing
            self.stop_requested = self.stop_requested or "SIGINT"
        except ParticipantFailed as exc:
            log.error("%s", exc, exc_info=exc.__cause__ if exc.traceback_wanted else None)
        except ScenarioError as exc:  # a participant refused to start: summary.json says so too
            refused = exc
        outcome = self.finish()
        if refused is not None:
            raise refused
        return outcome


def run_in_process(scenario: Scenario, out_dir: Path,
                   progress: Callable[[int, float], None] | None = None, record: str = "",
                   plot_format: str = DEFAULT_PLOT_FORMAT) -> LocalOutcome:
    """Run ``scenario`` on the in-process bus into ``out_dir`` (``record="mcap"``: also run.mcap;
    ``plot_format``: the figures' file type)."""
    return LocalBus(scenario, out_dir, record, plot_format=plot_format).run(progress)
