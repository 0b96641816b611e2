"""Bad input names what the user wrote and suggests what was meant: --set keys, scenario
names, reversed --seeds ranges, bundled scenarios named by name."""

from __future__ import annotations

import pytest

import skyground  # noqa: F401  (registers the bundled scenarios)
from bridge import scenario as scenarios
from bridge.trials import TrialsError, parse_seeds
from conftest import run_cli


def _error(call) -> str:
    with pytest.raises(scenarios.ScenarioError) as caught:
        call()
    return str(caught.value)


@pytest.mark.parametrize("assignment, suggestion", [
    ("durration_s=5", "did you mean 'duration_s'?"),
    ("bus.timeout=5", "did you mean 'bus.timeout_s'?"),
    ("alpah.rate=5", "did you mean 'alpha.rate'?"),
])
def test_set_typo_gets_the_nearest_key(assignment, suggestion):
    message = _error(lambda: scenarios.apply_overrides(scenarios.load("pingpong"), [assignment]))
    assert message.startswith(f"pingpong: --set {assignment.split('=')[0]}: unknown key; {suggestion}")


def test_set_key_like_nothing_lists_what_keys_look_like():
    message = _error(lambda: scenarios.apply_overrides(scenarios.load("pingpong"), ["zzz.rate=5"]))
    assert "did you mean" not in message
    assert "a top-level field, bus.<field>, or one of alpha, bravo, charlie, delta followed by .<param>" in message


def test_scenario_name_typo_gets_a_suggestion():
    assert _error(lambda: scenarios.load("lfit")).endswith("nor a TOML file; did you mean 'lift'?")
    assert "did you mean" not in _error(lambda: scenarios.load("zzzzzz"))


def test_bundled_scenario_errors_name_it_by_name_not_by_its_installed_path():
    path = scenarios.bundled_scenarios()["lift"]
    for name_or_path in ("lift", str(path)):
        message = _error(lambda: scenarios.apply_overrides(scenarios.load(name_or_path), ["duration_s=-1"]))
        assert message.startswith("lift: duration_s: must be positive"), message
        assert str(path.parent) not in message


def test_a_scenario_file_of_the_user_is_named_by_its_path(tmp_path):
    path = tmp_path / "mine.toml"
    path.write_text("colour = 'red'\n" + scenarios.bundled_scenarios()["pingpong"].read_text())
    assert _error(lambda: scenarios.load(str(path))).startswith(f"{path}: colour: unknown key")


def test_reversed_seed_range_says_so():
    with pytest.raises(TrialsError, match=r"'5-2' is reversed \(did you mean 2-5\?\)"):
        parse_seeds("5-2")
    with pytest.raises(TrialsError, match=">= 0"):
        parse_seeds("1--2")


@pytest.mark.slow
def test_cli_lines_for_a_scenario_typo_and_a_reversed_range():
    run = run_cli("run", "lfit")
    assert run.returncode == 2 and run.stderr.strip().endswith("did you mean 'lift'?"), run.stderr
    assert len(run.stderr.strip().splitlines()) == 1 and "Traceback" not in run.stderr
    trials = run_cli("trials", "pingpong", "--seeds", "5-2")
    assert trials.returncode == 2 and "'5-2' is reversed" in trials.stderr, trials.stderr
    assert len(trials.stderr.strip().splitlines()) == 1
