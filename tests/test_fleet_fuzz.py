"""Fuzz the fleet file checks: 60 seeded corruptions of the relays fleet of
docs/coalition.md (mission/coalition/examples/relays_fleet.toml).

Every corruption (as in test_scenario_fuzz) must be refused by `skyground coalition solve`
with one line on stderr and exit 2, unless :data:`LEGITIMATE` names it as a corruption
that leaves a valid, feasible fleet (then the solve prints its coalitions, exit 0).
"""

from __future__ import annotations

import json

import pytest

from conftest import REPO, run_cli
from fuzz_helpers import assert_refused_in_one_line, corruptions

SEED, COUNT = 5, 60
FLEET = REPO / "mission" / "coalition" / "examples" / "relays_fleet.toml"
CASES = corruptions(FLEET.read_text(), COUNT, SEED)

LEGITIMATE = {
    "delete line '[task]#1 name'": "the name is optional (default: the file's stem)",
    "[task]#1 name: string #0 '\"relays (Sec. 3.2)\"' -> \"relays (Sec. 3.2)x\"": "another name",
    "delete line '[agents]#1 sensors-0'": "the other agents still cover the task",
    "delete line '[agents]#1 sensors-5'": "the other agents still cover the task",
    "[agents]#1 sensors-1: number #1 '0.25' -> 0": "an agent without that resource",
    "delete line \"top # plus the rovers' own short-range radio\"": "a comment",
    "delete line 'top # sensing: target-sensing payloads; radi'": "a comment",
}


def test_the_table_names_only_drawn_corruptions():
    assert len(CASES) == COUNT >= 50
    assert not set(LEGITIMATE) - {case.label for case in CASES}


@pytest.mark.parametrize("case", CASES, ids=[f"{i:03d}" for i in range(len(CASES))])
def test_corrupted_fleet_is_refused_in_one_line_or_legitimate(case, tmp_path, cli_here):
    path = tmp_path / "fleet.toml"
    path.write_bytes(case.data)
    result = cli_here("coalition", "solve", str(path), "--json", "--time-limit", "10")
    if case.label in LEGITIMATE:
        assert result.returncode == 0, f"{case.label}: named legitimate but refused: {result.stderr}"
        assert json.loads(result.stdout)["optimum"]["proven"]
        return
    assert_refused_in_one_line(case, result, f"skyground coalition: {path}: ")


def test_a_corrupted_fleet_through_the_real_command(tmp_path):
    path = tmp_path / "fleet.toml"
    path.write_text(FLEET.read_text().replace('name = "relays (Sec. 3.2)"', "name = 5"))
    result = run_cli("coalition", "solve", str(path), timeout=60)
    assert result.returncode == 2 and not result.stdout
    assert result.stderr.splitlines() == [
        f"skyground coalition: {path}: task.name: expected a non-empty string, got 5"]
