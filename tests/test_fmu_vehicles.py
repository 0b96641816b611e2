"""The vehicles as FMUs: built by ``skyground fmu build``, valid for fmpy, runnable standalone
with ``fmpy.simulate_fmu``, and flying ``lift`` through the quadrotor participant.

The FMUs wrap the project's step functions, so standalone they must give exactly what
:func:`vehicles.quadrotor.step` and :func:`vehicles.rover.step` give, and ``lift-fmu`` must
reproduce ``lift`` (lab realism: drag and wind enter as the FMU's force inputs).
"""

from __future__ import annotations

import contextlib
import csv
import io
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy.validation import validate_fmu

from bus_helpers import deterministic
from conftest import read_summary, run_cli
from fmu_helpers import build_c_fmu
from vehicles import quadrotor, rover
from vehicles.attitude_control import AttitudeCommand
from vehicles.load import LoadMode, initial_load_state
from vehicles.params import load_load_params, load_quadrotor_params, load_rover_params

pytestmark = pytest.mark.usefixtures("no_leftover_processes")


@pytest.fixture(scope="module")
def built(tmp_path_factory) -> dict[str, Path]:
    out = tmp_path_factory.mktemp("vehicle-fmus")
    paths = {}
    for vehicle in ("quadrotor", "rover"):
        result = run_cli("fmu", "build", vehicle, "-o", str(out))
        assert result.returncode == 0, result.stderr
        paths[vehicle] = Path(result.stdout.strip())
        assert paths[vehicle].parent == out and paths[vehicle].is_file()
    return paths


@pytest.mark.slow
def test_built_fmus_pass_fmpy_validation(built):
    for vehicle, path in built.items():
        assert validate_fmu(str(path)) == [], vehicle
        text = io.StringIO()
        with contextlib.redirect_stdout(text):
            fmpy.dump(str(path))
        assert "Co-Simulation" in text.getvalue() and "2.0" in text.getvalue()
    result = run_cli("fmu", "check", str(built["quadrotor"]))
    assert result.returncode == 0 and result.stderr == ""
    assert "thrust_n\tinput\tReal\tN" in result.stdout and "tension_n\toutput\tReal\tN" in result.stdout


def signal_of(t_end: float, **values) -> np.ndarray:
    """A constant input signal for fmpy.simulate_fmu (structured array, two rows)."""
    dtype = [("time", float)] + [(k, type(v)) for k, v in values.items()]
    return np.array([(0.0, *values.values()), (t_end, *values.values())], dtype=dtype)


def test_quadrotor_fmu_standalone_is_the_projects_step(built):
    """Armed, level, 1.3 x the weight of body and load: it climbs, pulls and raises the load."""
    p, lp = load_quadrotor_params(), load_load_params()
    thrust = 1.3 * (p.mass_kg + lp.mass_kg) * p.gravity_m_s2
    t_end, h = 2.0, 0.01
    result = fmpy.simulate_fmu(str(built["quadrotor"]), stop_time=t_end, step_size=h, output_interval=h,
                               input=signal_of(t_end, thrust_n=thrust, armed=True),
                               output=["z_m", "load_z_m", "load_mode", "tension_n"])
    position = np.zeros((1, 3))
    load = initial_load_state(lp, position, np.array([[0.0, 0.0, 0.038]]), p.ground_height_m)
    state = quadrotor.initial_state(p, position, load=load)
    command = AttitudeCommand(np.zeros(1), np.zeros(1), np.zeros(1), np.array([thrust]), np.array([True]))
    z, load_z = [state.position[0, 2]], [state.load.position[0, 2]]
    for _ in range(round(t_end / h)):
        state = quadrotor.step(p, state, command, h, load_params=lp)
        z.append(state.position[0, 2])
        load_z.append(state.load.position[0, 2])
    assert len(result) == len(z)
    assert np.array_equal(result["z_m"], np.array(z)) and np.array_equal(result["load_z_m"], np.array(load_z))
    assert result["z_m"][-1] > 1.0 and result["load_z_m"][-1] > 0.1  # the load left the ground
    assert result["load_mode"][-1] == LoadMode.RAISE == state.load.mode[0] and result["tension_n"][-1] > 0


def test_rover_fmu_standalone_is_the_projects_step(built):
    t_end, h = 3.0, 0.01
    result = fmpy.simulate_fmu(str(built["rover"]), stop_time=t_end, step_size=h, output_interval=h,
                               start_values={"x0_m": 1.0, "heading0_rad": 0.5},
                               input=signal_of(t_end, acceleration_m_s2=0.2, turn_rate_rad_s=0.3))
    params = load_rover_params()
    state = rover.initial_rover_state(np.array([[1.0, 0.0, 0.0]]), 0.5)
    command = rover.RoverCommand(np.array([0.2]), np.array([0.3]))
    xs, headings = [state.position[0, 0]], [state.heading_rad[0]]
    for _ in range(round(t_end / h)):
        state = rover.step(params, state, command, h)
        xs.append(state.position[0, 0])
        headings.append(state.heading_rad[0])
    assert np.array_equal(result["x_m"], np.array(xs))
    assert np.array_equal(result["heading_rad"], np.array(headings))
    assert result["speed_m_s"][-1] == pytest.approx(min(0.6, params.max_speed_m_s))


def columns(path: Path) -> dict[str, np.ndarray]:
    with open(path) as f:
        rows = list(csv.reader(f))
    return {name: np.array([float(r[i]) for r in rows[1:]]) for i, name in enumerate(rows[0])}


@pytest.mark.slow
def test_lift_fmu_reproduces_lift(built, lift_in_process_run, tmp_path):
    """The whole lift (21 s, lab realism) with the vehicle's physics in the built FMU."""
    runs = {"lift": lift_in_process_run[0]}   # run lift --in-process, shared (conftest.py)
    out = tmp_path / "fmu"
    result = run_cli("run", "lift-fmu", "--in-process", "--no-progress", "--out", str(out),
                     "--set", f"quad1.fmu={built['quadrotor']}")
    assert result.returncode == 0, result.stderr
    runs["fmu"] = out
    a, b = columns(runs["lift"] / "quad1.csv"), columns(runs["fmu"] / "quad1.csv")
    assert len(a["t_s"]) == len(b["t_s"]) == 2100
    gap = max(np.max(np.abs(a[k] - b[k])) for k in ("x_m", "y_m", "z_m", "load_x_m", "load_y_m", "load_z_m"))
    assert gap <= 1e-9, gap
    for name in ("quad1.csv", "lift.csv", "quad1.tlog"):
        assert (runs["lift"] / name).read_bytes() == (runs["fmu"] / name).read_bytes(), name
    same = [deterministic(read_summary(runs[name])) for name in ("lift", "fmu")]
    assert (same[0].pop("scenario"), same[1].pop("scenario")) == ("lift", "lift-fmu")
    assert same[0] == same[1]  # every mission metric and vehicle figure
    assert read_summary(runs["fmu"])["participants"]["quad1"]["vehicles"]["quad1"]["realism"] == "lab"


@pytest.mark.slow
def test_lift_fmu_on_the_bus_builds_its_fmu_and_flies_the_same(lift_bus_run, lift_fmu_bus_run):
    """The bundled scenario as real processes: the participant builds the FMU at start.

    Its first 4 s (`--duration 4`, test_bundled_scenarios.py's smoke run too) are the first
    bytes of lift's whole run on the bus (both shared, conftest.py; a shorter run's rows are
    the first rows of a longer one).
    """
    out = lift_fmu_bus_run
    short, full = (out / "quad1.csv").read_bytes(), (lift_bus_run[0] / "quad1.csv").read_bytes()
    assert len(short.splitlines()) == 1 + 400 and full.startswith(short)
    assert not list(out.glob("*.fmu"))  # built in a temporary folder, not an output


def test_an_fmu_that_is_not_the_quadrotor_is_refused(tmp_path):
    other = build_c_fmu(tmp_path, "FirstOrderMotor")
    result = run_cli("run", "lift-fmu", "--no-progress", "--in-process", "--duration", "1",
                     "--out", str(tmp_path / "run"), "--set", f"quad1.fmu={other}")
    assert result.returncode == 2
    assert "Traceback" not in result.stderr and len(result.stderr.strip().splitlines()) == 1
    assert "'FirstOrderMotor.fmu' is not a skyground quadrotor FMU" in result.stderr
