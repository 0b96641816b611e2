"""Broken FMUs give the project's one-line errors and exit codes, and leave no process.

Before step 0 (exit 2, nothing run, no output folder): a missing file, a file that is not
an FMU, a bad modelDescription.xml, a variable that does not exist, a wrong causality, a
wrong type. During the run (exit 1): an FMU whose fmi2DoStep returns fmi2Error from a
given time; the outputs up to that step stay readable.
"""

from __future__ import annotations

import re
import zipfile
from pathlib import Path

import pytest

from conftest import read_summary, run_cli
from fmu_helpers import build_c_fmu, model_description

pytestmark = pytest.mark.usefixtures("no_leftover_processes")


@pytest.fixture(scope="module")
def msd(tmp_path_factory) -> Path:
    return build_c_fmu(tmp_path_factory.mktemp("fmus"), "MassSpringDamper")


def scenario(tmp_path: Path, fmu: Path | str, start: str = "x0 = 0.1", extra: str = "") -> Path:
    path = tmp_path / "broken.toml"
    path.write_text(f"""
seed = 1
step_s = 0.01
duration_s = 1.0

[[participants]]
name = "msd"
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


def test_model_exchange_only_is_refused(msd, tmp_path):
    text = model_description("MassSpringDamper").replace(
        '<CoSimulation modelIdentifier="MassSpringDamper" canHandleVariableCommunicationStepSize="true"/>',
        '<ModelExchange modelIdentifier="MassSpringDamper"/>')
    me = tmp_path / "me.fmu"
    with zipfile.ZipFile(me, "w") as dst:
        dst.writestr("modelDescription.xml", text)
    refused(tmp_path, scenario(tmp_path, me), "me.fmu", "model exchange is not supported")


def test_unknown_variable(msd, tmp_path):
    line = refused(tmp_path, scenario(tmp_path, msd, start="x0 = 0.1, dampng = 0.3"),
                   "params.start.dampng", "'MassSpringDamper.fmu'", "no variable 'dampng'")
    extra = 'outputs = [{ variable = "xx" }]'
    line = refused(tmp_path, scenario(tmp_path, msd, extra=extra), "outputs[0].variable",
                   "'MassSpringDamper.fmu' has no variable 'xx'")
    assert "did you mean 'x'" in line


def test_wrong_causality_and_type(msd, tmp_path):
    extra = '[[participants.params.inputs]]\nvariable = "x"\nkey = "state/quad1"\nfield = "position[0]"'
    refused(tmp_path, scenario(tmp_path, msd, extra=extra), "inputs[0].variable", "'x'",
            "causality 'output'", "must be input")
    refused(tmp_path, scenario(tmp_path, msd, start='x0 = "far"'), "start.x0", "'x0' is Real",
            "cannot take a str value")
    refused(tmp_path, scenario(tmp_path, msd, start="x = 1.0"), "start.x", "takes no start value")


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
