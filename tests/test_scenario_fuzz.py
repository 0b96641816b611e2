"""Fuzz the scenario checks: 240 seeded corruptions of `skyground show lift`.

Every corruption (deleted, duplicated or moved lines, truncations, swapped types,
non-finite, huge or negative numbers, unknown keys, bad UTF-8, wrong table nesting) must
be refused with one line on stderr and exit 2 by `skyground run FILE --describe` (the
checks a run makes before step 0, without running), unless :data:`LEGITIMATE` names it:
a corruption that happens to leave a valid scenario, with why it is one (each of those
must then run its first steps). A name in the table that the generator no longer draws,
or a named case that is refused, fails too.
"""

from __future__ import annotations

import pytest

from bridge import scenario as scenarios
from conftest import read_summary, run_cli
from fuzz_helpers import assert_refused_in_one_line, corruptions

SEED, COUNT = 24, 240
TEXT = scenarios.resolve("lift").read_text()
CASES = corruptions(TEXT, COUNT, SEED)

ON_DEFAULT = "the field has a default"
CUT = "cut in a comment or at a line's end: the rest holds only optional lines"
LEGITIMATE = {
    "delete line 'top seed'": ON_DEFAULT + " (seed 0)",
    "delete line 'top step_s'": ON_DEFAULT + " (0.01 s)",
    "delete line 'top duration_s'": ON_DEFAULT + " (10 s)",
    "delete line 'top description'": ON_DEFAULT + " (none)",
    "delete line 'top '": "a blank line",
    "duplicate line 'top '": "a blank line",
    "delete line '[participants.params]#1 '": "a blank line",
    "delete line '[participants.params]#1 yaw_deg'": ON_DEFAULT + " (0 deg, as written)",
    "delete line '[participants.params]#1 system_id'": ON_DEFAULT + " (1, as written)",
    "delete line '[participants.params]#2 system_id'": ON_DEFAULT + " (1, as written)",
    "delete line '[participants.params]#1 load'": "a quadrotor without a load is a valid vehicle",
    "[[participants]]#2 name: string #0 '\"lift\"' -> \"liftx\"": "the mission's name is only a label",
    "[participants.params]#1 yaw_deg: number #0 '0.0' -> -1": "a heading of -1 deg",
    "[participants.params]#1 position: number #1 '0.5' -> 1e-7": "the quadrotor 0.1 um off the x axis",
    "[participants.params]#1 load: number #0 '0.178' -> 1e-7": "a 0.1 mg load: light, not absurd",
    "[participants.params]#1 load: number #2 '0.0' -> 1e-7": "the load 0.1 um off the origin",
    # truncations that drop only the lift mission (a quadrotor alone is a scenario) or
    # the lines of the mission that have defaults
    "truncate after 'n = [-0.5, 0.5, 0.0]    '": CUT,
    "truncate after '    # m ENU, on the grou'": CUT,
    "truncate after ' the ground below r_q0 o'": CUT,
    "truncate after '-2.6.3\\nrealism = \"lab\"  '": CUT,
    "truncate after '2-2.6.3\\nrealism = \"lab\" '": CUT,
    "truncate after '       # an indoor motio'": CUT,
    "truncate after 'oor motion-capture lab ('": CUT,
    "truncate after 'door motion-capture lab '": CUT,
    "truncate after '1\\ntrue_mass_kg = 0.709  '": CUT,
    "truncate after '             # m_q + m_l'": CUT,
}


def test_the_corrupted_text_is_what_show_prints():
    result = run_cli("show", "lift", timeout=60)
    assert result.returncode == 0 and result.stdout == TEXT


def test_the_table_names_only_drawn_corruptions():
    drawn = {case.label for case in CASES}
    assert len(CASES) == COUNT >= 200
    assert not set(LEGITIMATE) - drawn, "LEGITIMATE names corruptions the generator does not draw"


@pytest.mark.parametrize("case", CASES, ids=[f"{i:03d}" for i in range(len(CASES))])
def test_corrupted_scenario_is_refused_in_one_line_or_legitimate(case, tmp_path, cli_here):
    path = tmp_path / "corrupted.toml"
    path.write_bytes(case.data)
    result = cli_here("run", str(path), "--describe")
    if case.label in LEGITIMATE:
        assert result.returncode == 0, f"{case.label}: named legitimate but refused: {result.stderr}"
        return
    assert_refused_in_one_line(case, result, f"skyground: {path}: ")


def test_a_corrupted_scenario_through_the_real_command(tmp_path):
    case = next(c for c in CASES if c.label.endswith("yaw_deg: number #0 '0.0' -> inf"))
    path = tmp_path / "corrupted.toml"
    path.write_bytes(case.data)
    result = run_cli("run", str(path), "--in-process", "--out", str(tmp_path / "out"), timeout=60)
    assert result.returncode == 2
    assert result.stderr.splitlines() == [
        f"skyground: {path}: participants[0].params.yaw_deg (participant 'quad1'): must be a finite number, got inf"]
    assert not (tmp_path / "out").exists()


def test_the_legitimate_corruptions_run(tmp_path, cli_here):
    """What the table calls valid is: each runs its first 5 steps in process."""
    for i, case in enumerate(c for c in CASES if c.label in LEGITIMATE):
        path = tmp_path / f"legitimate{i}.toml"
        path.write_bytes(case.data)
        result = cli_here("run", str(path), "--in-process", "--no-progress", "--duration", "0.05",
                          "--out", str(tmp_path / f"run{i}"))
        assert result.returncode == 0, f"{case.label}: {result.stderr}"
        summary = read_summary(tmp_path / f"run{i}")
        assert summary["completed"] and summary["steps"] == 5, case.label
