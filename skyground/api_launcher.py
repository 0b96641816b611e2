"""The launcher process of a run driven from Python on the multi-process bus.

:func:`skyground.open` with ``in_process=False`` starts ``python -m skyground.api_launcher``
(through :mod:`bridge.parent_death`, so it gets SIGTERM if the caller's process dies) and
writes it the pickled ``(Scenario, LaunchOptions)`` of the run on standard input. This
process then does what ``skyground run`` does, :func:`bridge.launcher.launch`: the
coordinator here, every participant as a process of its own, except the API participant
(``LaunchOptions.caller``): it is joined like an external one, by the caller's process over
zenoh, its dones have no timeout (the caller decides when a step ends), and the run uses
the tick barrier.

Standard input stays open while the caller holds the run. Its end, when the caller closes
the run early or its process dies, stops the run at the next step boundary
(:meth:`bridge.stop_signals.LaunchStops.caller_stop`), after which this process writes one
line ``stopping`` on standard output, so the caller knows the coordinator will send the
stop tick next. Standard error is the run's ``logs/launcher.log``.
"""

from __future__ import annotations

import logging
import os
import pickle
import sys
import threading
from typing import TextIO

from bridge.launcher import LaunchOptions, launch
from bridge.scenario import Scenario
from bridge.stop_signals import LaunchStops

STOPPING = "stopping"
"""The line that says the caller's stop is asked."""
RUN_FAILED = "skyground: run failed: "
"""How the line of a failed run's error begins on standard error (as ``skyground run`` says it)."""


def _stop_when_caller_leaves(stops: LaunchStops, caller_fd: int, answer: TextIO) -> None:
    """Read file descriptor ``caller_fd`` to its end, then stop the run and say so on ``answer``.

    The descriptor, not ``sys.stdin``'s buffered reader: this daemon thread is still
    blocked in the read when a failed run makes the process exit, and a buffered reader's
    lock held at interpreter shutdown aborts the process."""
    while os.read(caller_fd, 4096):
        pass
    stops.caller_stop()
    try:
        answer.write(STOPPING + "\n")
        answer.flush()
    except BrokenPipeError:  # the caller is gone: nobody to tell, nor at the exit's flush
        os.dup2(os.open(os.devnull, os.O_WRONLY), answer.fileno())


def main() -> int:
    """Launch the run of the request on standard input; its exit code (``bridge.exit_codes``)."""
    logging.basicConfig(level=os.environ.get("SKYGROUND_LOG", "WARNING"),
                        format="%(asctime)s %(name)s %(levelname)s %(message)s")
    scenario, options = pickle.load(sys.stdin.buffer)
    if not isinstance(scenario, Scenario) or not isinstance(options, LaunchOptions):
        print("skyground.api_launcher: standard input is not a (Scenario, LaunchOptions) pickle", file=sys.stderr)
        return 2
    stops = LaunchStops()
    threading.Thread(target=_stop_when_caller_leaves, args=(stops, sys.stdin.fileno(), sys.stdout),
                     name="caller-stop", daemon=True).start()
    outcome = launch(scenario, options, stops)
    if outcome.error:
        print(f"{RUN_FAILED}{outcome.error}", file=sys.stderr)
    return outcome.exit_code


if __name__ == "__main__":
    sys.exit(main())
