"""Seeded corruptions of a TOML file's text, for the scenario and fleet fuzz tests.

:func:`corruptions` draws distinct corruptions of a file from one seed: deleted,
duplicated or moved lines, truncations, numbers and strings swapped for other types,
non-finite, huge or negative numbers, unknown keys, bad UTF-8 and wrong table nesting.
Each has a label that says what was done where in words of the file's own content
("[participants.params]#1 yaw_deg: number '0.0' -> inf"), so a test's table of the
corruptions that happen to leave a valid file stays readable and survives edits
elsewhere in the file.
"""

from __future__ import annotations

import random
import re
import subprocess
from dataclasses import dataclass

NUMBER = re.compile(r"(?<![\w.\"-])-?\d+(?:\.\d+)?(?:[eE][-+]?\d+)?(?![\w.\"])")
STRING = re.compile(r'"[^"\n]*"')
HEADER = re.compile(r"^\s*\[")
NUMBER_SWAPS = ("nan", "inf", "-inf", "1e300", "-1e300", "18446744073709551616", "-1", "-1e6", "0",
                "1e-7", '"7"', "true", "[1, 2]", "{ a = 1 }")
STRING_SWAPS = ("5", "true", "[]", '""', "1.5", "{ a = 1 }", "<append x>")
NESTINGS = ("[{}]", "[[{}]]", "[{}.extra]", "[extra.{}]")


@dataclass(frozen=True)
class Corruption:
    """One corrupted file: what was done (``label``) and the resulting bytes."""

    label: str
    data: bytes


def _contexts(lines: list[str]) -> list[str]:
    """For every line, the table it is in: its header and how many times that header came so far."""
    seen: dict[str, int] = {}
    current, out = "top", []
    for line in lines:
        if HEADER.match(line):
            header = line.split("#")[0].strip()
            seen[header] = seen.get(header, 0) + 1
            current = f"{header}#{seen[header]}"
        out.append(current)
    return out


def _where(lines: list[str], contexts: list[str], i: int) -> str:
    key = lines[i].split("=")[0].strip() if "=" in lines[i] and not HEADER.match(lines[i]) else lines[i].strip()
    return f"{contexts[i]} {key[:40]}"


def _tail(text: str, pos: int) -> str:
    return repr(text[max(0, pos - 24):pos])


def _delete(rng, lines, contexts, text):
    i = rng.randrange(len(lines))
    return f"delete line {_where(lines, contexts, i)!r}", "".join(lines[:i] + lines[i + 1:]).encode()


def _duplicate(rng, lines, contexts, text):
    i = rng.randrange(len(lines))
    return f"duplicate line {_where(lines, contexts, i)!r}", "".join(lines[:i + 1] + lines[i:]).encode()


def _move(rng, lines, contexts, text):
    keys = [i for i, line in enumerate(lines) if "=" in line and not HEADER.match(line)]
    headers = [i for i, line in enumerate(lines) if HEADER.match(line)]
    i, h = rng.choice(keys), rng.choice(headers + [-1])
    if contexts[i] == (contexts[h] if h >= 0 else "top"):
        return None
    rest = lines[:i] + lines[i + 1:]
    at = 0 if h < 0 else h + 1 if h < i else h  # just below header h, in the lines without i
    return (f"move line {_where(lines, contexts, i)!r} into {contexts[h] if h >= 0 else 'top'}",
            "".join(rest[:at] + [lines[i]] + rest[at:]).encode())


def _truncate(rng, lines, contexts, text):
    pos = rng.randrange(len(text))
    return f"truncate after {_tail(text, pos)}", text[:pos].encode()


def _code(line: str, pattern: re.Pattern) -> str:
    """The line without its comment, and for a search for numbers with its strings blanked,
    at the same offsets."""
    blanked = STRING.sub(lambda m: " " * len(m.group()), line)
    code_end = blanked.find("#")
    code = line if code_end < 0 else line[:code_end]
    return code if pattern is STRING else blanked[:len(code)]


def _swap(rng, lines, contexts, text, pattern, swaps, what):
    sites = [(i, m) for i, line in enumerate(lines) for m in pattern.finditer(_code(line, pattern))]
    if not sites:
        return None
    i, m = rng.choice(sites)
    new = rng.choice(swaps)
    if new == "<append x>":
        new = m.group()[:-1] + 'x"'
    nth = sum(1 for j, other in sites if j == i and other.start() < m.start())
    line = lines[i][:m.start()] + new + lines[i][m.end():]
    return (f"{_where(lines, contexts, i)}: {what} #{nth} {m.group()!r} -> {new}",
            "".join(lines[:i] + [line] + lines[i + 1:]).encode())


def _number(rng, lines, contexts, text):
    return _swap(rng, lines, contexts, text, NUMBER, NUMBER_SWAPS, "number")


def _string(rng, lines, contexts, text):
    return _swap(rng, lines, contexts, text, STRING, STRING_SWAPS, "string")


def _unknown_key(rng, lines, contexts, text):
    i = rng.randrange(len(lines) + 1)
    where = _where(lines, contexts, i) if i < len(lines) else "the end"
    return f"unknown key before {where!r}", "".join(lines[:i] + ["colour = 1\n"] + lines[i:]).encode()


def _bad_utf8(rng, lines, contexts, text):
    pos = rng.randrange(len(text) + 1)
    return f"bad UTF-8 after {_tail(text, pos)}", text[:pos].encode() + b"\xff\xfe" + text[pos:].encode()


def _nesting(rng, lines, contexts, text):
    headers = [i for i, line in enumerate(lines) if HEADER.match(line)]
    i = rng.choice(headers)
    name = lines[i].strip().strip("[]")
    new = rng.choice(NESTINGS).format(name)
    if new == lines[i].strip():
        return None
    return (f"{contexts[i]} nested as {new}",
            "".join(lines[:i] + [new + "\n"] + lines[i + 1:]).encode())


KINDS = (_delete, _duplicate, _move, _truncate, _number, _string, _unknown_key, _bad_utf8, _nesting)


def corruptions(text: str, count: int, seed: int) -> list[Corruption]:
    """``count`` distinct corruptions of ``text``, the same ones for the same seed."""
    rng = random.Random(seed)
    lines = text.splitlines(keepends=True)
    contexts = _contexts(lines)
    found: dict[str, Corruption] = {}
    for _ in range(100 * count):
        if len(found) == count:
            break
        made = rng.choice(KINDS)(rng, lines, contexts, text)
        if made is not None and made[1] != text.encode() and made[0] not in found:
            found[made[0]] = Corruption(*made)
    assert len(found) == count, f"only {len(found)} distinct corruptions of this text"
    return list(found.values())


def assert_refused_in_one_line(case: Corruption, result: subprocess.CompletedProcess, prefix: str) -> None:
    """Exit 2, nothing on stdout, and one line on stderr starting with ``prefix`` (the
    command's name and the file), no traceback."""
    lines = result.stderr.strip().splitlines()
    assert result.returncode == 2, f"{case.label}: exit {result.returncode}, stderr {result.stderr!r}"
    assert len(lines) == 1, f"{case.label}: {result.stderr}"
    assert lines[0].startswith(prefix), f"{case.label}: {lines[0]}"
    assert "Traceback" not in result.stderr and not result.stdout
