"""Declared parameters: a typo in any bundled scenario stops the run before step 0.

For every bundled scenario a copy with one misspelt parameter key is run through the CLI
(its main() in this process; lift's also as the real command): exit 2, one line naming the
file, the TOML path of the key and the valid key it resembles, and no output folder.
"""

from __future__ import annotations

import json
import tomllib
from dataclasses import dataclass

import pytest

from bridge.params import ParamError, param, parse_params
from bridge.scenario import ScenarioError, bundled_scenarios, load
from conftest import run_cli


def _misspell(key: str) -> str:
    """A plausible typo: two neighbouring letters swapped (or one doubled)."""
    for i in range(len(key) - 2, 0, -1):
        if key[i] != key[i + 1] and key[i].isalpha() and key[i + 1].isalpha():
            return key[:i] + key[i + 1] + key[i] + key[i + 2:]
    return key + key[-1]


def _toml_value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, float) and value != value:
        return "nan"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{k} = {_toml_value(v)}" for k, v in value.items()) + " }"
    return repr(value)


def _with_typo(path) -> tuple[str, str, str, str]:
    """The scenario text with the first parameter key of the first participant that has
    parameters misspelt; returns (text, toml path of the typo, the key, participant)."""
    data = tomllib.loads(path.read_text())
    for index, table in enumerate(data["participants"]):
        params = table.get("params") or {}
        if params:
            key = next(iter(params))
            typo = _misspell(key)
            table["params"] = {typo if k == key else k: v for k, v in params.items()}
            break
    else:
        pytest.skip(f"{path.stem} has no participant parameters")
    lines = []
    for top, value in data.items():
        if not isinstance(value, (dict, list)):
            lines.append(f"{top} = {_toml_value(value)}")
    for top, value in data.items():
        if isinstance(value, dict):
            lines.append(f"[{top}]")
            lines.extend(f"{k} = {_toml_value(v)}" for k, v in value.items())
    for table in data["participants"]:
        lines.append("[[participants]]")
        lines.extend(f"{k} = {_toml_value(v)}" for k, v in table.items())
    return "\n".join(lines) + "\n", f"participants[{index}].params.{typo}", key, table_name(data, index)


def table_name(data: dict, index: int) -> str:
    return data["participants"][index]["name"]


def _typo_is_refused(name, tmp_path, cli):
    text, toml_path, key, participant = _with_typo(bundled_scenarios()[name])
    scenario_file = tmp_path / f"{name}.toml"
    scenario_file.write_text(text)
    out = tmp_path / "out"
    result = cli("run", str(scenario_file), "--out", str(out), "--no-progress")
    assert result.returncode == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert str(scenario_file) in lines[0]
    assert toml_path in lines[0]
    assert repr(participant) in lines[0]
    assert f"did you mean {key!r}" in lines[0]
    assert "Traceback" not in result.stderr and "__init__" not in result.stderr
    assert not out.exists()


@pytest.mark.parametrize("name", sorted(bundled_scenarios()))
def test_typo_in_every_bundled_scenario_exits_2_naming_key_and_suggestion(name, tmp_path, cli_here):
    # the CLI's main() in this process: one real command per scenario was ~1.5-4 s of imports
    _typo_is_refused(name, tmp_path, cli_here)


def test_typo_through_the_real_command_exits_2_with_one_line(tmp_path):
    _typo_is_refused("lift", tmp_path, lambda *args: run_cli(*args, timeout=60))


def test_reference_to_a_missing_vehicle_is_refused_before_anything_runs(tmp_path):
    out = tmp_path / "out"
    result = run_cli("run", "lift", "--set", "lift.quad=quad2", "--out", str(out), timeout=60)
    assert result.returncode == 2
    assert "participants[1].params.quad" in result.stderr
    assert "no body 'quad2'" in result.stderr and "did you mean 'quad1'" in result.stderr
    assert not out.exists()
    result = run_cli("run", "lift", "--set", "lift.system_id=7", "--out", str(out), timeout=60)
    assert result.returncode == 2
    assert "participants[1].params.system_id" in result.stderr and "system id 7" in result.stderr


def test_wrong_type_and_out_of_range_values_name_their_path():
    with pytest.raises(ScenarioError, match=r"participants\[0\]\.params\.load\.mass_kg .*must be > 0"):
        from bridge.scenario import apply_overrides
        apply_overrides(load("lift"), ["quad1.load.mass_kg=-1"])
    with pytest.raises(ScenarioError, match=r"participants\[1\]\.params\.takeoff_s .*expected a number"):
        from bridge.scenario import apply_overrides
        apply_overrides(load("lift"), ['lift.takeoff_s="soon"'])


def test_describe_lists_parameters_with_units_and_defaults():
    result = run_cli("run", "lift", "--describe", timeout=60)
    assert result.returncode == 0, result.stderr
    assert "[quad1] vehicles.quadrotor_participant" in result.stdout
    assert "load.mass_kg = 0.178 kg" in result.stdout
    assert "takeoff_s = 3.0 s   (default 3.0; >0)" in result.stdout


@dataclass(frozen=True)
class _Inner:
    gain: float = param(1.0, ge=0, le=2)


@dataclass(frozen=True)
class _Outer:
    name: str = param("a", choices=("a", "b"))
    count: int = param(1, ge=1)
    point: tuple[float, float, float] = param((0.0, 0.0, 0.0), unit="m")
    inner: _Inner | None = param(None)
    items: tuple[_Inner, ...] = param(())


@pytest.mark.parametrize("raw, path, words", [
    ({"nmae": "a"}, "params.nmae", "did you mean 'name'"),
    ({"name": "c"}, "params.name", "must be one of 'a', 'b'"),
    ({"count": 0}, "params.count", "must be >= 1"),
    ({"count": 1.5}, "params.count", "expected an integer"),
    ({"count": True}, "params.count", "expected an integer"),
    ({"point": [1, 2]}, "params.point", "array of 3 numbers"),
    ({"point": [1, "x", 2]}, "params.point[1]", "expected a number"),
    ({"inner": {"gian": 1}}, "params.inner.gian", "did you mean 'gain'"),
    ({"inner": {"gain": 3}}, "params.inner.gain", "must be <= 2"),
    ({"items": [{"gain": 1}, {"gain": float("nan")}]}, "params.items[1].gain", "nan"),
])
def test_parse_errors_name_the_path(raw, path, words):
    with pytest.raises(ParamError) as err:
        parse_params(_Outer, raw)
    assert err.value.path == path
    assert words in err.value.reason


def test_parse_converts_to_frozen_typed_values():
    parsed = parse_params(_Outer, {"count": 2, "point": [1, 2, 3], "items": [{"gain": 2}]})
    assert parsed.point == (1.0, 2.0, 3.0) and isinstance(parsed.point[0], float)
    assert parsed.items == (_Inner(2.0),) and parsed.inner is None and parsed.name == "a"


def test_none_switches_an_optional_number_off_from_toml_and_from_set():
    """The literal data mule (no ground floor, docs/datamule.md decision 8) can be run:
    ``min_height_m = "none"`` in TOML and ``--set datamule.min_height_m=none`` both give
    None, a number still gives the floor, and 0 stays refused."""
    from bridge.scenario import apply_overrides
    from mission.datamule.datamule_mission import Params as MuleParams

    def floor(scenario):
        spec = next(s for s in scenario.participants if s.name == "datamule")
        return parse_params(MuleParams, spec.params).min_height_m

    assert floor(load("datamule")) == 1.0
    assert floor(apply_overrides(load("datamule"), ["datamule.min_height_m=none"])) is None
    assert floor(apply_overrides(load("datamule"), ['datamule.min_height_m="none"'])) is None
    assert floor(apply_overrides(load("datamule-sweep"), ["datamule.min_height_m=0.5"])) == 0.5
    with pytest.raises(ScenarioError, match="min_height_m"):
        apply_overrides(load("datamule"), ["datamule.min_height_m=0"])


@dataclass(frozen=True)
class _Labelled:
    label: str | None = param(None)


def test_none_is_a_plain_string_for_an_optional_string():
    assert parse_params(_Labelled, {"label": "none"}).label == "none"
