"""A participant of the user's own, from the user's own folder (bridge.modules).

A module beside its scenario file, named by a dotted name or as a ``.py`` path, loads from
any working directory, on both buses, with ``--describe``, ``--record mcap`` and in
trials; the run folder's ``scenario.toml`` reruns it from anywhere; a module that is
nowhere is one line naming every place looked in. ``examples/my_participant`` is run
from a fresh working directory.
"""

from __future__ import annotations

import base64
import json
import re
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from bridge import modules
from bridge import scenario as scenarios
from bridge.provenance import scenario_toml
from bus_helpers import deterministic, outputs
from conftest import REPO, read_summary, run_cli

EXAMPLE = REPO / "examples" / "my_participant"
TINY = '''
from bridge.noop import Noop

TAG = {tag!r}


def create(context):
    return Noop(context)
'''


def _scenario(folder: Path, module: str, extra: str = "") -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "mine.toml"
    path.write_text(f'duration_s = 0.1\n\n[[participants]]\nname = "me"\nmodule = "{module}"\n{extra}')
    return path


def _tiny(path: Path, tag: str, text: str = TINY) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text.format(tag=tag))


def _loaded(scenario: scenarios.Scenario):
    spec = scenario.participants[0]
    return modules.load_participant_module(spec.module, spec.module_dir)


def test_dotted_name_beside_the_scenario_from_another_cwd(tmp_path, monkeypatch):
    _tiny(tmp_path / "sim" / "tiny_beside.py", "beside")
    path = _scenario(tmp_path / "sim", "tiny_beside")
    monkeypatch.chdir(tmp_path)
    scenario = scenarios.load(str(Path("sim") / "mine.toml"))  # a relative path, as a user types it
    assert scenario.participants[0].module_dir == str(tmp_path / "sim")
    assert _loaded(scenario).TAG == "beside"
    assert Path(_loaded(scenario).__file__) == path.parent / "tiny_beside.py"


def test_py_path_relative_to_the_scenario_folder(tmp_path, monkeypatch):
    _tiny(tmp_path / "sim" / "lib" / "tiny-file.py", "file")
    _scenario(tmp_path / "sim", "lib/tiny-file.py")
    monkeypatch.chdir(tmp_path)
    scenario = scenarios.load(str(tmp_path / "sim" / "mine.toml"))
    module = _loaded(scenario)
    assert module.TAG == "file"
    assert module.__name__ == modules.file_module_name(tmp_path / "sim" / "lib" / "tiny-file.py")
    assert module.__name__.isidentifier() and module.__name__ != "tiny-file"


def test_the_working_directory_comes_after_the_scenario_folder(tmp_path, monkeypatch):
    _tiny(tmp_path / "sim" / "tiny_both.py", "scenario folder")
    _tiny(tmp_path / "here" / "tiny_both.py", "working directory")
    _tiny(tmp_path / "here" / "tiny_cwd_only.py", "working directory")
    monkeypatch.chdir(tmp_path / "here")
    assert _loaded(scenarios.load(str(_scenario(tmp_path / "sim", "tiny_both")))).TAG == "scenario folder"
    found = scenarios.load(str(_scenario(tmp_path / "sim", "tiny_cwd_only")))
    assert found.participants[0].module_dir == str(tmp_path / "here")
    assert _loaded(found).TAG == "working directory"


def test_same_module_name_from_two_folders_in_one_process(tmp_path):
    for name in ("a", "b"):
        _tiny(tmp_path / name / "tiny_twice.py", name)
    first = scenarios.load(str(_scenario(tmp_path / "a", "tiny_twice")))
    second = scenarios.load(str(_scenario(tmp_path / "b", "tiny_twice")))
    assert (_loaded(first).TAG, _loaded(second).TAG) == ("a", "b")


def test_a_module_imports_its_neighbours_and_sys_path_is_left_as_it_was(tmp_path):
    _tiny(tmp_path / "sim" / "tiny_helpers_next_door.py", "helper")
    importer = TINY.replace("TAG = {tag!r}", "from tiny_helpers_next_door import TAG")
    _tiny(tmp_path / "sim" / "tiny_importer.py", "", importer)
    before = list(sys.path)
    scenario = scenarios.load(str(_scenario(tmp_path / "sim", "tiny_importer")))
    assert _loaded(scenario).TAG == "helper"
    assert sys.path == before


def test_module_dir_names_the_one_folder(tmp_path):
    _tiny(tmp_path / "lib" / "tiny_in_lib.py", "lib")
    path = _scenario(tmp_path / "sim", "tiny_in_lib", 'module_dir = "../lib"\n')
    assert _loaded(scenarios.load(str(path))).TAG == "lib"
    path = _scenario(tmp_path / "sim", "tiny_not_in_lib", 'module_dir = "../lib"\n')
    with pytest.raises(scenarios.ScenarioError) as caught:
        scenarios.load(str(path))
    assert str(caught.value) == (f"{path}: participants[0].module: no module named 'tiny_not_in_lib' "
                                 f"in {tmp_path / 'lib'} (module_dir)")


def test_not_found_names_every_place_it_looked(tmp_path, monkeypatch):
    path = _scenario(tmp_path / "sim", "alt_alarm_nowhere")
    (tmp_path / "elsewhere").mkdir()
    monkeypatch.chdir(tmp_path / "elsewhere")
    with pytest.raises(scenarios.ScenarioError) as caught:
        scenarios.load(str(path))
    assert str(caught.value) == (
        f"{path}: participants[0].module: no module named 'alt_alarm_nowhere' (looked in: the installed "
        f"packages and PYTHONPATH; {tmp_path / 'sim'} (the scenario's folder); "
        f"{tmp_path / 'elsewhere'} (the working directory))")
    path = _scenario(tmp_path / "sim", "alt_alarm_nowhere.py")
    with pytest.raises(scenarios.ScenarioError) as caught:
        scenarios.load(str(path))
    assert str(caught.value) == (f"{path}: participants[0].module: no file {tmp_path / 'sim' / 'alt_alarm_nowhere.py'} "
                                 f"(a .py module is relative to the scenario's folder)")


def test_an_installed_package_is_not_extended_from_a_folder(tmp_path):
    # docs/sdk.md's old example: mission/watcher.py of one's own, after `pip install .`
    _tiny(tmp_path / "sim" / "mission" / "watcher.py", "mine")
    (tmp_path / "sim" / "mission" / "__init__.py").write_text("")
    path = _scenario(tmp_path / "sim", "mission.watcher")
    with pytest.raises(scenarios.ScenarioError, match=r"participants\[0\]\.module: no module named "
                       r"'mission\.watcher': 'mission' is installed \(.*\) and has no 'watcher' .*rename yours"):
        scenarios.load(str(path))


def test_the_documented_example_loads_beside_its_scenario(tmp_path, monkeypatch):
    """docs/sdk.md's module and scenario lines, saved as it says, from another folder."""
    text = (REPO / "docs" / "sdk.md").read_text()
    section = text[text.index("## The module"):text.index("### Where a module is found")]
    code, toml = (re.search(rf"```{kind}\n(.*?)```", section, re.S).group(1) for kind in ("python", "toml"))
    (tmp_path / "sim").mkdir()
    (tmp_path / "sim" / "watcher.py").write_text(code)
    vehicle = '[[participants]]\nname = "quad1"\nmodule = "vehicles.quadrotor_participant"\n\n'
    (tmp_path / "sim" / "my.toml").write_text(vehicle + toml)
    monkeypatch.chdir(tmp_path)
    scenario = scenarios.load(str(tmp_path / "sim" / "my.toml"))
    assert scenario.participants[1].module_dir == str(tmp_path / "sim")
    assert scenarios.check_parameters(scenario)["watch"].radius_m == 2.0


def test_bundled_scenarios_record_no_module_folder():
    scenario = scenarios.load("lift")
    assert all(spec.module_dir == "" for spec in scenario.participants)
    assert "module_dir" not in scenario_toml(scenario)


def test_scenario_toml_keeps_the_folder_and_loads_from_anywhere(tmp_path, monkeypatch):
    _tiny(tmp_path / "sim" / "tiny_rerun.py", "rerun")
    _tiny(tmp_path / "sim" / "tiny_rerun_file.py", "rerun file")
    path = _scenario(tmp_path / "sim", "tiny_rerun")
    path.write_text(path.read_text() + '\n[[participants]]\nname = "you"\nmodule = "tiny_rerun_file.py"\n')
    written = scenario_toml(scenarios.load(str(path)))
    assert tomllib.loads(written)["participants"][0]["module_dir"] == str(tmp_path / "sim")
    (tmp_path / "run").mkdir()
    (tmp_path / "run" / "scenario.toml").write_text(written)
    (tmp_path / "third").mkdir()
    monkeypatch.chdir(tmp_path / "third")
    again = scenarios.load(str(Path("..") / "run" / "scenario.toml"))
    assert [m.TAG for m in map(lambda s: modules.load_participant_module(s.module, s.module_dir),
                                again.participants)] == ["rerun", "rerun file"]
    assert scenario_toml(again) == written


def test_describe_from_another_cwd(cli_here, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    result = cli_here("run", str(EXAMPLE / "my.toml"), "--describe")
    assert result.returncode == 0, result.stderr
    assert "[alarm] alt_alarm" in result.stdout
    assert "alarm_m = 1.0 m" in result.stdout


def test_not_found_from_the_command_is_one_line_and_exit_2(tmp_path):
    path = _scenario(tmp_path / "sim", "alt_alarm_nowhere")
    result = run_cli("run", str(path), "--out", str(tmp_path / "run"), "--no-progress", cwd=tmp_path)
    assert result.returncode == 2, result.stderr
    assert result.stderr.strip().splitlines() == [
        f"skyground: {path}: participants[0].module: no module named 'alt_alarm_nowhere' (looked in: the "
        f"installed packages and PYTHONPATH; {tmp_path / 'sim'} (the scenario's folder); "
        f"{tmp_path} (the working directory))"]
    assert not (tmp_path / "run").exists()


def test_runner_on_a_host_without_the_folder_exits_2(tmp_path):
    """An external participant's config names a folder its host does not have."""
    config = {"run_id": "r", "name": "me", "module": "alt_alarm", "module_dir": str(tmp_path / "gone"),
              "params": {}, "seed": 0, "step_us": 10000, "out_dir": str(tmp_path), "scenario": "mine",
              "participants": ["me"], "connection": {}}
    (tmp_path / "me.config.json").write_text(json.dumps(config))
    result = subprocess.run([sys.executable, "-m", "bridge.runner", "--config", str(tmp_path / "me.config.json")],
                            capture_output=True, text=True, timeout=60, cwd=REPO)
    assert result.returncode == 2, result.stderr
    assert result.stderr.strip().splitlines() == [
        f"skyground participant me: no module named 'alt_alarm' in {tmp_path / 'gone'}"]


# -- real runs --------------------------------------------------------------------------

def _user_folder(tmp_path: Path, module: str) -> Path:
    """``examples/my_participant`` copied to ``tmp_path/sim`` with ``module`` for the alarm."""
    folder = tmp_path / "sim"
    shutil.copytree(EXAMPLE, folder)
    path = folder / "my.toml"
    path.write_text(path.read_text().replace('module = "alt_alarm"', f'module = "{module}"'))
    return path


def _alarm(out: Path) -> dict:
    summary = read_summary(out)
    assert summary["completed"], summary["error"]
    return summary["participants"]["alarm"]


def _assert_climbed(alarm: dict) -> None:
    """The participant saw quad1 take off to its 1.5 m and its alarm go off on the way."""
    assert 1.45 < alarm["max_altitude_m"] < 1.55
    assert 0 < alarm["t_alarm_s"] < alarm["t_max_s"]


@pytest.mark.slow
def test_dotted_name_in_process_and_rerun_from_scenario_toml(tmp_path):
    path = _user_folder(tmp_path, "alt_alarm")
    (tmp_path / "cwd").mkdir()
    first, second = tmp_path / "first", tmp_path / "second"
    result = run_cli("run", str(path), "--in-process", "--out", str(first), "--no-progress", cwd=tmp_path / "cwd")
    assert result.returncode == 0, result.stderr
    _assert_climbed(_alarm(first))
    written = tomllib.loads((first / "scenario.toml").read_text())
    assert written["participants"][2]["module_dir"] == str(path.parent)
    result = run_cli("run", str(first / "scenario.toml"), "--in-process", "--out", str(second), "--no-progress",
                     cwd=REPO / "docs")
    assert result.returncode == 0, result.stderr
    assert outputs(first, with_summary=False) == outputs(second, with_summary=False)
    assert deterministic(read_summary(first)) == deterministic(read_summary(second))


@pytest.mark.slow
def test_py_path_on_the_multi_process_bus_with_a_recording(tmp_path):
    mcap_reader = pytest.importorskip("mcap.reader")
    path = _user_folder(tmp_path, "alt_alarm.py")
    (tmp_path / "cwd").mkdir()
    out = tmp_path / "run"
    result = run_cli("run", str(path), "--record", "mcap", "--out", str(out), "--no-progress", cwd=tmp_path / "cwd",
                     timeout=180)
    assert result.returncode == 0, result.stderr
    alarm = _alarm(out)
    _assert_climbed(alarm)
    with open(out / "run.mcap", "rb") as stream:
        alarms = [message for _, channel, message in mcap_reader.make_reader(stream).iter_messages()
                  if channel.topic == "/bus/mission/alarm/alarm"]
    # the one alarm the participant published, on a key of no schema: its bytes as base64 (skyground.RawPayload)
    assert len(alarms) == 1 and float(base64.b64decode(json.loads(alarms[0].data)["base64"])) > 1.0


@pytest.mark.slow
def test_example_from_a_fresh_cwd_in_trials(tmp_path):
    """examples/my_participant as a user runs it: from another folder, two seeds in trials."""
    out = tmp_path / "sweep"
    result = run_cli("trials", str(EXAMPLE / "my.toml"), "--seeds", "1-2", "--jobs", "2", "--in-process",
                     "--out", str(out), cwd=tmp_path, timeout=240)
    assert result.returncode == 0, result.stderr
    for seed in (1, 2):
        _assert_climbed(_alarm(out / f"seed-{seed}"))
