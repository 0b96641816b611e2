"""Broken FMUs give the project's one-line errors and exit codes, and leave no process.

At load (exit 2, nothing run, no output folder): a missing file, a file that is not an
FMU, a bad modelDescription.xml, no binary for this platform, no co-simulation interface
(model exchange or scheduled execution only), array outputs with no outputs table, a
variable that does not exist, a wrong causality, a wrong type. When the participant starts
(exit 2, summary.json written, on both buses): an FMU whose instantiate fails (a GUID
that does not match its binary) or whose binary cannot be loaded. During the run (exit 1):
an FMU whose fmi2DoStep returns fmi2Error from a given time; the outputs up to that step
stay readable. Every broken FMU is a copy of a working one with one thing broken.
"""

from __future__ import annotations

import os
import re
import zipfile
from pathlib import Path

import pytest

from conftest import read_summary, run_cli
from fmu_helpers import MOTOR3_GUID, build_c_fmu, build_c_fmu3, copy_fmu, edit_description

pytestmark = pytest.mark.usefixtures("no_leftover_processes")


@pytest.fixture(scope="module")
def msd(tmp_path_factory) -> Path:
    return build_c_fmu(tmp_path_factory.mktemp("fmus"), "MassSpringDamper")


def scenario(tmp_path: Path, fmu: Path | str, start: str = "x0 = 0.1", extra: str = "", name: str = "msd") -> Path:
    path = tmp_path / "broken.toml"
    path.write_text(f"""
seed = 1
step_s = 0.01
duration_s = 1.0

[[participants]]
name = "{name}"
module = "bridge.fmu"
[participants.params]
fmu = "{fmu}"
substeps = 2
start = {{ {start} }}
{extra}
""")
    return path


def refused(tmp_path: Path, toml: Path, *words: str) -> str:
    """Run ``toml`` on the multi-process bus: exit 2, one line with ``words``, nothing run."""
    out = tmp_path / "run"
    result = run_cli("run", str(toml), "--no-progress", "--out", str(out))
    assert result.returncode == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in result.stderr, result.stderr
    assert lines[0].startswith(f"skyground: {toml}: participants[0].params."), lines[0]
    for word in words:
        assert word in lines[0], lines[0]
    assert not out.exists()
    return lines[0]


def test_missing_file(tmp_path):
    refused(tmp_path, scenario(tmp_path, tmp_path / "nowhere.fmu"), "params.fmu", "nowhere.fmu", "no such file")


def test_not_an_fmu(tmp_path):
    fake = tmp_path / "fake.fmu"
    fake.write_text("not a zip")
    refused(tmp_path, scenario(tmp_path, fake), "params.fmu", "fake.fmu", "not an FMU")


def test_bad_model_description(msd, tmp_path):
    bad = tmp_path / "bad.fmu"
    with zipfile.ZipFile(msd) as src, zipfile.ZipFile(bad, "w") as dst:
        for item in src.infolist():
            data = src.read(item)
            if item.filename == "modelDescription.xml":
                data = data.replace(b"</ModelVariables>", b"</ModelVariable>")  # not well-formed
            dst.writestr(item, data)
    refused(tmp_path, scenario(tmp_path, bad), "params.fmu", "bad.fmu", "bad modelDescription.xml")


CO_SIMULATION = '<CoSimulation modelIdentifier="MassSpringDamper" canHandleVariableCommunicationStepSize="true"/>'


def test_model_exchange_only_is_refused(msd, tmp_path):
    me = copy_fmu(msd, tmp_path / "me.fmu",
                  edit_description(CO_SIMULATION, '<ModelExchange modelIdentifier="MassSpringDamper"/>'))
    refused(tmp_path, scenario(tmp_path, me), "me.fmu", "model exchange only", "model exchange is not supported")


def test_no_interface_at_all_is_refused(msd, tmp_path):
    none = copy_fmu(msd, tmp_path / "none.fmu", edit_description(CO_SIMULATION, ""))
    line = refused(tmp_path, scenario(tmp_path, none), "none.fmu")
    assert "co-simulation" in line and "model exchange only" not in line, line


@pytest.mark.slow
def test_a_missing_platform_binary_is_refused_at_load(msd, tmp_path):
    """No binaries/linux64/ (the C sources stay): exit 2 before anything runs, naming the
    member it needs and what the FMU has instead; the same with a Windows binary only."""
    nobin = copy_fmu(msd, tmp_path / "nobin.fmu", lambda name, data: None if name.startswith("binaries/") else data)
    line = refused(tmp_path, scenario(tmp_path, nobin), "params.fmu", f"{nobin}", "no binary for this platform",
                   "binaries/linux64/MassSpringDamper.so", "it has no binaries", "C sources")
    assert "skyground-fmu-" not in line
    check = run_cli("fmu", "check", str(nobin))  # still lists the variables, and says what is missing
    assert check.returncode == 2 and "no binary for this platform" in check.stderr, check.stderr
    assert "x\toutput\tReal\tm" in check.stdout.splitlines()
    windows = copy_fmu(msd, tmp_path / "windows.fmu",
                       lambda name, data: None if name.endswith(".so") or name.startswith("sources/") else data)
    with zipfile.ZipFile(windows, "a") as fmu:
        fmu.writestr("binaries/win64/MassSpringDamper.dll", b"MZ")
    refused(tmp_path, scenario(tmp_path, windows), "no binary for this platform", "it has binaries for win64")


def test_scheduled_execution_only_is_refused_for_that_reason(tmp_path):
    """The FMI 3.0 motor turned into a scheduled-execution-only FMU with an input clock (as
    the Reference-FMUs' Clocks): refused as such, not as model exchange."""
    motor = build_c_fmu3(tmp_path)
    clocked = copy_fmu(motor, tmp_path / "clocked.fmu", edit_description(
        '<CoSimulation modelIdentifier="FirstOrderMotor3" canHandleVariableCommunicationStepSize="true"/>',
        '<ScheduledExecution modelIdentifier="FirstOrderMotor3"/>'))
    line = refused(tmp_path, scenario(tmp_path, clocked, start="", name="motor"), "params.fmu", "clocked.fmu",
                   "scheduled execution only", "no scheduler")
    assert "model exchange" not in line, line


ARRAY_OUTPUT = ('<Float64 name="y" valueReference="7" causality="output" variability="continuous" unit="rad/s">'
                '<Dimension start="2"/></Float64>\n  </ModelVariables>')


@pytest.mark.slow
def test_array_outputs_are_refused_unless_the_table_lists_the_scalar_ones(tmp_path):
    """An FMI 3.0 output array (as StateSpace's y) is not dropped in silence: with no outputs
    table the FMU is refused naming it; listing the scalar outputs runs, and naming the array
    in the table is refused."""
    motor = build_c_fmu3(tmp_path)
    arrays = copy_fmu(motor, tmp_path / "arrays.fmu", edit_description("\n  </ModelVariables>", ARRAY_OUTPUT))
    refused(tmp_path, scenario(tmp_path, arrays, start="", name="motor"), "params.outputs", "'arrays.fmu'",
            "output 'y' is an array", "list the scalar ones to publish in `outputs`")
    refused(tmp_path, scenario(tmp_path, arrays, "", 'outputs = [{ variable = "y" }]', "motor"), "outputs[0].variable",
            "'y' is an array")
    out = tmp_path / "run"
    toml = scenario(tmp_path, arrays, "", 'outputs = [{ variable = "w" }, { variable = "n_steps" }]', "motor")
    result = run_cli("run", str(toml), "--no-progress", "--in-process", "--out", str(out))
    assert result.returncode == 0, result.stderr
    assert (out / "motor.csv").read_text().splitlines()[0] == "t_s,w,n_steps"
    assert read_summary(out)["participants"]["motor"]["steps"] == 100


def wrong_guid(msd: Path, tmp_path: Path) -> Path:
    return copy_fmu(msd, tmp_path / "guid.fmu", edit_description("f001}", "f0ff}"))


@pytest.mark.parametrize("bus", [pytest.param("multi-process", marks=pytest.mark.slow), "in-process"])
def test_an_fmu_whose_instantiate_fails_is_one_line_exit_2_and_a_summary(msd, tmp_path, bus):
    """modelDescription.xml with a GUID its binary does not have: fmi2Instantiate returns
    NULL (the FMU logs why, as the Reference-FMUs do). On both buses: exit 2, one line
    naming the FMU file and quoting the FMU, no traceback, summary.json with the error;
    the working FMU started before it ('good') is closed too: no extracted folder is left."""
    out = tmp_path / "run"
    args = ("--in-process",) if bus == "in-process" else ()
    good = f"""
[[participants]]
name = "good"
module = "bridge.fmu"
[participants.params]
fmu = "{msd}"
"""
    toml = scenario(tmp_path, wrong_guid(msd, tmp_path))
    toml.write_text(toml.read_text().replace("[[participants]]", good + "\n[[participants]]", 1))
    temp = tmp_path / "tmp"
    temp.mkdir()
    result = run_cli("run", str(toml), "--no-progress", *args, "--out", str(out),
                     env={**os.environ, "TMPDIR": str(temp)})
    assert result.returncode == 2, result.stderr
    assert "Traceback" not in result.stderr and "skyground-fmu-" not in result.stderr, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == (2 if bus == "multi-process" else 1), result.stderr  # the bus adds "outputs so far in"
    for words in ("participant 'msd'", "FMU 'guid.fmu': fmi2Instantiate returned NULL", "before step 0",
                  "the FMU logged: Wrong GUID {8c4e810f-3df3-4a00-8276-176fa3c9f0ff}"):
        assert words in lines[0], lines[0]
    summary = read_summary(out)
    assert summary["completed"] is False and summary["steps"] == 0
    assert "participant 'msd'" in summary["error"], summary["error"]
    if bus == "in-process":  # the bus's summary says the participant exited with code 2, its log why
        assert "fmi2Instantiate returned NULL" in summary["error"], summary["error"]
    assert not (out / "msd.csv").exists()
    assert not [p.name for p in temp.iterdir() if p.name.startswith("skyground-fmu-")]


def test_an_fmi3_fmu_with_a_wrong_instantiation_token_says_so(tmp_path):
    """FMI 3.0: fmi3InstantiateCoSimulation returns NULL and logs through logMessage."""
    motor = build_c_fmu3(tmp_path)
    token = copy_fmu(motor, tmp_path / "token.fmu", edit_description(MOTOR3_GUID, MOTOR3_GUID.replace("f003", "f0ff")))
    out = tmp_path / "run"
    result = run_cli("run", str(scenario(tmp_path, token, start="", name="motor")), "--no-progress",
                     "--in-process", "--out", str(out))
    assert result.returncode == 2, result.stderr
    assert result.stderr.strip().splitlines() == [
        f"skyground: {tmp_path / 'broken.toml'}: participant 'motor' cannot start with these parameters: fmu: "
        "FMU 'token.fmu': fmi3InstantiateCoSimulation returned NULL: the FMU refused to instantiate (a GUID or "
        "instantiationToken that does not match its binary, missing resources) before step 0; "
        "the FMU logged: Wrong instantiationToken."], result.stderr
    assert "fmi3InstantiateCoSimulation" in read_summary(out)["error"]


def test_a_binary_that_cannot_be_loaded_is_named_as_the_archive_member(msd, tmp_path):
    """A corrupt shared library: the line names binaries/linux64/MassSpringDamper.so and
    the loader's reason, not the temporary folder it was extracted to (gone by then)."""
    corrupt = copy_fmu(msd, tmp_path / "corrupt.fmu",
                       lambda name, data: b"not an ELF file" if name.endswith(".so") else data)
    out = tmp_path / "run"
    result = run_cli("run", str(scenario(tmp_path, corrupt)), "--no-progress", "--out", str(out))
    assert result.returncode == 2, result.stderr
    first = result.stderr.strip().splitlines()[0]
    assert "FMU 'corrupt.fmu': cannot load binaries/linux64/MassSpringDamper.so:" in first, first
    assert "skyground-fmu-" not in result.stderr and "/tmp/" not in first.split("(log:")[0], first
    assert "Traceback" not in result.stderr
    assert read_summary(out)["error"] == "participant 'msd' exited with code 2 before the run started"


def test_unknown_variable(msd, tmp_path):
    line = refused(tmp_path, scenario(tmp_path, msd, start="x0 = 0.1, dampng = 0.3"),
                   "params.start.dampng", "'MassSpringDamper.fmu'", "no variable 'dampng'")
    extra = 'outputs = [{ variable = "xx" }]'
    line = refused(tmp_path, scenario(tmp_path, msd, extra=extra), "outputs[0].variable",
                   "'MassSpringDamper.fmu' has no variable 'xx'")
    assert "did you mean 'x'" in line


@pytest.mark.slow
def test_wrong_causality_and_type(msd, tmp_path):
    extra = '[[participants.params.inputs]]\nvariable = "x"\nkey = "state/quad1"\nfield = "position[0]"'
    refused(tmp_path, scenario(tmp_path, msd, extra=extra), "inputs[0].variable", "'x'",
            "causality 'output'", "must be input")
    refused(tmp_path, scenario(tmp_path, msd, start='x0 = "far"'), "start.x0", "'x0' is Real",
            "cannot take a str value")
    refused(tmp_path, scenario(tmp_path, msd, start="x = 1.0"), "start.x", "takes no start value")


@pytest.mark.slow
def test_an_fmu_returning_error_ends_the_run_with_one_line_and_keeps_the_outputs(msd, tmp_path):
    out = tmp_path / "run"
    toml = scenario(tmp_path, msd, start="x0 = 0.1, fail_at = 0.5")
    result = run_cli("run", str(toml), "--no-progress", "--out", str(out))
    assert result.returncode == 1, result.stderr
    assert "Traceback" not in result.stderr
    first = result.stderr.strip().splitlines()[0]
    assert "participant 'msd'" in first and "at step 50" in first, first
    assert "FMU 'MassSpringDamper.fmu': fmi2DoStep(t=0.5 s, h=0.005 s) returned fmi2Error at step 50" in first
    rows = (out / "msd.csv").read_text().splitlines()
    assert rows[0] == "t_s,x,v,n_steps" and len(rows) == 1 + 50  # steps 0..49 written
    assert rows[-1].startswith("0.5,")
    summary = read_summary(out)
    assert "msd" in summary["error"] and "step 50" in summary["error"]


def test_in_process_the_same_failure_is_reported_at_the_same_step(msd, tmp_path):
    out = tmp_path / "run"
    toml = scenario(tmp_path, msd, start="x0 = 0.1, fail_at = 0.25")
    result = run_cli("run", str(toml), "--no-progress", "--in-process", "--out", str(out))
    assert result.returncode == 1, result.stderr
    last = [line for line in result.stderr.splitlines() if line.startswith("skyground: run failed")]
    assert len(last) == 1 and "fmi2DoStep" in last[0] and "at step 25" in last[0], result.stderr
    assert "Traceback" not in result.stderr, result.stderr  # one line, as on the bus
    assert len((out / "msd.csv").read_text().splitlines()) == 1 + 25


@pytest.mark.slow
def test_an_fmu_that_crashes_its_process_ends_the_run_at_that_step(msd, tmp_path):
    """A SIGSEGV inside the FMU's C code at step 30: the run ends naming the participant and
    a step; the rows written before it stay (the FMU participant flushes every row).

    The step in the line is the coordinator's: under the one-hop barrier the participants
    run ahead of it, so it can name a step before the crash (2 of 9 runs here; 28 seen), never after.
    """
    out = tmp_path / "run"
    toml = scenario(tmp_path, msd, start="x0 = 0.1, crash_at = 0.3")
    result = run_cli("run", str(toml), "--no-progress", "--out", str(out))
    assert result.returncode == 1, result.stderr
    first = result.stderr.strip().splitlines()[0]
    match = re.fullmatch(r"skyground: run failed: participant 'msd' was killed by SIGSEGV at step (\d+)", first)
    assert match and 20 <= int(match.group(1)) <= 30, first
    rows = (out / "msd.csv").read_text().splitlines()
    assert len(rows) == 1 + 30 and rows[-1].startswith("0.3,")
