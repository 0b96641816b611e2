"""Scenario files: validation errors are one clear line and exit code 2."""

import os

import pytest

from bridge import scenario as scenarios
from bridge.scenario import ScenarioError
from conftest import read_summary, run_cli

GOOD = """
seed = 3
duration_s = 1.0
[[participants]]
name = "a"
module = "mission.pingpong"
params = { burst = 2 }
"""


def write(tmp_path, text, name="s.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_bundled_pingpong_loads():
    scenario = scenarios.load("pingpong")
    assert scenario.name == "pingpong"
    assert len(scenario.participants) >= 4
    assert scenario.step_us == 10_000


@pytest.mark.parametrize(
    "text, field",
    [
        (GOOD + "colour = 'red'\n", "colour: unknown key"),
        (GOOD.replace("seed = 3", "seed = 'three'"), "seed: expected an integer"),
        (GOOD.replace("duration_s = 1.0", "duration_s = -1.0"), "duration_s: must be positive"),
        (GOOD.replace("mission.pingpong", "mission.nonexistent"), "participants[0].module: no module named"),
        (GOOD.replace("mission.pingpong", "json"), "defines no create(context)"),
        (GOOD.replace('name = "a"', 'name = "a b"'), "participants[0].name"),
        (GOOD.replace('name = "a"\n', ""), "participants[0].name: missing"),
        (GOOD + '[[participants]]\nname = "a"\nmodule = "mission.pingpong"\n', "duplicate participant"),
        (GOOD + "[bus]\ntimeout_s = 'x'\n", "bus.timeout_s: expected a number"),
        ("seed = 1\n", "participants: a scenario needs at least one participant"),
        ("seed = \n", "not valid TOML"),
    ],
)
def test_bad_scenario_names_file_and_field(tmp_path, text, field):
    path = write(tmp_path, text)
    with pytest.raises(ScenarioError) as info:
        scenarios.load(str(path))
    message = str(info.value)
    assert str(path) in message
    assert field in message


def test_bad_scenario_on_the_command_line_is_one_line_and_exit_2(tmp_path):
    path = write(tmp_path, GOOD + "colour = 'red'\n")
    result = run_cli("run", str(path), "--out", str(tmp_path / "out"), timeout=60)
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert str(path) in lines[0] and "colour" in lines[0]
    assert not (tmp_path / "out").exists()


def test_unknown_scenario_name_exit_2(tmp_path):
    result = run_cli("run", "no-such-scenario", timeout=60)
    assert result.returncode == 2
    assert "no-such-scenario" in result.stderr and len(result.stderr.strip().splitlines()) == 1


def test_overrides(tmp_path):
    scenario = scenarios.load(str(write(tmp_path, GOOD)))
    changed = scenarios.apply_overrides(
        scenario, ["seed=9", "bus.timeout_s=2.5", "a.burst=7", "duration_s=3"]
    )
    assert changed.seed == 9 and changed.timeout_s == 2.5 and changed.duration_s == 3.0
    assert changed.participants[0].params == {"burst": 7}
    with pytest.raises(ScenarioError, match=r"participants\[0\]\.params\.nested .*unknown parameter"):
        scenarios.apply_overrides(scenario, ["a.nested.k=true"])
    with pytest.raises(ScenarioError, match="--set nobody.x"):
        scenarios.apply_overrides(scenario, ["nobody.x=1"])
    with pytest.raises(ScenarioError, match="seed"):
        scenarios.apply_overrides(scenario, ["seed=abc"])
    with pytest.raises(ScenarioError, match="key=value"):
        scenarios.apply_overrides(scenario, ["seed"])


def test_list_prints_bundled_scenarios_name_first():
    result = run_cli("list", timeout=60)
    assert result.returncode == 0
    names = [line.split("\t")[0] for line in result.stdout.splitlines()]
    assert "pingpong" in names


def test_bad_participant_parameters_exit_2_naming_participant(tmp_path):
    path = write(tmp_path, GOOD.replace("burst = 2", "burst = 0"))
    result = run_cli("run", str(path), "--out", str(tmp_path / "out"), "--no-progress", timeout=60)
    assert result.returncode == 2
    assert result.stderr.strip() == (f"skyground: {path}: participants[0].params.burst (participant 'a'): "
                                     "must be >= 1, got 0")
    assert not (tmp_path / "out").exists()  # refused before anything ran


FINISHING = """
class Quiet:
    publishes = ()
    subscribes = ()

    def __init__(self, context):
        pass

    def step(self, info, inbox):
        pass

    def finish(self, info, inbox):
        return RESULT

    def close(self):
        pass


def create(context):
    return Quiet(context)
"""


def _run_finishing(tmp_path, result_expr):
    (tmp_path / "finishing.py").write_text(FINISHING.replace("RESULT", result_expr))
    path = write(tmp_path, GOOD.replace("mission.pingpong", "finishing").replace("params = { burst = 2 }", ""))
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, (str(tmp_path), os.environ.get("PYTHONPATH"))))}
    out = tmp_path / "out"
    return run_cli("run", str(path), "--out", str(out), "--no-progress", timeout=60, env=env), out


@pytest.mark.slow
def test_a_participant_without_a_summary_still_gets_its_cpu_figures(tmp_path):
    result, out = _run_finishing(tmp_path, "None")
    assert result.returncode == 0, result.stderr
    summary = read_summary(out)
    assert summary["participants"]["a"] == {"module": "finishing"}
    assert summary["cpu"]["a"]["steps"] == summary["steps"] == 100


@pytest.mark.slow
def test_a_summary_that_is_not_a_dict_fails_the_run_naming_the_participant(tmp_path):
    result, out = _run_finishing(tmp_path, "[1, 2]")
    assert result.returncode != 0
    assert "a" in result.stderr and "finish() returned a list" in result.stderr, result.stderr
    assert read_summary(out)["completed"] is False
