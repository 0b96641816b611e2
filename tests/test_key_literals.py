"""Every bus key is built in bridge/schemas/keys.py: no other module spells one."""

from __future__ import annotations

import ast
import re
from pathlib import Path

from bridge.schemas import keys

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("bridge", "vehicles", "channel", "mission", "skyground")
KEYS_MODULE = ROOT / "bridge" / "schemas" / "keys.py"


def _data_keys() -> list[str]:
    """The data keys and key families of keys.py (the protocol's reserved ones left out)."""
    out = [value.template for value in vars(keys).values() if isinstance(value, keys.KeyTemplate)]
    return [key for key in out + [keys.GRAPH_KEY, keys.COALITION_KEY]
            if key.split("/", 1)[0] not in keys.RESERVED]


def _key_roots() -> tuple[str, ...]:
    """``<chunk>/`` for every first chunk of a key: the data roots, the protocol's and the run prefix."""
    return tuple(f"{root}/" for root in (*keys.DATA_ROOTS, *keys.RESERVED, keys.ROOT))


def _docstrings(tree: ast.AST) -> set[int]:
    """ids of the string constants that are docstrings (module, class, function, attribute)."""
    out = set()
    for node in ast.walk(tree):
        body = getattr(node, "body", None)
        if isinstance(body, list):
            out.update(id(stmt.value) for stmt in body
                       if isinstance(stmt, ast.Expr) and isinstance(stmt.value, ast.Constant))
    return out


def _spelled_keys(path: Path) -> list[str]:
    """``line: text`` of each string (or f-string's leading text) that starts like a key."""
    source = path.read_text(encoding="utf-8")
    roots = _key_roots()
    if not re.search("[\"']({})".format("|".join(map(re.escape, roots))), source):
        return []  # no string starts like a key (a quick skip: the parse below decides)
    tree = ast.parse(source)
    docs, found = _docstrings(tree), []
    parts = {id(v) for node in ast.walk(tree) if isinstance(node, ast.JoinedStr) for v in node.values}
    for node in ast.walk(tree):
        text = None
        if (isinstance(node, ast.Constant) and isinstance(node.value, str) and id(node) not in docs
                and id(node) not in parts):
            text = node.value
        elif isinstance(node, ast.JoinedStr) and node.values and isinstance(node.values[0], ast.Constant):
            text = node.values[0].value
        if text is not None and text.startswith(roots):
            found.append(f"{node.lineno}: {text!r}")
    return found


def test_every_data_key_starts_with_a_data_root():
    roots = set(keys.DATA_ROOTS)
    assert len(_data_keys()) >= 14
    assert {t.split("/", 1)[0] for t in _data_keys()} == roots
    assert not roots & keys.RESERVED


def test_no_module_outside_keys_spells_a_key():
    spelled = {}
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            if path != KEYS_MODULE and (found := _spelled_keys(path)):
                spelled[str(path.relative_to(ROOT))] = found
    assert spelled == {}, "build these keys with bridge.schemas.keys"


def test_the_scan_finds_a_spelled_key(tmp_path):
    module = tmp_path / "m.py"
    module.write_text('"""Reads ``state/quad1``."""\n\nKEY = "net/tx/*"\n\n\ndef key(name):\n'
                      '    """``mission/<name>/start``."""\n    return f"mission/{name}/start"\n')
    assert _spelled_keys(module) == ["3: 'net/tx/*'", "8: 'mission/'"]
