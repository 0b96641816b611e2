"""An FMU's modelDescription.xml, read with fmpy, and the checks a mapping table needs.

Everything here runs before step 0 (from the participant's ``Params``), so a wrong file,
an unknown variable, a wrong causality or type is one line and exit 2, naming the FMU and
the variable.
"""

from __future__ import annotations

import zipfile
from pathlib import Path

from fmpy.model_description import ModelDescription, ScalarVariable, read_model_description

from bridge.params import nearest

# schema field unit spellings the FMI unit strings may use for the same unit
_UNIT_ALIASES = {"m/s2": "m/s^2", "m.s-2": "m/s^2", "m.s-1": "m/s", "rad.s-1": "rad/s", "1": ""}


class FmuFileError(ValueError):
    """The FMU file cannot be used: missing, not an FMU, an unsupported FMI kind."""


class FmuMappingError(ValueError):
    """A mapping table entry does not fit the FMU's modelDescription."""


def normalize_unit(unit: str | None) -> str | None:
    if unit is None:
        return None
    unit = unit.strip().replace(" ", "")
    return _UNIT_ALIASES.get(unit, unit)


def read_description(path: str | Path) -> ModelDescription:
    """The modelDescription of the FMI 2.0 co-simulation FMU at ``path``.

    Raises
    ------
    FmuFileError
        Missing file, not a zip, a modelDescription fmpy cannot read, no co-simulation
        interface, an FMI version this participant does not run.
    """
    path = Path(path)
    label = f"FMU {str(path)!r}"
    if not path.is_file():
        raise FmuFileError(f"{label}: no such file")
    if not zipfile.is_zipfile(path):
        raise FmuFileError(f"{label}: not an FMU (not a zip archive)")
    try:
        description = read_model_description(str(path), validate=True)
    except KeyError:
        raise FmuFileError(f"{label}: no modelDescription.xml in the archive") from None
    except Exception as exc:  # fmpy raises lxml, schema and plain exceptions for a bad file
        reason = " ".join(str(exc).split()) or type(exc).__name__
        raise FmuFileError(f"{label}: bad modelDescription.xml: {reason[:300]}") from None
    if description.fmiVersion != "2.0" and not description.fmiVersion.startswith("3."):
        raise FmuFileError(f"{label}: FMI {description.fmiVersion} is not supported "
                           "(FMI 2.0 and 3.0 co-simulation, docs/fmi.md)")
    if description.coSimulation is None:
        raise FmuFileError(f"{label}: no co-simulation interface (model exchange is not supported)")
    return description


def variable_unit(var: ScalarVariable) -> str | None:
    """The unit the modelDescription declares for ``var`` (its own or its type's), or None."""
    unit = var.unit or (var.declaredType.unit if var.declaredType is not None else None)
    return normalize_unit(unit) if unit else None


def find_variable(description: ModelDescription, label: str, name: str, causalities: tuple[str, ...],
                  role: str) -> ScalarVariable:
    """The variable ``name`` of causality in ``causalities``; :class:`FmuMappingError` if not."""
    by_name = {v.name: v for v in description.modelVariables}
    var = by_name.get(name)
    if var is None:
        hint = nearest(name, by_name)
        if "did you mean" not in hint and len(by_name) > 12:
            hint = f" (it has {len(by_name)}: `skyground fmu check` lists them)"
        raise FmuMappingError(f"{label} has no variable {name!r}{hint}")
    if var.dimensions or var.type in ("Clock", "Binary"):
        kind = "an array" if var.dimensions else f"a {var.type}"
        raise FmuMappingError(f"{label}: variable {name!r} is {kind}; only scalar numbers and "
                              "Booleans are supported (docs/fmi.md)")
    if var.causality not in causalities:
        raise FmuMappingError(f"{label}: variable {name!r} has causality {var.causality!r}; "
                              f"{role} must be {' or '.join(causalities)}")
    return var


def check_type(label: str, var: ScalarVariable, python_type: type) -> None:
    """Refuse a variable whose FMI type cannot carry values of ``python_type``."""
    reals = ("Real", "Float64", "Float32")
    integers = ("Integer", "Enumeration", "Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32", "Int64", "UInt64")
    allowed = {float: reals, int: integers + reals, bool: ("Boolean",), str: ("String",)}[python_type]
    if var.type not in allowed:
        raise FmuMappingError(f"{label}: variable {var.name!r} is {var.type}, "
                              f"cannot take a {python_type.__name__} value")


def check_unit(label: str, var: ScalarVariable, expected: str | None) -> None:
    """Refuse a variable whose declared unit differs from ``expected`` (both known)."""
    declared = variable_unit(var)
    expected = normalize_unit(expected)
    if declared is not None and expected is not None and declared != expected:
        raise FmuMappingError(f"{label}: variable {var.name!r} is in {declared!r}, "
                              f"the mapping gives {expected!r}")


def settable_before_init(var: ScalarVariable) -> bool:
    """Whether FMI 2.0 allows a start value for ``var`` (parameters, inputs, exact/approx)."""
    return (var.causality in ("parameter", "structuralParameter", "input") or var.initial in ("exact", "approx")) \
        and var.variability != "constant"
