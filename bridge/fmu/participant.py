"""The FMU participant: any FMI 2.0 (or 3.0) co-simulation FMU on the bus, by a mapping table.

Each bus step: the inputs of the table are read from the previous step's messages (a
field of ``state/<body>``, ``mocap/<body>`` or another FMU's ``fmu/<participant>``) and
set; ``fmi2DoStep`` runs ``substeps`` times over the step; the outputs of the table are
published on ``fmu/<name>`` (bridge.schemas.fmu) and written to ``<name>.csv``. An input
without a message yet keeps its start value, then its last value. docs/fmi.md.
"""

from __future__ import annotations

import dataclasses
import functools
from pathlib import Path

from bridge.fmu.description import (FmuFileError, FmuMappingError, check_type, check_unit, find_variable,
                                    read_description, settable_before_init, unsupported)
from bridge.fmu.instance import REAL_TYPES, FmuCallError, FmuInstance
from bridge.fmu.mapping import source
from bridge.params import ParamError, param
from bridge.participant import ParticipantContext, StepInfo
from bridge.schemas.fmu import FmuOutputs
from bridge.schemas.keys import fmu_key
from bridge.timeseries import TimeSeriesWriter


@dataclasses.dataclass(frozen=True)
class InputRow:
    """One FMU input fed from the bus."""

    variable: str = param(doc="the FMU's input variable (causality input)")
    key: str = param(doc="bus key: state/<body>, mocap/<body> or fmu/<participant>")
    field: str = param(doc="field of the key's schema, e.g. position[2]; an output name on fmu/<participant>")
    unit: str | None = param(None, doc="unit of the value (checked against the FMU's; default the schema's)")


@dataclasses.dataclass(frozen=True)
class OutputRow:
    """One FMU output published on fmu/<name>."""

    variable: str = param(doc="the FMU's output variable (causality output)")
    unit: str | None = param(None, doc="expected unit (checked against the FMU's)")


@dataclasses.dataclass(frozen=True)
class Params:
    """Scenario parameters of an FMU participant (docs/fmi.md)."""

    fmu: str = param(doc="the .fmu file (FMI 2.0 or 3.0 co-simulation), relative to the working directory")
    substeps: int = param(1, ge=1, doc="fmi2DoStep calls per bus step (h = step / substeps)")
    start: dict = param(default_factory=dict, doc="start values and parameters by variable name")
    inputs: tuple[InputRow, ...] = param((), doc="FMU inputs and the bus fields that feed them")
    outputs: tuple[OutputRow, ...] = param((), doc="FMU outputs to publish (default: every output)")
    timeseries: bool = param(True, doc="write <name>.csv")

    def __post_init__(self) -> None:
        plan(self)  # every check against modelDescription.xml, before step 0


@dataclasses.dataclass(frozen=True)
class Plan:
    """A mapping table checked against the FMU: variables, sources, output variables."""

    path: Path
    description: object
    inputs: tuple  # (ScalarVariable, Source)
    outputs: tuple  # ScalarVariable


def plan(p: Params) -> Plan:
    """Check ``p`` against the FMU's modelDescription; ParamError names the entry and variable."""
    try:
        description = read_description(p.fmu)
    except FmuFileError as exc:
        raise ParamError("fmu", str(exc)) from None
    label = f"FMU {Path(p.fmu).name!r}"
    try:
        path = "start"
        for name, value in p.start.items():
            path = f"start.{name}"
            var = find_variable(description, label, name, ("parameter", "structuralParameter", "input", "local",
                                                           "output", "calculatedParameter", "independent"),
                                "a start value")
            if not settable_before_init(var):
                raise FmuMappingError(f"{label}: variable {name!r} ({var.causality}, initial "
                                      f"{var.initial or 'calculated'}) takes no start value")
            check_type(label, var, type(value))
        inputs = []
        for i, row in enumerate(p.inputs):
            path = f"inputs[{i}].variable"
            var = find_variable(description, label, row.variable, ("input",), "an input row's variable")
            path = f"inputs[{i}].field"
            try:
                src = source(row.key, row.field)
            except ValueError as exc:
                raise FmuMappingError(str(exc)) from None
            path = f"inputs[{i}].variable"
            check_type(label, var, src.kind)
            check_unit(label, var, row.unit if row.unit is not None else src.unit)
            inputs.append((var, src))
        outputs = []
        for i, row in enumerate(p.outputs):
            path = f"outputs[{i}].variable"
            var = find_variable(description, label, row.variable, ("output",), "an output row's variable")
            if var.type == "String":
                raise FmuMappingError(f"{label}: output {row.variable!r} is a {var.type}; outputs are numbers")
            check_unit(label, var, row.unit)
            outputs.append(var)
        if not p.outputs:
            path = "outputs"
            outputs = [v for v in description.modelVariables if v.causality == "output"]
            refused = [f"{v.name!r} {unsupported(v) or 'is a String'}" for v in outputs
                       if unsupported(v) or v.type == "String"]
            if refused:  # the default is every output: none is dropped without a word
                scalar = "list the scalar ones to publish in `outputs`" if len(refused) < len(outputs) \
                    else "it has no scalar output to publish"
                raise FmuMappingError(f"{label}: no outputs table, and output {', '.join(refused)}; only "
                                      f"scalar numbers and Booleans are published (docs/fmi.md): {scalar}")
    except FmuMappingError as exc:
        raise ParamError(path, str(exc)) from None
    return Plan(Path(p.fmu), description, tuple(inputs), tuple(outputs))


class FmuParticipant:
    """An FMU stepped in lockstep (see the module docstring)."""

    def __init__(self, context: ParticipantContext) -> None:
        p = context.params
        self.context = context
        if context.step_us % p.substeps:
            raise ParamError("substeps", f"{p.substeps} does not divide the bus step of {context.step_us} µs")
        self.plan = plan(p)
        self.key = fmu_key(context.name)
        self.publishes = (self.key,)
        self.subscribes = {src.key: src.decoder for _, src in self.plan.inputs}
        self.names = tuple(v.name for v in self.plan.outputs)
        try:
            self.instance = FmuInstance(self.plan.path, self.plan.description, context.name, p.start)
        except FmuCallError as exc:  # before step 0: the FMU cannot run, as a bad parameter (exit 2)
            raise ParamError("fmu", str(exc)) from None
        self.real_inputs = [(var, src) for var, src in self.plan.inputs if var.type in REAL_TYPES]
        self.other_inputs = [(var, src) for var, src in self.plan.inputs if var.type not in REAL_TYPES]
        self.series = None
        if p.timeseries:
            try:
                # flushed every row: an FMU that crashes the process loses no row written before
                self.series = TimeSeriesWriter(Path(context.out_dir) / f"{context.name}.csv",
                                               ("t_s", *self.names), flush_every=1)
            except BaseException:
                self.instance.close()
                raise
        self.steps = 0
        self.last: tuple[float, ...] = ()

    def _pick(self, var, src, message) -> float:
        try:
            return src.pick(message)
        except KeyError as exc:  # another FMU's outputs, known only once they arrive
            raise self.instance.fail(f"input {var.name!r}: {src.key} has {exc.args[0]}") from None

    def _set_inputs(self, inbox) -> None:
        refs, values, names = [], [], []
        for var, src in self.real_inputs:
            message = inbox.latest(src.key, None)
            if message is not None:
                refs.append(var.valueReference)
                values.append(self._pick(var, src, message))
                names.append(var.name)
        self.instance.set_reals(refs, values, names)
        for var, src in self.other_inputs:
            message = inbox.latest(src.key, None)
            if message is not None:
                self.instance.set(var.name, self._pick(var, src, message))

    def step(self, info: StepInfo, inbox) -> None:
        self.instance.step = info.step
        self._set_inputs(inbox)
        n = self.context.params.substeps
        sub_us = info.dt_us // n
        for i in range(n):
            self.instance.do_step((info.t_us + i * sub_us) * 1e-6, sub_us * 1e-6)
        values = tuple(self.instance.get(self.plan.outputs))
        t_next = info.t_us + info.dt_us
        self.context.publish(self.key, FmuOutputs(t_next, self.names, values).encode())
        self.steps += 1
        self.last = values
        if self.series is not None:
            self.context.defer(functools.partial(self.series.write, (t_next * 1e-6, *values)))

    def finish(self, info: StepInfo, inbox) -> dict:
        d = self.plan.description
        return {"fmu": self.plan.path.name, "model_name": d.modelName, "fmi_version": d.fmiVersion,
                "steps": self.steps, "substeps": self.context.params.substeps,
                "final": dict(zip(self.names, self.last))}

    def close(self) -> None:
        self.instance.close()
        if self.series is not None:
            self.series.close()


def create(context: ParticipantContext) -> FmuParticipant:
    return FmuParticipant(context)
