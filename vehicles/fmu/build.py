"""Build the project's vehicles as FMI 2.0 co-simulation FMUs with pythonfmu.

``build_vehicle("quadrotor", out_dir)`` packs ``vehicles/fmu/skyground_quadrotor.py`` (the
project's own step function behind FMI variables) and completes the modelDescription
pythonfmu writes: pythonfmu 0.7.0 leaves ``ModelStructure/InitialUnknowns`` empty, which
FMI 2.0 (Sec. 2.2.8) and ``fmpy.validation`` require to list every output whose initial
value is calculated; :func:`complete_initial_unknowns` adds them. pythonfmu has no unit
attribute either: :func:`add_units` declares the unit of every Real variable whose name
ends in a unit suffix (``_m``, ``_m_s``, ``_rad_s``, ``_n`` ...), so that a mapping table
is unit-checked against these FMUs as against any other.
"""

from __future__ import annotations

import shutil
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

VEHICLES = {
    "quadrotor": "skyground_quadrotor.py",
    "rover": "skyground_rover.py",
}


class BuildError(RuntimeError):
    """The FMU could not be built (pythonfmu missing, bad output folder)."""


def script_path(vehicle: str) -> Path:
    """The pythonfmu slave script of ``vehicle``."""
    return Path(__file__).parent / VEHICLES[vehicle]


# variable name suffix -> FMI unit, longest suffix first
UNIT_SUFFIXES = (("_m_s2", "m/s2"), ("_rad_s", "rad/s"), ("_m_s", "m/s"), ("_n_s", "N.s"),
                 ("_rad", "rad"), ("_kg", "kg"), ("_hz", "Hz"), ("_m", "m"), ("_n", "N"), ("_s", "s"))


def add_units(root: ET.Element) -> None:
    """Declare units of Real variables from their name suffix, with UnitDefinitions."""
    used = []
    for var in root.find("ModelVariables"):
        real = var.find("Real")
        if real is None:
            continue
        name = var.get("name")
        unit = next((u for suffix, u in UNIT_SUFFIXES if name.endswith(suffix)), None)
        if unit is not None:
            real.set("unit", unit)
            if unit not in used:
                used.append(unit)
    if used and root.find("UnitDefinitions") is None:
        definitions = ET.Element("UnitDefinitions")
        for unit in used:
            ET.SubElement(definitions, "Unit", name=unit)
        after = list(root).index(root.find("CoSimulation")) + 1
        root.insert(after, definitions)


def complete_initial_unknowns(xml: bytes) -> bytes:
    """``modelDescription.xml`` with InitialUnknowns listing every output not ``initial="exact"``,
    and units (:func:`add_units`)."""
    root = ET.fromstring(xml)
    add_units(root)
    variables = root.find("ModelVariables")
    structure = root.find("ModelStructure")
    unknowns = structure.find("InitialUnknowns")
    if unknowns is None:
        unknowns = ET.SubElement(structure, "InitialUnknowns")
    listed = {u.get("index") for u in unknowns}
    for index, var in enumerate(variables, start=1):
        calculated = var.get("causality") == "output" and var.get("initial", "calculated") != "exact"
        if calculated and str(index) not in listed:
            ET.SubElement(unknowns, "Unknown", index=str(index))
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def build_vehicle(vehicle: str, out_dir: Path) -> Path:
    """Build the FMU of ``vehicle`` (``quadrotor`` or ``rover``) into ``out_dir``; its path."""
    try:
        from pythonfmu.builder import FmuBuilder
    except ImportError as exc:
        raise BuildError(f"pythonfmu is not installed ({exc}); pip install pythonfmu") from None
    out_dir = Path(out_dir)
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise BuildError(f"cannot create {out_dir}: {exc.strerror}") from None
    with tempfile.TemporaryDirectory(prefix="skyground-fmu-") as tmp:
        raw = FmuBuilder.build_FMU(script_path(vehicle), dest=tmp)
        target = out_dir / raw.name
        with zipfile.ZipFile(raw) as src, zipfile.ZipFile(target.with_suffix(".tmp"), "w",
                                                          zipfile.ZIP_DEFLATED) as dst:
            for item in src.infolist():
                data = src.read(item)
                if item.filename == "modelDescription.xml":
                    data = complete_initial_unknowns(data)
                dst.writestr(item, data)
        shutil.move(target.with_suffix(".tmp"), target)
    return target
