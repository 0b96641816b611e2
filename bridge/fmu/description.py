"""An FMU's modelDescription.xml, read with fmpy, and the checks a mapping table needs.

Everything here runs before step 0 (from the participant's ``Params``), so a wrong file,
an unknown variable, a wrong causality or type is one line and exit 2, naming the FMU and
the variable.
"""

from __future__ import annotations

import zipfile
from pathlib import Path

import fmpy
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


def read_description(path: str | Path, binary: bool = True) -> ModelDescription:
    """The modelDescription of the FMI 2.0 co-simulation FMU at ``path``.

    ``binary=False`` skips :func:`check_binary` (``skyground fmu check`` reports it apart).

    Raises
    ------
    FmuFileError
        Missing file, not a zip, a modelDescription fmpy cannot read, no co-simulation
        interface (model exchange or scheduled execution only), an FMI version this
        participant does not run, no shared library for this machine's platform.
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
        raise FmuFileError(f"{label}: {_missing_interface(description)}")
    if binary:
        check_binary(path, description, label)
    return description


def _missing_interface(description: ModelDescription) -> str:
    """Why an FMU without a co-simulation interface cannot be stepped on the bus."""
    if description.scheduledExecution is not None:
        return ("scheduled execution only (FMI 3.0 clocks that a scheduler activates); this bus steps "
                "co-simulation FMUs with fmi3DoStep and has no scheduler, so it is not supported (docs/fmi.md)")
    if description.modelExchange is not None:
        return ("model exchange only, no co-simulation interface (model exchange is not supported: the bus "
                "has no solver to integrate it; export the model as co-simulation from its tool)")
    return "no co-simulation interface (docs/fmi.md)"


def binary_member(description: ModelDescription) -> str:
    """The archive member fmpy loads on this machine, e.g. ``binaries/linux64/Model.so``."""
    folder = fmpy.platform if description.fmiVersion == "2.0" else fmpy.platform_tuple
    return f"binaries/{folder}/{description.coSimulation.modelIdentifier}{fmpy.sharedLibraryExtension}"


def check_binary(path: Path, description: ModelDescription, label: str) -> None:
    """Refuse an FMU without the shared library this machine needs (FmuFileError)."""
    member = binary_member(description)
    with zipfile.ZipFile(path) as archive:
        names = archive.namelist()
    if member in names:
        return
    folders = sorted({name.split("/")[1] for name in names
                      if name.startswith("binaries/") and name.count("/") >= 2 and not name.endswith("/")})
    has = f"it has binaries for {', '.join(folders)}" if folders else "it has no binaries"
    if any(name.startswith("sources/") for name in names):
        has += ", and C sources: `python -m fmpy compile` builds the binary from them"
    raise FmuFileError(f"{label}: no binary for this platform ({member} is not in the archive; {has})")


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
    reason = unsupported(var)
    if reason:
        raise FmuMappingError(f"{label}: variable {name!r} {reason}; only scalar numbers and "
                              "Booleans are supported (docs/fmi.md)")
    if var.causality not in causalities:
        raise FmuMappingError(f"{label}: variable {name!r} has causality {var.causality!r}; "
                              f"{role} must be {' or '.join(causalities)}")
    return var


def unsupported(var: ScalarVariable) -> str:
    """Why the participant cannot exchange ``var`` with the bus ("" if it can)."""
    if var.dimensions:
        return "is an array"
    if var.type in ("Clock", "Binary"):
        return f"is a {var.type}"
    if var.clocks:
        return "is clocked (it changes only in FMI 3.0 event mode, which this bus does not use)"
    return ""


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
