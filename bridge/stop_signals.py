"""SIGINT, SIGTERM and SIGHUP during a multi-process run: a stop at a step boundary.

Docker, systemd, Slurm and ``timeout`` stop with SIGTERM, a closed terminal sends SIGHUP,
a user presses Ctrl-C. :class:`LaunchStops` is the launcher's handler of all three from
the first line of :func:`bridge.launcher.launch` to its return: the first signal asks the
coordinator to stop (at the next step, under a grant at its horizon: summaries collected,
children stopped, ``summary.json`` written); a signal before the coordinator exists stops
it as soon as it does; later signals change nothing, so a stop is never cut short where
its outputs are still being written. A participant that does not answer the stop is
named after ``bus.timeout_s`` like any other hang. The in-process bus has its own
handler (:meth:`bridge.local_bus.LocalBus.stop_signal`).
"""

from __future__ import annotations

import contextlib
import signal
import sys
import threading
from collections.abc import Callable, Iterator
from typing import Protocol

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


def stopped_while_starting(signum: int, frame: object = None) -> None:
    """Handler while the command imports its modules and reads its arguments (nothing has
    run): one line, exit 1."""
    print(f"skyground: stopped by {signal.Signals(signum).name} while starting", file=sys.stderr)
    raise SystemExit(1)


class Stoppable(Protocol):
    def request_stop(self) -> None: ...


@contextlib.contextmanager
def handling(handler: Callable[[int, object], None], restore: bool = True) -> Iterator[None]:
    """``handler`` for every stop signal inside the block, the previous ones after it
    (``restore``; without, the handlers in place at its end stay); in a thread other than
    the main one (where Python cannot set handlers) nothing."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {sig: signal.signal(sig, handler) for sig in STOP_SIGNALS}
    try:
        yield
    finally:
        if restore:
            for sig, old in previous.items():
                signal.signal(sig, old)


class LaunchStops:
    """The launcher's stop-signal handler (see the module docstring).

    Attributes
    ----------
    stopped_by : str or None
        The first stop signal received before the run's end, ``"SIGTERM"`` say.
    """

    def __init__(self) -> None:
        self.stopped_by: str | None = None
        self._target: Stoppable | None = None
        self._over = False
        self._caller_stopped = False

    def __call__(self, signum: int, frame: object = None) -> None:
        if self._over or self.stopped_by is not None:
            return
        self.stopped_by = signal.Signals(signum).name
        if self._target is not None:
            self._target.request_stop()

    def attach(self, target: Stoppable) -> None:
        """Stop ``target`` (the coordinator) on a signal; at once if one came already."""
        self._target = target
        if self.stopped_by is not None or self._caller_stopped:
            target.request_stop()

    def caller_stop(self) -> None:
        """The Python caller that steps the run closes it (:mod:`skyground.api_launcher`,
        from its own thread): stop at the next step boundary like a signal, but as the
        caller's own stop, so :attr:`stopped_by` stays None. Thread-safe with :meth:`attach`
        (the flag is set before the target is read, the target before the flag)."""
        self._caller_stopped = True
        target = self._target
        if target is not None and not self._over:
            target.request_stop()

    def run_over(self) -> None:
        """The coordinator returned: a signal from now on stops nothing."""
        self._over = True
