"""Die with the parent: Linux's parent-death signal for the processes skyground starts.

A process killed with SIGKILL (the OOM killer, a batch system's time limit, ``kill -9``)
cannot stop its children. So every child that must not outlive its parent asks the kernel
for a signal when the parent dies (``prctl(PR_SET_PDEATHSIG)``): a participant runner of
its launcher (:mod:`bridge.launcher`, SIGTERM), a trial of ``skyground trials``
(:mod:`bridge.trials`, SIGKILL). Both start their child through this module's command,
which makes the request before the child imports anything and then becomes the child
(``exec``: same process id, process group and open files)::

    python -m bridge.parent_death PARENT_PID SIGNAL COMMAND...

The request is made in the child, after ``exec``, not in ``Popen(preexec_fn=...)``: code
between ``fork`` and ``exec`` is unsafe in a parent with threads (both parents have them:
numpy's OpenBLAS pool, zenoh's runtime), and skipping it keeps ``Popen`` on its fast
``vfork`` path. The command costs about 25 ms of interpreter start-up per child.

The request cannot race with the parent's death: if the parent died before it took
effect, this process has been handed to another parent (init, or a subreaper), which
:func:`die_with_parent` sees by comparing ``getppid()`` with the parent the caller names,
and then sends itself the signal the kernel would have sent (as prctl(2) advises).

The signal comes when the *thread* that started the child ends (prctl(2)): start
children from a thread that lives as long as the parent, e.g. the main thread.
"""

from __future__ import annotations

import ctypes
import logging
import os
import signal
import sys

log = logging.getLogger(__name__)

PR_SET_PDEATHSIG = 1  # <linux/prctl.h>


def die_with_parent(sig: int, parent_pid: int | None = None) -> bool:
    """Have the kernel send ``sig`` to this process when its parent dies.

    Parameters
    ----------
    sig : int
        The signal: SIGKILL to die at once, SIGTERM to let the process clean up.
    parent_pid : int or None
        The process id of the parent, as the parent knew it (``os.getpid()`` there, passed
        to the child). If this process's parent is another one by the time the request took
        effect, the parent is already gone and ``sig`` is sent now. None: not checked (a
        process started by hand or by a container runtime).

    Returns
    -------
    bool
        Whether the kernel took the request (False off Linux or if ``prctl`` fails).
    """
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        failed = libc.prctl(PR_SET_PDEATHSIG, int(sig), 0, 0, 0) != 0
    except (OSError, AttributeError):
        failed = True
    if failed:
        log.debug("prctl(PR_SET_PDEATHSIG) unavailable: %s", os.strerror(ctypes.get_errno()))
        return False
    if parent_pid is not None and os.getppid() != parent_pid:
        os.kill(os.getpid(), sig)  # the parent died before the request: as if it had just died
    return True


def command(parent_pid: int, sig: signal.Signals, argv: list[str]) -> list[str]:
    """``argv`` started so that it gets ``sig`` when process ``parent_pid`` dies (see the module)."""
    return [sys.executable, "-m", "bridge.parent_death", str(parent_pid), sig.name, *argv]


def main(argv: list[str]) -> int:
    """``PARENT_PID SIGNAL COMMAND...``: request the signal, then become COMMAND."""
    if len(argv) < 3 or not argv[0].isdigit() or argv[1] not in signal.Signals.__members__:
        print("usage: python -m bridge.parent_death PARENT_PID SIGNAL COMMAND...", file=sys.stderr)
        return 2
    die_with_parent(signal.Signals[argv[1]], int(argv[0]))
    os.execv(argv[2], argv[2:])  # does not return


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
