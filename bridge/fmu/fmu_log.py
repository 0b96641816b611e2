"""What an FMU says through its FMI logger callback, kept to explain a failing call.

fmpy's default callbacks print an FMU's messages to standard output, where they are lost
among the run's lines or, on the multi-process bus, end in the participant's log without
a connection to the error. :class:`FmuLog` gives the FMU callbacks (FMI 2.0 and 3.0) that
send every message to :mod:`logging` (a Warning as a warning) and keep the last
Warning-or-worse ones, so the one line of a failing call can quote the FMU's own reason
(a Reference-FMU refusing a wrong instantiationToken says so there, and only there).
"""

from __future__ import annotations

import collections
import itertools
import logging
import weakref
from ctypes import byref

from fmpy import calloc, free
from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions,
                       fmi2CallbackLoggerTYPE)

log = logging.getLogger(__name__)
_STATUS_NAMES = ("OK", "Warning", "Discard", "Error", "Fatal", "Pending")
_KEPT = 5  # the last messages worth quoting


# fmpy's FMI 2.0 printf proxy (fmpy.logging.addLoggerProxy) keeps ONE Python logger for the
# process, the last one given: so there is one, alive as long as the process, which hands a
# message to the FmuLog of the instance whose componentEnvironment the FMU passes back.
_LOGS: weakref.WeakValueDictionary[int, FmuLog] = weakref.WeakValueDictionary()
_ENVIRONMENTS = itertools.count(1)


def _dispatch(environment, instance_name, status, category, message) -> None:
    target = _LOGS.get(environment or 0)
    if target is not None:
        target.record(status, category, message)
    else:
        log.info("an FMU instance %r logged: %s", _text(instance_name), _text(message))


_FMI2_LOGGER = fmi2CallbackLoggerTYPE(_dispatch)


def _text(value) -> str:
    if isinstance(value, bytes):
        value = value.decode("utf-8", errors="replace")
    return " ".join(str(value or "").split())


class FmuLog:
    """The logger callbacks of one FMU instance and the messages it logged.

    Parameters
    ----------
    label : str
        How log records name the FMU (``FMU 'Model.fmu'``).
    """

    def __init__(self, label: str) -> None:
        self.label = label
        self.messages: collections.deque[str] = collections.deque(maxlen=_KEPT)  # Warning or worse
        self.count = 0  # messages kept so far, the dropped ones included
        self._callbacks = None  # kept alive while the FMU may call them

    def record(self, status: int, category, message) -> None:
        """Log one FMU message; keep it if it is a Warning or worse."""
        name = _STATUS_NAMES[status] if 0 <= status < len(_STATUS_NAMES) else str(status)
        text = _text(message)
        # a Warning is news; Discard, Error and Fatal come with a failing call whose line quotes them
        level = logging.WARNING if status == 1 else logging.DEBUG if status == 0 else logging.INFO
        log.log(level, "%s logged [%s] %s: %s", self.label, name, _text(category), text)
        if status > 0 and text:
            self.messages.append(text)
            self.count += 1

    def since(self, count: int) -> str:
        """The messages kept once ``count`` had been, as a clause of a one-line error ("" if none)."""
        new = list(self.messages)[len(self.messages) - min(self.count - count, len(self.messages)):]
        return f"; the FMU logged: {' | '.join(new)[:300]}" if new else ""

    def fmi2_callbacks(self) -> fmi2CallbackFunctions:
        """FMI 2.0 callbacks (fmpy's memory functions, this logger behind fmpy's printf proxy)."""
        from fmpy.logging import addLoggerProxy

        environment = next(_ENVIRONMENTS)
        _LOGS[environment] = self
        callbacks = fmi2CallbackFunctions()
        callbacks.logger = _FMI2_LOGGER
        callbacks.componentEnvironment = environment
        callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        addLoggerProxy(byref(callbacks))
        self._callbacks = callbacks
        return callbacks

    def fmi3_logger(self):
        """The FMI 3.0 ``logMessage`` callback (fmpy wraps and keeps it)."""
        return lambda environment, status, category, message: self.record(status, category, message)
