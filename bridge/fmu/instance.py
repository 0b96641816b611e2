"""One running FMI 2.0 co-simulation instance (fmpy), with errors that name the FMU and call.

:class:`FmuInstance` extracts the FMU into a temporary folder, instantiates it, sets start
values, runs initialization and steps it; ``close`` terminates and frees it and removes
the folder on every exit path. A status of Error, Discard or Fatal from any call raises
:class:`FmuCallError` with one line: the FMU, the call (and variable), the bus step. An FMU
that crashes the process (SIGSEGV in its code) ends the run as any crashed participant
does: the coordinator names the participant, the signal and the step.
"""

from __future__ import annotations

import shutil
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path

from fmpy import extract
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave
from fmpy.model_description import ModelDescription, ScalarVariable

from bridge.runner.config import RunAborted


_STATUS = {1: "fmi2Warning", 2: "fmi2Discard", 3: "fmi2Error", 4: "fmi2Fatal", 5: "fmi2Pending"}


class FmuCallError(RunAborted):
    """An FMI call returned Error, Discard or Fatal (the run ends with this one line)."""


class FmuInstance:
    """An instantiated, initialized FMU (see the module docstring).

    Parameters
    ----------
    path : Path
        The .fmu file.
    description : ModelDescription
        Its modelDescription (bridge.fmu.description.read_description).
    instance_name : str
        The FMI instance name (the participant's name).
    start : mapping of str to value
        Start values and parameters set before initialization, by variable name.
    start_time : float
        Start of the experiment, s.
    """

    def __init__(self, path: Path, description: ModelDescription, instance_name: str,
                 start: Mapping[str, object] = (), start_time: float = 0.0) -> None:
        self.label = f"FMU {Path(path).name!r}"
        self.description = description
        self.variables = {v.name: v for v in description.modelVariables}
        self.step = -1  # the bus step being computed, for messages; -1 before step 0
        self._dir = tempfile.mkdtemp(prefix="skyground-fmu-")
        self._fmu = None
        self._instantiated = False
        try:
            extract(str(path), unzipdir=self._dir)
            self._fmu = FMU2Slave(guid=description.guid, unzipDirectory=self._dir,
                                  modelIdentifier=description.coSimulation.modelIdentifier,
                                  instanceName=instance_name)
            self._call("fmi2Instantiate", self._fmu.instantiate)
            self._instantiated = True
            self._call("fmi2SetupExperiment", self._fmu.setupExperiment, startTime=start_time)
            for name, value in dict(start).items():
                self.set(name, value)
            self._call("fmi2EnterInitializationMode", self._fmu.enterInitializationMode)
            self._call("fmi2ExitInitializationMode", self._fmu.exitInitializationMode)
        except BaseException:
            self.close()
            raise

    def fail(self, reason: str) -> FmuCallError:
        """The one-line error of ``reason`` at the current step."""
        return FmuCallError(f"{self.label}: {reason} {self._where()}")

    def _where(self) -> str:
        return "before step 0" if self.step < 0 else f"at step {self.step}"

    def _call(self, what: str, function, *args, **kwargs):
        try:
            return function(*args, **kwargs)
        except FMICallException as exc:
            status = _STATUS.get(getattr(exc, "status", None), f"status {getattr(exc, 'status', '?')}")
            raise FmuCallError(f"{self.label}: {what} returned {status} {self._where()}") from None
        except OSError as exc:  # a shared library that cannot load, a missing symbol
            raise FmuCallError(f"{self.label}: {what} failed {self._where()}: {exc}") from None
        except Exception as exc:  # fmpy's own checks (e.g. instantiate returning NULL)
            raise FmuCallError(f"{self.label}: {what} failed {self._where()}: {exc}") from None

    def set(self, name: str, value) -> None:
        var = self.variables[name]
        setter = {"Real": self._fmu.setReal, "Integer": self._fmu.setInteger,
                  "Enumeration": self._fmu.setInteger, "Boolean": self._fmu.setBoolean,
                  "String": self._fmu.setString}[var.type]
        cast = {"Real": float, "Integer": int, "Enumeration": int, "Boolean": bool,
                "String": lambda s: str(s).encode()}[var.type]
        self._call(f"fmi2Set{var.type} {name!r}", setter, [var.valueReference], [cast(value)])

    def set_reals(self, refs: Sequence[int], values: Sequence[float], names: Sequence[str]) -> None:
        """Set several Real inputs in one call (``names`` only for the message)."""
        if refs:
            self._call(f"fmi2SetReal {', '.join(map(repr, names))}", self._fmu.setReal, refs, values)

    def get(self, variables: Sequence[ScalarVariable]) -> list[float]:
        """The values of ``variables`` (Integer and Boolean as float), in order."""
        out = []
        for var in variables:
            getter = {"Real": self._fmu.getReal, "Integer": self._fmu.getInteger,
                      "Enumeration": self._fmu.getInteger, "Boolean": self._fmu.getBoolean}[var.type]
            out.append(float(self._call(f"fmi2Get{var.type} {var.name!r}", getter, [var.valueReference])[0]))
        return out

    def get_real_refs(self, refs: Sequence[int]) -> list[float]:
        return self._call("fmi2GetReal", self._fmu.getReal, refs)

    def get_boolean_refs(self, refs: Sequence[int]) -> list[bool]:
        return self._call("fmi2GetBoolean", self._fmu.getBoolean, refs)

    def get_integer_refs(self, refs: Sequence[int]) -> list[int]:
        return self._call("fmi2GetInteger", self._fmu.getInteger, refs)

    def set_booleans(self, refs: Sequence[int], values: Sequence[bool]) -> None:
        self._call("fmi2SetBoolean", self._fmu.setBoolean, refs, values)

    def do_step(self, t_s: float, h_s: float) -> None:
        self._call(f"fmi2DoStep(t={t_s!r} s, h={h_s!r} s)", self._fmu.doStep,
                   currentCommunicationPoint=t_s, communicationStepSize=h_s)

    def close(self) -> None:
        """Terminate and free the instance, remove the extracted files (idempotent)."""
        fmu, self._fmu = self._fmu, None
        if fmu is not None:
            if self._instantiated:
                try:
                    fmu.terminate()
                except FMICallException:  # an instance in Error may refuse; free it anyway
                    pass
                fmu.freeInstance()  # unloads the library too
            else:
                fmu.freeLibrary()
        if self._dir is not None:
            shutil.rmtree(self._dir, ignore_errors=True)
            self._dir = None

    def __enter__(self) -> FmuInstance:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
