"""One running FMI co-simulation instance (fmpy), with errors that name the FMU and call.

:class:`FmuInstance` extracts the FMU into a temporary folder, instantiates it, sets start
values, runs initialization and steps it; ``close`` terminates and frees it and removes
the folder on every exit path. FMI 2.0 (``FMU2Slave``) and FMI 3.0 co-simulation without
event mode (``FMU3Slave``: scalar variables, no clocks) take the same calls here. A status
of Error, Discard or Fatal from any call, or an FMI 3.0 doStep asking to terminate, raises
:class:`FmuCallError` with one line: the FMU, the call (and variable), the bus step, and
what the FMU logged with it (:mod:`bridge.fmu.fmu_log`); so does a shared library that
cannot be loaded, named as the archive member, never as the temporary folder. An
FMU that crashes the process (SIGSEGV in its code) ends the run as any crashed
participant does: the coordinator names the participant, the signal and the step.
"""

from __future__ import annotations

import shutil
import tempfile
import zipfile
from collections.abc import Mapping, Sequence
from pathlib import Path

from fmpy import extract
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave
from fmpy.model_description import ModelDescription, ScalarVariable

from bridge.fmu.description import binary_member
from bridge.fmu.fmu_log import FmuLog
from bridge.runner.config import RunAborted

REAL_TYPES = ("Real", "Float64")  # set and got in one call per step
_INTEGER_TYPES = ("Integer", "Enumeration", "Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32",
                  "Int64", "UInt64")
_STATUS = {1: "Warning", 2: "Discard", 3: "Error", 4: "Fatal", 5: "Pending"}


class FmuCallError(RunAborted):
    """An FMI call returned Error, Discard or Fatal (the run ends with this one line)."""


def _accessor(version: str, type_name: str) -> str:
    """The fmpy method suffix for values of ``type_name`` (``Real``, ``Float64``, ``Int32``...)."""
    if version == "2":
        return "Integer" if type_name == "Enumeration" else type_name
    return "Int64" if type_name == "Enumeration" else type_name


def _cast(type_name: str, version: str):
    if type_name in ("Real", "Float64", "Float32"):
        return float
    if type_name in _INTEGER_TYPES:
        return int
    if type_name == "Boolean":
        return bool
    return (lambda s: str(s).encode()) if version == "2" else str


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
        self.version = description.fmiVersion[0]  # "2" or "3"
        self.variables = {v.name: v for v in description.modelVariables}
        self.step = -1  # the bus step being computed, for messages; -1 before step 0
        self.log = FmuLog(self.label)
        self._dir = tempfile.mkdtemp(prefix="skyground-fmu-")
        self._fmu = None
        self._instantiated = False
        try:
            self._load(path, instance_name)
            callbacks = ({"callbacks": self.log.fmi2_callbacks()} if self.version == "2"
                         else {"logMessage": self.log.fmi3_logger()})
            self._call(self._name("Instantiate"), self._fmu.instantiate, **callbacks)
            self._instantiated = True
            if self.version == "2":
                self._call("fmi2SetupExperiment", self._fmu.setupExperiment, startTime=start_time)
            for name, value in dict(start).items():
                self.set(name, value)
            self._call(self._name("EnterInitializationMode"), self._fmu.enterInitializationMode,
                       **({} if self.version == "2" else {"startTime": start_time}))
            self._call(self._name("ExitInitializationMode"), self._fmu.exitInitializationMode)
        except BaseException:
            self.close()
            raise

    def _load(self, path: Path, instance_name: str) -> None:
        """Extract the FMU and load its shared library (a one-line FmuCallError if it cannot)."""
        try:
            extract(str(path), unzipdir=self._dir)
        except (OSError, zipfile.BadZipFile) as exc:
            raise self.fail(f"cannot be extracted: {exc}") from None
        slave = FMU2Slave if self.version == "2" else FMU3Slave
        try:
            self._fmu = slave(guid=self.description.guid, unzipDirectory=self._dir,
                              modelIdentifier=self.description.coSimulation.modelIdentifier,
                              instanceName=instance_name)
        except Exception as exc:  # fmpy raises plain Exception (no file, dlopen), AttributeError (a missing function)
            raise self.fail(f"cannot load {binary_member(self.description)}: {self._reason(exc)}") from None

    def _reason(self, exc: BaseException) -> str:
        """``exc`` as one line, paths inside the extracted folder given as archive members."""
        text = " ".join(str(exc).split()) or type(exc).__name__
        if self._dir is not None:
            text = text.replace(str(Path(self._dir).resolve()) + "/", "").replace(self._dir + "/", "")
        return text

    def _name(self, call: str) -> str:
        if call == "Instantiate" and self.version == "3":
            return "fmi3InstantiateCoSimulation"
        return f"fmi{self.version}{call}"

    def fail(self, reason: str, logged: str = "") -> FmuCallError:
        """The one-line error of ``reason`` at the current step (``logged``: what the FMU said)."""
        return FmuCallError(f"{self.label}: {reason} {self._where()}{logged}")

    def _where(self) -> str:
        return "before step 0" if self.step < 0 else f"at step {self.step}"

    def _call(self, what: str, function, *args, **kwargs):
        logged = self.log.count
        try:
            return function(*args, **kwargs)
        except FMICallException as exc:
            status = getattr(exc, "status", None)
            label = f"fmi{self.version}{_STATUS[status]}" if status in _STATUS else f"status {status}"
            raise self.fail(f"{what} returned {label}", self.log.since(logged)) from None
        except Exception as exc:  # fmpy's own checks: a NULL instance, a wrong argument
            if what == self._name("Instantiate") and str(exc).startswith("Failed to instantiate"):
                reason = ("returned NULL: the FMU refused to instantiate (a GUID or instantiationToken that "
                          "does not match its binary, missing resources)")
            else:
                reason = f"failed: {self._reason(exc)}"
            raise self.fail(f"{what} {reason}", self.log.since(logged)) from None

    def set(self, name: str, value) -> None:
        var = self.variables[name]
        method = _accessor(self.version, var.type)
        self._call(f"fmi{self.version}Set{method} {name!r}", getattr(self._fmu, f"set{method}"),
                   [var.valueReference], [_cast(var.type, self.version)(value)])

    def set_reals(self, refs: Sequence[int], values: Sequence[float], names: Sequence[str]) -> None:
        """Set several Real (FMI 3.0: Float64) inputs in one call (``names`` for the message)."""
        if refs:
            method = "Real" if self.version == "2" else "Float64"
            self._call(f"fmi{self.version}Set{method} {', '.join(map(repr, names))}",
                       getattr(self._fmu, f"set{method}"), refs, values)

    def get(self, variables: Sequence[ScalarVariable]) -> list[float]:
        """The values of ``variables`` (Integer and Boolean as float), in order."""
        out = []
        for var in variables:
            method = _accessor(self.version, var.type)
            value = self._call(f"fmi{self.version}Get{method} {var.name!r}", getattr(self._fmu, f"get{method}"),
                               [var.valueReference])
            out.append(float(value[0]))
        return out

    def get_real_refs(self, refs: Sequence[int]) -> list[float]:
        return self._call(f"fmi{self.version}GetReal", self._fmu.getReal, refs)

    def get_boolean_refs(self, refs: Sequence[int]) -> list[bool]:
        return self._call(f"fmi{self.version}GetBoolean", self._fmu.getBoolean, refs)

    def get_integer_refs(self, refs: Sequence[int]) -> list[int]:
        return self._call(f"fmi{self.version}GetInteger", self._fmu.getInteger, refs)

    def set_booleans(self, refs: Sequence[int], values: Sequence[bool]) -> None:
        self._call(f"fmi{self.version}SetBoolean", self._fmu.setBoolean, refs, values)

    def do_step(self, t_s: float, h_s: float) -> None:
        what = f"fmi{self.version}DoStep(t={t_s!r} s, h={h_s!r} s)"
        result = self._call(what, self._fmu.doStep, currentCommunicationPoint=t_s, communicationStepSize=h_s)
        if self.version == "3" and result[1]:  # terminateSimulation
            raise self.fail(f"{what} asked to terminate the simulation")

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
