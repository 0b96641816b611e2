"""The FMU participant runs FMUs written independently of the project, on the real bus.

Two C-source FMUs (tests/fmu_helpers.py: a mass-spring-damper integrated by RK4 per
fmi2DoStep, a first-order motor updated exactly for a held input) are compiled with gcc
into tmp_path. The damper runs with 4 sub-steps per bus step; the motor is driven by the
damper's position over the bus (``fmu/msd``). Their outputs must match the closed forms.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
import pytest

from bridge.schemas.clock import SchemaError
from bridge.schemas.fmu import FmuOutputs
from conftest import REPO, read_summary, run_cli
from fmu_helpers import build_c_fmu, build_c_fmu3

pytestmark = pytest.mark.usefixtures("no_leftover_processes")

M, K, C, X0 = 1.0, 4.0 * math.pi ** 2, 0.4, 0.1  # omega_n = 2 pi rad/s, zeta = 0.0318
KM, TAU = 2.0, 0.1
STEP_S, DURATION_S, SUBSTEPS = 0.01, 2.0, 4


@pytest.fixture(scope="module")
def fmus(tmp_path_factory) -> dict[str, Path]:
    out = tmp_path_factory.mktemp("fmus")
    return {m: build_c_fmu(out, m) for m in ("MassSpringDamper", "FirstOrderMotor")}


def scenario_text(fmus: dict[str, Path], *, msd_extra: str = "", motor_rows: str | None = None) -> str:
    rows = motor_rows if motor_rows is not None else """
[[participants.params.inputs]]
variable = "u"
key = "fmu/msd"
field = "x"
unit = "V"
"""
    return f"""
description = "two C-source FMUs on the bus"
seed = 1
step_s = {STEP_S}
duration_s = {DURATION_S}

[[participants]]
name = "msd"
module = "bridge.fmu"
[participants.params]
fmu = "{fmus['MassSpringDamper']}"
substeps = {SUBSTEPS}
start = {{ m = {M!r}, k = {K!r}, c = {C!r}, x0 = {X0!r}{msd_extra} }}
outputs = [{{ variable = "x", unit = "m" }}, {{ variable = "v", unit = "m/s" }}, {{ variable = "n_steps" }}]

[[participants]]
name = "motor"
module = "bridge.fmu"
[participants.params]
fmu = "{fmus['FirstOrderMotor']}"
start = {{ K = {KM!r}, tau = {TAU!r} }}
{rows}
"""


def write_scenario(tmp_path: Path, text: str, name: str = "fmus.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def read_csv(path: Path) -> dict[str, np.ndarray]:
    with open(path) as f:
        rows = list(csv.reader(f))
    return {name: np.array([float(r[i]) for r in rows[1:]]) for i, name in enumerate(rows[0])}


def damper_position(t: np.ndarray) -> np.ndarray:
    """Free response of m x'' + c x' + k x = 0 from x0 at rest (underdamped)."""
    wn = math.sqrt(K / M)
    zeta = C / (2.0 * math.sqrt(K * M))
    wd = wn * math.sqrt(1.0 - zeta ** 2)
    return np.exp(-zeta * wn * t) * (X0 * np.cos(wd * t) + zeta * wn * X0 / wd * np.sin(wd * t))


def motor_speed(x: np.ndarray) -> np.ndarray:
    """w(t_k), k = 1..n, for tau w' = K u - w, exact with u held over each bus step at the
    damper's x(t_k) (``x[k - 1]``), published on the bus the step before (u = 0 at step 0:
    no message yet)."""
    a = math.exp(-STEP_S / TAU)
    w, out = 0.0, []
    for k in range(len(x)):
        u = 0.0 if k == 0 else float(x[k - 1])
        w = a * w + (1.0 - a) * KM * u
        out.append(w)
    return np.array(out)


@pytest.mark.slow
def test_two_c_fmus_on_the_bus_match_their_closed_forms(fmus, tmp_path):
    scenario = write_scenario(tmp_path, scenario_text(fmus))
    result = run_cli("run", str(scenario), "--no-progress", "--out", str(tmp_path / "bus"))
    assert result.returncode == 0, result.stderr
    msd = read_csv(tmp_path / "bus" / "msd.csv")
    motor = read_csv(tmp_path / "bus" / "motor.csv")
    steps = round(DURATION_S / STEP_S)
    assert len(msd["t_s"]) == len(motor["t_s"]) == steps
    np.testing.assert_allclose(msd["t_s"], np.arange(1, steps + 1) * STEP_S, rtol=0, atol=1e-12)
    # 4 fmi2DoStep calls of 2.5 ms per bus step, each one RK4 step: error O(h^4) ~ 1e-9 m
    assert np.array_equal(msd["n_steps"], SUBSTEPS * np.arange(1, steps + 1))
    error = np.max(np.abs(msd["x"] - damper_position(msd["t_s"])))
    assert error < 1e-8, error
    # the motor sees the damper's x through the bus, one step later, and is exact for it:
    # to rounding for the x the damper published, to the damper's error for the closed form
    np.testing.assert_allclose(motor["w"], motor_speed(msd["x"]), rtol=0, atol=1e-14)
    np.testing.assert_allclose(motor["w"], motor_speed(damper_position(msd["t_s"])), rtol=0, atol=2e-8)
    summary = read_summary(tmp_path / "bus")
    assert summary["participants"]["msd"]["substeps"] == SUBSTEPS
    assert summary["participants"]["msd"]["steps"] == steps


@pytest.mark.slow
def test_one_sub_step_is_less_accurate_and_the_buses_give_the_same_bytes(fmus, tmp_path):
    """The sub-step count really reaches fmi2DoStep: with 1 the RK4 error grows (h^4)."""
    text = scenario_text(fmus).replace(f"substeps = {SUBSTEPS}", "substeps = 1")
    scenario = write_scenario(tmp_path, text)
    result = run_cli("run", str(scenario), "--no-progress", "--in-process", "--out", str(tmp_path / "local"))
    assert result.returncode == 0, result.stderr
    msd = read_csv(tmp_path / "local" / "msd.csv")
    assert np.array_equal(msd["n_steps"], np.arange(1, len(msd["t_s"]) + 1))
    error = np.max(np.abs(msd["x"] - damper_position(msd["t_s"])))
    assert 1e-8 < error < 1e-5, error
    result = run_cli("run", str(scenario), "--no-progress", "--out", str(tmp_path / "bus"))
    assert result.returncode == 0, result.stderr
    for name in ("msd.csv", "motor.csv"):
        assert (tmp_path / "local" / name).read_bytes() == (tmp_path / "bus" / name).read_bytes()


def test_an_fmi3_co_simulation_fmu_takes_the_same_table(fmus, tmp_path):
    """The motor written against FMI 3.0 (Float64/Int32, fmi3DoStep) in place of the FMI 2.0 one."""
    fmu3 = build_c_fmu3(tmp_path)
    scenario = write_scenario(tmp_path, scenario_text(dict(fmus, FirstOrderMotor=fmu3)))
    result = run_cli("run", str(scenario), "--no-progress", "--in-process", "--out", str(tmp_path / "run"))
    assert result.returncode == 0, result.stderr
    msd = read_csv(tmp_path / "run" / "msd.csv")
    motor = read_csv(tmp_path / "run" / "motor.csv")
    np.testing.assert_allclose(motor["w"], motor_speed(msd["x"]), rtol=0, atol=1e-14)
    assert np.array_equal(motor["n_steps"], np.arange(1, len(motor["w"]) + 1))
    summary = read_summary(tmp_path / "run")["participants"]["motor"]
    assert summary["fmi_version"] == "3.0" and summary["fmu"] == "FirstOrderMotor3.fmu"
    # its units are checked as FMI 2.0 ones are
    scenario = write_scenario(tmp_path, scenario_text(dict(fmus, FirstOrderMotor=fmu3)).replace('unit = "V"', 'unit = "A"'))
    result = run_cli("run", str(scenario), "--no-progress", "--in-process", "--out", str(tmp_path / "bad"))
    assert result.returncode == 2 and "'u' is in 'V', the mapping gives 'A'" in result.stderr


def test_a_sub_step_count_that_does_not_divide_the_bus_step_is_refused(fmus, tmp_path):
    text = scenario_text(fmus).replace(f"substeps = {SUBSTEPS}", "substeps = 3")
    scenario = write_scenario(tmp_path, text)
    result = run_cli("run", str(scenario), "--no-progress", "--in-process", "--out", str(tmp_path / "run"))
    assert result.returncode == 2
    assert "substeps" in result.stderr and "does not divide" in result.stderr
    assert "Traceback" not in result.stderr


def test_a_unit_that_differs_from_the_modeldescription_is_refused(fmus, tmp_path):
    text = scenario_text(fmus).replace('unit = "V"', 'unit = "m"')
    scenario = write_scenario(tmp_path, text)
    result = run_cli("run", str(scenario), "--no-progress", "--out", str(tmp_path / "run"))
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert "inputs[0].variable" in lines[0] and "'FirstOrderMotor.fmu'" in lines[0]
    assert "'u' is in 'V'" in lines[0] and "'m'" in lines[0]
    assert not (tmp_path / "run").exists()


@pytest.mark.slow
def test_a_schema_field_feeds_an_input_with_its_unit_checked(fmus, tmp_path):
    """A state/ field (velocity, m/s) cannot feed an input in V; position[3] does not exist."""
    rows = '\n[[participants.params.inputs]]\nvariable = "u"\nkey = "state/quad1"\nfield = "{}"\n'
    for field, words in (("velocity[0]", ("'u' is in 'V'", "'m/s'")),
                         ("position[3]", ("index 3 out of range",)),
                         ("positon[0]", ("no field 'positon[0]'", "did you mean 'position'"))):
        scenario = write_scenario(tmp_path, scenario_text(fmus, motor_rows=rows.format(field)))
        result = run_cli("run", str(scenario), "--no-progress", "--out", str(tmp_path / "run"))
        assert result.returncode == 2, result.stderr
        assert len(result.stderr.strip().splitlines()) == 1, result.stderr
        assert all(w in result.stderr for w in words), result.stderr


def test_fmu_outputs_schema_round_trips_and_refuses_garbage():
    message = FmuOutputs(1_230_000, ("x", "v"), (0.5, -1.25))
    assert FmuOutputs.decode(message.encode()) == message
    assert message.get("v") == -1.25
    with pytest.raises(KeyError, match="no output 'w'"):
        message.get("w")
    for bad in (b"", message.encode()[:-3], b"\x02" + message.encode()[1:]):
        with pytest.raises(SchemaError):
            FmuOutputs.decode(bad)


def rk4_damper(forces: np.ndarray, h: float, substeps: int, m: float, k: float, c: float) -> np.ndarray:
    """x after each bus step of m x'' + c x' + k x = F, F held per bus step, RK4 per sub-step."""
    def rhs(x, v, f):
        return v, (f - c * v - k * x) / m
    x = v = 0.0
    out = []
    for f in forces:
        for _ in range(substeps):
            k1x, k1v = rhs(x, v, f)
            k2x, k2v = rhs(x + 0.5 * h * k1x, v + 0.5 * h * k1v, f)
            k3x, k3v = rhs(x + 0.5 * h * k2x, v + 0.5 * h * k2v, f)
            k4x, k4v = rhs(x + h * k3x, v + h * k3v, f)
            x, v = x + h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x), v + h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v)
        out.append(x)
    return np.array(out)


@pytest.mark.slow
def test_a_state_field_drives_an_fmu_input_during_lift(fmus, tmp_path):
    """The damper's force is quad1's cable tension (state/quad1, N) while lift flies."""
    text = (REPO / "mission" / "scenarios" / "lift.toml").read_text() + f"""
[[participants]]
name = "msd"
module = "bridge.fmu"
[participants.params]
fmu = "{fmus['MassSpringDamper']}"
substeps = 2
start = {{ m = 1.0, k = 40.0, c = 2.0 }}
outputs = [{{ variable = "x", unit = "m" }}]
[[participants.params.inputs]]
variable = "F"
key = "state/quad1"
field = "cable_tension_n"
"""
    scenario = write_scenario(tmp_path, text)
    result = run_cli("run", str(scenario), "--no-progress", "--in-process", "--duration", "8",
                     "--out", str(tmp_path / "run"))
    assert result.returncode == 0, result.stderr
    quad = read_csv(tmp_path / "run" / "quad1.csv")
    msd = read_csv(tmp_path / "run" / "msd.csv")
    assert quad["tension_n"].max() > 1.0  # the cable went taut within the run
    # step k acts on the tension published at step k - 1 (none at step 0)
    forces = np.concatenate(([0.0], quad["tension_n"][:-1]))
    expected = rk4_damper(forces, STEP_S / 2, 2, 1.0, 40.0, 2.0)
    np.testing.assert_allclose(msd["x"], expected, rtol=0, atol=1e-13)
