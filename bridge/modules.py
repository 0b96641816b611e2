"""Participant modules: where a scenario's ``module = "..."`` is found, and loading it.

A participant's ``module`` is a dotted module name (``mission.takeoff_hold``,
``alt_alarm``) or a ``.py`` file (``alt_alarm.py``, ``lib/alarm.py``). It is looked for

a dotted name
    1. importable as is: the installed packages and ``PYTHONPATH``, the working directory
       excepted (however skyground was started);
    2. in the scenario file's folder;
    3. in the working directory.
a ``.py`` file
    relative to the scenario file's folder (or an absolute path).
with ``module_dir`` (absolute, or relative to the scenario file)
    in that folder only: the dotted name, or the ``.py`` path relative to it.

Installed packages come first so that skyground's own modules, and anything pip
installed, are what a scenario names wherever the scenario file lies: a folder called
``mission`` beside it shadows nothing. The scenario's folder comes next so that a scenario
and its participants travel together and run from any working directory; the working
directory last, as ``python -m`` would have it, whether skyground was started as
``skyground`` or as ``python -m skyground``.

A module found in a folder is imported from that folder, not by adding the folder to
``sys.path`` for good: the folder sits at the end of ``sys.path`` only while the module
executes, so its imports of its neighbours work and nothing installed is shadowed. Loaded
again from another folder (two scenarios in one Python process), a module of the same
name is imported afresh. A ``.py`` file is imported under a name made from its absolute
path (:func:`file_module_name`), the same in every process and never an installed
module's name.

:func:`locate` gives the folder a module was found in (``""``: importable as is). The
scenario keeps it (``ParticipantSpec.module_dir``), the multi-process runner is handed it
in its config, and the run folder's ``scenario.toml`` writes it as ``module_dir``, so the
participant process and a rerun from anywhere import the very file the check imported.
"""

from __future__ import annotations

import contextlib
import hashlib
import importlib
import importlib.machinery
import importlib.util
import os
import re
import sys
from collections.abc import Iterator
from importlib.machinery import ModuleSpec
from pathlib import Path
from types import ModuleType

from bridge.params import ParamError

FILE_SUFFIX = ".py"
_FILE_MODULE_PREFIX = "skyground_user_"


class ModuleNotFound(ValueError):
    """No participant module where its name says; the message names every place looked in."""


def is_file_module(module: str) -> bool:
    """Whether ``module`` names a ``.py`` file rather than a dotted module name."""
    return module.endswith(FILE_SUFFIX)


def file_module_name(path: Path) -> str:
    """The module name a ``.py`` participant is imported under: its stem and a digest of
    its absolute path, so every process gives the same file the same name."""
    path = Path(os.path.abspath(path))
    digest = hashlib.sha256(str(path).encode()).hexdigest()[:12]
    stem = re.sub(r"\W", "_", path.stem)
    return f"{_FILE_MODULE_PREFIX}{stem}_{digest}"


def locate(module: str, scenario_dir: Path, module_dir: str = "") -> str:
    """The absolute folder ``module`` is found in, or ``""`` when it is importable as is.

    Parameters
    ----------
    module : str
        A dotted module name or a ``.py`` path, as the scenario writes it.
    scenario_dir : Path
        The scenario file's folder (relative paths and ``module_dir`` start there).
    module_dir : str, optional
        The folder to look in, and only there (the scenario's ``module_dir``).

    Raises
    ------
    ModuleNotFound
        The module is in none of the places of the module docstring (all named).
    """
    scenario_dir = Path(os.path.abspath(scenario_dir))
    if module_dir:
        folder = Path(os.path.abspath(scenario_dir / module_dir))
        if not folder.is_dir():
            raise ModuleNotFound(f"module_dir {folder}: no such folder")
        if is_file_module(module):
            if not (folder / module).is_file():
                raise ModuleNotFound(f"no file {folder / module} (module_dir {folder})")
        else:
            _check_name(module)
            _refuse_shadowing(module, folder)
            if not _in_folder(module, folder):
                raise ModuleNotFound(f"no module named {module!r} in {folder} (module_dir)")
        return str(folder)
    if is_file_module(module):
        path = Path(module)
        if not (scenario_dir / path).is_file():
            raise ModuleNotFound(f"no file {Path(os.path.abspath(scenario_dir / path))} "
                                 f"(a .py module is relative to the scenario's folder)")
        return "" if path.is_absolute() else str(scenario_dir)
    _check_name(module)
    top, _, rest = module.partition(".")
    installed = _installed_spec(top)
    if installed is not None:
        if rest and not _has_submodule(module):
            raise ModuleNotFound(
                f"no module named {module!r}: {top!r} is installed ({_place(installed)}) and has no "
                f"{rest!r} (a package of that name beside the scenario or in the working directory "
                f"cannot extend it: rename yours)")
        return ""
    cwd = Path.cwd()
    for folder in dict.fromkeys((scenario_dir, cwd)):
        if _in_folder(module, folder):
            return str(folder)
    places = ["the installed packages and PYTHONPATH"]
    if scenario_dir == cwd:
        places.append(f"{scenario_dir} (the scenario's folder and the working directory)")
    else:
        places += [f"{scenario_dir} (the scenario's folder)", f"{cwd} (the working directory)"]
    raise ModuleNotFound(f"no module named {module!r} (looked in: {'; '.join(places)})")


def load_participant_module(module: str, module_dir: str = "") -> ModuleType:
    """Import the participant module ``module`` from the folder :func:`locate` gave.

    Parameters
    ----------
    module : str
        A dotted module name or a ``.py`` path, as the scenario writes it.
    module_dir : str, optional
        The absolute folder it was found in; ``""``: importable as is (a relative ``.py``
        path is then taken from the working directory).

    Raises
    ------
    ModuleNotFound
        Not where ``module_dir`` says (a folder changed since the check).
    Exception
        Whatever the module's own code raises while it is imported.
    """
    if is_file_module(module):
        return _load_file(Path(module_dir or ".") / module)
    if not module_dir:
        return importlib.import_module(module)
    return _load_from_folder(module, Path(module_dir))


def wrapped_module(name: str) -> ModuleType:
    """The participant module a wrapper participant mounts (its ``module`` parameter).

    Raises
    ------
    bridge.params.ParamError
        At ``module``: it cannot be imported, or it has no ``create()``.
    """
    try:
        module = importlib.import_module(name)
    except ImportError as exc:
        raise ParamError("module", f"cannot import {name!r}: {exc}") from None
    if not callable(getattr(module, "create", None)):
        raise ParamError("module", f"{name!r} is not a participant module (no create())")
    return module


def _check_name(module: str) -> None:
    if not all(part.isidentifier() for part in module.split(".")):
        raise ModuleNotFound(f"{module!r} is neither a module name (identifiers joined by dots) "
                             f"nor a {FILE_SUFFIX} file")


def _installed_spec(top: str) -> ModuleSpec | None:
    """The spec the import system gives the top-level ``top`` with the working directory
    left out of ``sys.path``; ``sys.modules`` is not consulted (a module loaded from a
    folder earlier is not thereby installed)."""
    cwd = os.getcwd()
    search = [entry for entry in sys.path if os.path.abspath(entry or ".") != cwd]
    for finder in sys.meta_path:
        find_spec = getattr(finder, "find_spec", None)
        if find_spec is None:
            continue
        spec = find_spec(top, search if finder is importlib.machinery.PathFinder else None)
        if spec is not None:
            return spec
    return None


def _has_submodule(module: str) -> bool:
    """Whether dotted ``module`` exists (imports its parent packages, as any import would)."""
    try:
        return importlib.util.find_spec(module) is not None
    except ModuleNotFoundError:  # a parent package in the middle is missing
        return False


def _in_folder(module: str, folder: Path) -> bool:
    """Whether ``folder`` holds ``module`` (a module or package, then its submodules),
    found without executing any of it."""
    spec = None
    search: list[str] | None = [str(folder)]
    parts = module.split(".")
    importlib.invalidate_caches()  # a file written since the last look at this folder
    for depth in range(1, len(parts) + 1):
        if search is None:  # a module, not a package: no submodules
            return False
        spec = importlib.machinery.PathFinder.find_spec(".".join(parts[:depth]), search)
        if spec is None:
            return False
        locations = spec.submodule_search_locations
        search = list(locations) if locations is not None else None
    return spec is not None


def _refuse_shadowing(module: str, folder: Path) -> None:
    """A ``module_dir`` may not hold a package that is also installed: importing it would
    replace the installed one for the whole process."""
    top = module.partition(".")[0]
    installed = _installed_spec(top)
    mine = importlib.machinery.PathFinder.find_spec(top, [str(folder)])
    if installed is not None and mine is not None and not _same_place(installed, mine):
        raise ModuleNotFound(f"{top!r} in {folder} (module_dir) has the name of the installed "
                             f"{_place(installed)}: rename yours")


def _place(spec: ModuleSpec) -> str:
    locations = spec.submodule_search_locations
    return str(list(locations)[0]) if locations else str(spec.origin)


def _same_place(a: ModuleSpec | None, b: ModuleSpec) -> bool:
    if a is None:
        return False
    return os.path.realpath(_place(a)) == os.path.realpath(_place(b))


@contextlib.contextmanager
def _importing_from(folder: Path) -> Iterator[None]:
    """``folder`` at the end of ``sys.path`` while a module of it executes."""
    entry = str(folder)
    added = entry not in sys.path
    if added:
        sys.path.append(entry)
    try:
        yield
    finally:
        if added and entry in sys.path:
            sys.path.remove(entry)


def _load_from_folder(module: str, folder: Path) -> ModuleType:
    top = module.partition(".")[0]
    importlib.invalidate_caches()
    spec = importlib.machinery.PathFinder.find_spec(top, [str(folder)])
    if spec is None or spec.loader is None:
        raise ModuleNotFound(f"no module named {module!r} in {folder}")
    cached = sys.modules.get(top)
    with _importing_from(folder):
        if cached is None or not _same_place(getattr(cached, "__spec__", None), spec):
            for name in [n for n in sys.modules if n == top or n.startswith(f"{top}.")]:
                del sys.modules[name]  # another folder's module of this name: import this one
            _execute(top, spec)
        return importlib.import_module(module)


def _load_file(path: Path) -> ModuleType:
    path = Path(os.path.abspath(path))
    name = file_module_name(path)
    if name in sys.modules:
        return sys.modules[name]
    if not path.is_file():
        raise ModuleNotFound(f"no file {path}")
    spec = importlib.util.spec_from_file_location(name, path)
    if spec is None or spec.loader is None:
        raise ModuleNotFound(f"{path}: not a Python module")
    with _importing_from(path.parent):
        return _execute(name, spec)


def _execute(name: str, spec: ModuleSpec) -> ModuleType:
    """Create and run the module of ``spec`` as ``sys.modules[name]`` (registered first, as
    the import system does, so dataclasses and its own imports find it)."""
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    try:
        spec.loader.exec_module(module)  # type: ignore[union-attr]  # checked by the callers
    except BaseException:
        sys.modules.pop(name, None)
        raise
    return module
