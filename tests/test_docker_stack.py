"""The container deployment of docker/, run on a Docker engine: build, plain and secure stacks.

Marked ``docker`` (and ``slow``). A Docker engine is needed: the one running, or one this
module starts (``dockerd`` in the background, as root, stopped again at the end); without
either the tests are skipped with the reason. The image is built with compose from
docker/Dockerfile on ``python:3.11-slim`` where that is present or can be pulled, else on
the Debian base docker/build-base.sh makes (debootstrap) where no image registry answers.
The host's CA bundle goes into the build (docker/build-ca/, for a TLS-inspecting proxy
between pip and the package index) and is checked to be absent from the final image.

Each stack runs ``compose up --exit-code-from coordinator`` (exit 0 wanted) under its own
project name and a free host port for the router, and is always taken down (``down -v``):
no container, network or volume of it is left. The coordinator's outputs are compared with
the same scenario run without containers (coordinator and the two external participants as
processes on loopback, no router):

* compared byte for byte: ``scenario.toml``, and ``summary.json`` without the keys it
  lists as nondeterministic (``nondeterministic_keys``: wall and start-up times, rtf, the
  barrier's timings and mode, CPU, software versions), serialised canonically;
* not compared: ``logs/`` (process logs and the external participants' configs, which
  hold run ids and endpoints).
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from bridge.connection import free_loopback_endpoint
from bus_helpers import assert_lockstep, deterministic
from conftest import REPO, read_summary, run_cli

# one xdist worker for the module: one engine, one image build; the first test's setup
# may debootstrap and build (pyproject's 300 s per test would cut it)
pytestmark = [pytest.mark.docker, pytest.mark.slow, pytest.mark.xdist_group("docker"), pytest.mark.timeout(2400)]

DOCKER = REPO / "docker"
PLAIN = DOCKER / "docker-compose.yml"
SECURE = DOCKER / "docker-compose.secure.yml"
SCENARIO = DOCKER / "scenarios" / "pingpong-split.toml"
EXTERNAL = ("charlie", "delta")  # the scenario's external participants: services of the stacks
OUT = "/runs/pingpong"  # the coordinator's --out in both compose files
DEFAULT_BASE = "python:3.11-slim"
LOCAL_BASE = "skyground-base:bookworm"  # docker/build-base.sh's default
HOST_CA_BUNDLE = Path("/etc/ssl/certs/ca-certificates.crt")
BUILD_CA = DOCKER / "build-ca" / "pytest-host-bundle.crt"
ENGINE_START_S = 60.0
BUILD_S = 1200.0  # debootstrap, pip through a proxy, on a shared 2-core machine
STACK_S = 300.0  # 2000 steps; containers start in seconds
DOWN_S = 120.0
COMPARED = ("scenario.toml", "summary.json (deterministic keys)")


def _docker(*args: str, timeout: float = 60.0, **kwargs) -> subprocess.CompletedProcess:
    return subprocess.run(["docker", *args], capture_output=True, text=True, timeout=timeout, **kwargs)


def _engine_answers() -> bool:
    try:
        return _docker("info", timeout=30).returncode == 0
    except subprocess.TimeoutExpired:
        return False


@pytest.fixture(scope="module")
def engine(tmp_path_factory):
    """A running Docker engine: the one there is, or ``dockerd`` started here."""
    if shutil.which("docker") is None:
        pytest.skip("no docker command (Debian: apt-get install docker.io)")
    if _engine_answers():
        yield
        return
    if os.geteuid() != 0 or shutil.which("dockerd") is None:
        pytest.skip("no Docker engine running, and none can be started here (needs root and dockerd)")
    log_path = tmp_path_factory.mktemp("dockerd") / "dockerd.log"
    with open(log_path, "wb") as log:
        dockerd = subprocess.Popen(["dockerd"], stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    deadline = time.monotonic() + ENGINE_START_S
    while not _engine_answers():
        if dockerd.poll() is not None or time.monotonic() > deadline:
            if dockerd.poll() is None:
                dockerd.terminate()
                dockerd.wait(30)
            lines = log_path.read_text(errors="replace").strip().splitlines()
            pytest.skip(f"dockerd did not start: {lines[-1] if lines else 'no output'}")
        time.sleep(0.5)
    try:
        yield
    finally:
        dockerd.send_signal(signal.SIGTERM)
        try:
            dockerd.wait(60)
        except subprocess.TimeoutExpired:
            dockerd.kill()
            dockerd.wait(10)


def _compose_command() -> list[str] | None:
    """Compose v2 (``docker compose``) if installed, else docker-compose 1.29."""
    try:
        if _docker("compose", "version", timeout=30).returncode == 0:
            return ["docker", "compose"]
    except subprocess.TimeoutExpired:
        pass
    return ["docker-compose"] if shutil.which("docker-compose") else None


@pytest.fixture(scope="module")
def compose_command(engine) -> list[str]:
    command = _compose_command()
    if command is None:
        pytest.skip("neither `docker compose` (v2) nor docker-compose (1.29) is installed")
    return command


def _base_image() -> str:
    """``python:3.11-slim`` if present or pullable, else the local Debian base (made now
    if it is missing, by docker/build-base.sh)."""
    for image in (DEFAULT_BASE, LOCAL_BASE):
        if _docker("image", "inspect", image).returncode == 0:
            return image
    if _docker("pull", DEFAULT_BASE, timeout=300).returncode == 0:
        return DEFAULT_BASE
    if shutil.which("debootstrap") is None:
        pytest.skip(f"{DEFAULT_BASE} cannot be pulled and debootstrap is missing for {LOCAL_BASE}")
    made = subprocess.run([str(DOCKER / "build-base.sh"), LOCAL_BASE], capture_output=True, text=True,
                          timeout=BUILD_S)
    assert made.returncode == 0, made.stderr
    return LOCAL_BASE


@pytest.fixture(scope="module")
def image(compose_command) -> str:
    """skyground:0.1.0 built by compose (the documented command), with the host's CA bundle
    trusted in the build stage only."""
    base = _base_image()
    env = dict(os.environ, SKYGROUND_BASE_IMAGE=base)
    if HOST_CA_BUNDLE.is_file():
        shutil.copyfile(HOST_CA_BUNDLE, BUILD_CA)
    try:
        started = time.monotonic()
        built = subprocess.run([*compose_command, "-f", str(PLAIN), "build"], capture_output=True, text=True,
                               timeout=BUILD_S, env=env)
        print(f"image built on {base} in {time.monotonic() - started:.1f} s", file=sys.stderr)
        assert built.returncode == 0, built.stdout[-3000:] + built.stderr[-3000:]
    finally:
        BUILD_CA.unlink(missing_ok=True)
    name = "skyground:0.1.0"
    assert _docker("image", "inspect", name).returncode == 0
    return name


def _project_resources(project: str) -> dict[str, list[str]]:
    label = f"label=com.docker.compose.project={project}"
    return {
        "containers": _docker("ps", "-aq", "--filter", label).stdout.split(),
        "networks": _docker("network", "ls", "-q", "--filter", label).stdout.split(),
        "volumes": _docker("volume", "ls", "-q", "--filter", label).stdout.split(),
    }


def _run_stack(compose_command: list[str], file: Path, out: Path, extra_env: dict | None = None) -> dict:
    """``compose up --exit-code-from coordinator`` of ``file``; the coordinator's outputs
    copied to ``out``; always ``down -v``. Returns the summary."""
    project = f"sgtest{os.getpid()}{file.stem.replace('docker-compose', '').replace('.', '')}"
    port = free_loopback_endpoint().rsplit(":", 1)[1]
    env = dict(os.environ, SKYGROUND_ROUTER_PORT=port, **(extra_env or {}))
    base = [*compose_command, "-p", project, "-f", str(file)]
    try:
        started = time.monotonic()
        up = subprocess.run([*base, "up", "--no-build", "--exit-code-from", "coordinator"], capture_output=True,
                            text=True, timeout=STACK_S, env=env)
        print(f"{file.name}: up in {time.monotonic() - started:.1f} s", file=sys.stderr)
        assert up.returncode == 0, up.stdout[-4000:] + up.stderr[-2000:]
        (coordinator,) = _docker("ps", "-aq", "--filter", f"label=com.docker.compose.project={project}",
                                 "--filter", "label=com.docker.compose.service=coordinator").stdout.split()
        copied = _docker("cp", f"{coordinator}:{OUT}", str(out))
        assert copied.returncode == 0, copied.stderr
    finally:
        down = subprocess.run([*base, "down", "-v", "--remove-orphans", "--timeout", "30"], capture_output=True,
                              text=True, timeout=DOWN_S, env=env)
        assert down.returncode == 0, down.stderr
        assert _project_resources(project) == {"containers": [], "networks": [], "volumes": []}
    return read_summary(out)


@pytest.fixture(scope="module")
def uncontainerised(tmp_path_factory) -> Path:
    """The same scenario without containers or router: the coordinator on loopback, the
    external participants started as `python -m bridge.runner` processes."""
    out = tmp_path_factory.mktemp("uncontainerised") / "pingpong"
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, (str(REPO), os.environ.get("PYTHONPATH")))))
    coordinator = subprocess.Popen([sys.executable, "-m", "skyground", "run", str(SCENARIO), "--out", str(out),
                                    "--no-progress"], cwd=REPO, env=env, stdout=subprocess.PIPE,
                                   stderr=subprocess.PIPE, text=True)
    runners = []
    try:
        for name in EXTERNAL:
            config = out / "logs" / f"{name}.config.json"
            deadline = time.monotonic() + 60
            while not (config.is_file() and config.stat().st_size):
                assert coordinator.poll() is None and time.monotonic() < deadline, "no config for " + name
                time.sleep(0.2)
            runners.append(subprocess.Popen([sys.executable, "-m", "bridge.runner", "--config", str(config),
                                             "--out-dir", str(out)], cwd=REPO, env=env))
        _, stderr = coordinator.communicate(timeout=STACK_S)
        assert coordinator.returncode == 0, stderr
        assert [runner.wait(30) for runner in runners] == [0] * len(runners)
    finally:
        for proc in [coordinator, *runners]:
            if proc.poll() is None:
                proc.kill()
                proc.wait(10)
    return out


def _assert_same_outputs(containers: Path, reference: Path) -> None:
    assert (containers / "scenario.toml").read_bytes() == (reference / "scenario.toml").read_bytes()
    canonical = [json.dumps(deterministic(read_summary(folder)), sort_keys=True, indent=1).encode()
                 for folder in (containers, reference)]
    assert canonical[0] == canonical[1]
    outputs = sorted(p.relative_to(containers).as_posix() for p in containers.rglob("*")
                     if p.is_file() and p.relative_to(containers).parts[0] != "logs")
    assert outputs == ["scenario.toml", "summary.json"], f"outputs not compared: {outputs}"


def _report(name: str, summary: dict) -> None:
    print(f"{name}: {summary['steps']} steps, rtf {summary['rtf']}, wall {summary['wall_time_s']} s",
          file=sys.stderr)


def test_the_plain_stack_equals_the_run_without_containers(compose_command, image, uncontainerised, tmp_path):
    summary = _run_stack(compose_command, PLAIN, tmp_path / "plain")
    _report("plain stack", summary)

    assert summary["completed"] and summary["stopped_by"] is None and summary["steps"] == 2000
    assert_lockstep(summary)
    _assert_same_outputs(tmp_path / "plain", uncontainerised)


def test_the_secure_stack_with_read_only_certificates_equals_it_too(compose_command, image, uncontainerised,
                                                                     tmp_path):
    certs = tmp_path / "certs"
    made = run_cli("certs", "init", str(certs), "--scenario", str(SCENARIO), "--host", "router")
    assert made.returncode == 0, made.stderr
    if os.geteuid() == 0:
        # the keys (0600) are read by the image's user, uid 1000 (docker-compose.secure.yml)
        for path in [certs, *certs.iterdir()]:
            os.chown(path, 1000, 1000)
    summary = _run_stack(compose_command, SECURE, tmp_path / "secure", {"SKYGROUND_CERTS": str(certs)})
    _report("secure stack", summary)

    assert summary["completed"] and summary["stopped_by"] is None and summary["steps"] == 2000
    assert summary["barrier"]["mode"] == "tick"  # a secure run's barrier: the run was secure
    assert_lockstep(summary)
    _assert_same_outputs(tmp_path / "secure", uncontainerised)


def test_the_image_holds_no_build_certificate(image):
    """The CA bundle given to the build stage is in no layer of the final image."""
    history = _docker("history", "--no-trunc", image)
    assert history.returncode == 0 and "build-ca" not in history.stdout
    found = _docker("run", "--rm", image, "sh", "-c",
                    "ls -d /src 2>/dev/null; find / -xdev \\( -name 'pytest-host-bundle.crt' -o -name 'bundle.pem'"
                    " -o -name build-ca \\) -print 2>/dev/null; skyground router --help > /dev/null && echo ok",
                    timeout=120)
    assert found.stdout.split() == ["ok"], found.stdout + found.stderr
