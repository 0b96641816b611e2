"""Imports run downward only: skyground -> mission -> vehicles, channel -> bridge.

Read from the source: every ``import`` and ``from ... import`` of every module, also
those inside functions (a lazy import is as much an arrow as one at the top), and every
``importlib.import_module("...")`` of a literal name; not those under ``if
TYPE_CHECKING:``, which never run. ``from package import name`` counts as an import of
``package.name`` where that is a module, else of ``package``.
"""

from __future__ import annotations

import ast
import graphlib
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
PACKAGES = ("bridge", "vehicles", "channel", "mission", "skyground")
MISSIONS = ("lift", "relays", "datamule", "coalition", "team")
# what each package may import besides itself
BELOW = {"bridge": set(), "vehicles": {"bridge"}, "channel": {"bridge"},
         "mission": {"bridge", "vehicles", "channel"}, "skyground": {"bridge", "vehicles", "channel", "mission"}}


def _module_name(path: Path, root: Path = REPO) -> str:
    parts = path.relative_to(root).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _all_modules(root: Path = REPO, tops: tuple[str, ...] = PACKAGES) -> dict[str, Path]:
    return {_module_name(path, root): path for top in tops for path in sorted((root / top).rglob("*.py"))}


def _nodes(tree: ast.AST):
    """The nodes of ``tree`` outside ``if TYPE_CHECKING:`` blocks."""
    for node in ast.iter_child_nodes(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            yield from (n for child in node.orelse for n in [child, *_nodes(child)])
            continue
        yield node
        yield from _nodes(node)


def _imported(path: Path, name: str, modules: dict[str, Path]) -> set[str]:
    """The project modules the module ``name`` (file ``path``) imports."""
    package = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
    found = set()
    for node in _nodes(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                base = ".".join(package[:len(package) - node.level + 1] + ([base] if base else []))
            for alias in node.names:
                found.add(f"{base}.{alias.name}" if f"{base}.{alias.name}" in modules else base)
        elif isinstance(node, ast.Call) and isinstance(node.func, (ast.Attribute, ast.Name)) \
                and getattr(node.func, "attr", getattr(node.func, "id", None)) == "import_module" \
                and node.args and isinstance(node.args[0], ast.Constant):
            found.add(str(node.args[0].value))
    resolved = set()
    for dotted in found:  # the longest prefix that is a project module (a name inside it)
        parts = dotted.split(".")
        hit = next((".".join(parts[:k]) for k in range(len(parts), 0, -1) if ".".join(parts[:k]) in modules), None)
        if hit is not None and hit != name:
            resolved.add(hit)
    return resolved


def _graph(root: Path = REPO, tops: tuple[str, ...] = PACKAGES) -> dict[str, set[str]]:
    modules = _all_modules(root, tops)
    return {name: _imported(path, name, modules) for name, path in modules.items()}


GRAPH = _graph()


def _offenders(prefix: str, forbidden: tuple[str, ...]) -> list[str]:
    return [f"{module} imports {target}" for module, targets in GRAPH.items()
            if module == prefix or module.startswith(prefix + ".")
            for target in sorted(targets) if any(target == f or target.startswith(f + ".") for f in forbidden)]


def test_the_reader_sees_lazy_relative_and_by_name_imports_and_skips_type_checking(tmp_path):
    """A reader that missed a kind of import would let every rule below pass."""
    for name in ("pkg/__init__.py", "pkg/sub.py", "pkg/other.py", "pkg/typed.py", "up/__init__.py", "up/cli.py"):
        (tmp_path / name).parent.mkdir(exist_ok=True)
        (tmp_path / name).write_text("")
    (tmp_path / "pkg" / "sub.py").write_text(
        "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    import pkg.typed\n"
        "def f():\n    from . import other\n    importlib.import_module('up.cli')\n")
    (tmp_path / "pkg" / "other.py").write_text("from pkg import sub\n")
    graph = _graph(tmp_path, ("pkg", "up"))
    assert graph["pkg.sub"] == {"pkg.other", "up.cli"} and graph["pkg.other"] == {"pkg.sub"}
    with pytest.raises(graphlib.CycleError):
        tuple(graphlib.TopologicalSorter(graph).static_order())


def test_the_bus_floor_imports_nothing_above_it():
    assert _offenders("bridge", ("vehicles", "channel", "mission", "skyground")) == []


@pytest.mark.parametrize("top", ["vehicles", "channel"])
def test_vehicles_and_channel_import_no_mission_nor_the_application(top):
    assert _offenders(top, ("mission", "skyground")) == []


@pytest.mark.parametrize("name", MISSIONS)
def test_a_mission_imports_no_other_mission(name):
    others = tuple(f"mission.{other}" for other in MISSIONS if other != name)
    assert _offenders(f"mission.{name}", others) == []


@pytest.mark.parametrize("top", [p for p in PACKAGES if p != "skyground"])
def test_only_the_application_and_the_tests_import_skyground(top):
    assert _offenders(top, ("skyground",)) == []


def test_every_package_imports_only_itself_and_the_floors_below():
    upward = [f"{module} imports {target}" for module, targets in GRAPH.items() for target in sorted(targets)
              if target.split(".")[0] not in BELOW[module.split(".")[0]] | {module.split(".")[0]}]
    assert upward == []


def test_no_import_circle():
    """Between any modules of the project, lazy imports included."""
    try:
        tuple(graphlib.TopologicalSorter(GRAPH).static_order())
    except graphlib.CycleError as exc:
        pytest.fail(f"import circle: {' -> '.join(exc.args[1])}")


BUS_FLOOR_ALONE = """
import importlib, json, sys
from bridge import application, scenario
for name in sys.argv[1:]:
    importlib.import_module(name)
try:
    application.command()
    command = "set"
except application.NoApplication:
    command = None
above = sorted({m.split(".")[0] for m in sys.modules} & {"vehicles", "channel", "mission", "skyground"})
print(json.dumps({"above": above, "bundled": sorted(scenario.bundled_scenarios()), "command": command}))
"""


def test_the_bus_floor_runs_without_the_floors_above():
    """Every bridge module imported in a fresh interpreter loads nothing above the bus, has
    no bundled scenarios and no command of its own; importing skyground gives it both."""
    import json
    import subprocess
    import sys

    names = sorted(n for n in GRAPH if n.split(".")[0] == "bridge" and not n.endswith("__main__"))
    alone = subprocess.run([sys.executable, "-c", BUS_FLOOR_ALONE, *names], capture_output=True, text=True,
                           cwd=REPO, timeout=120)
    assert alone.returncode == 0, alone.stderr
    assert json.loads(alone.stdout) == {"above": [], "bundled": [], "command": None}
    app = subprocess.run([sys.executable, "-c", BUS_FLOOR_ALONE, "skyground"], capture_output=True, text=True,
                         cwd=REPO, timeout=120)
    assert app.returncode == 0, app.stderr
    report = json.loads(app.stdout)
    assert {"lift", "pingpong"} <= set(report["bundled"]) and report["command"] == "set"
