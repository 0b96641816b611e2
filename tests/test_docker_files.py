"""docker/ checked without a Docker engine: every name the files use must exist.

The compose file, Dockerfile and zenohd config are parsed and cross-checked against the
repository and the real CLI: files copied or mounted exist, commands name real modules,
subcommands, options and scenarios, ports agree, and the external participants of the
coordinator's scenario are exactly the participant services.
"""

from __future__ import annotations

import argparse
import importlib.metadata
import importlib.util
import json
import re
import shlex
import shutil
import subprocess
import time
import tomllib
from pathlib import Path, PurePosixPath

import pytest
import zenoh

from bridge.runner import process as runner  # main, run and RunnerConfig of python -m bridge.runner
from bridge import scenario as scenarios
from skyground.cli import build_parser
from conftest import REPO, run_cli

yaml = pytest.importorskip("yaml")

DOCKER = REPO / "docker"
COMPOSE = DOCKER / "docker-compose.yml"
DOCKERFILE = DOCKER / "Dockerfile"
ZENOHD = DOCKER / "zenohd.json5"


def _load_compose(path: Path) -> dict:
    """A compose file as compose reads it with none of its variables set: ``${VAR:-default}``
    is ``default`` (SKYGROUND_BASE_IMAGE, SKYGROUND_ROUTER_PORT, SKYGROUND_CERTS)."""
    return yaml.safe_load(re.sub(r"\$\{[A-Z_]+:-([^}]*)\}", r"\1", path.read_text()))


@pytest.fixture(scope="module")
def compose() -> dict:
    return _load_compose(COMPOSE)


def _instructions() -> list[tuple[str, str]]:
    """(instruction, arguments) pairs, continuation lines joined, comments dropped."""
    text = re.sub(r"\\\n", " ", DOCKERFILE.read_text())
    lines = [line.strip() for line in text.splitlines()]
    return [tuple(line.split(None, 1)) for line in lines if line and not line.startswith("#")]


def _stages() -> list[list[tuple[str, str]]]:
    """The Dockerfile's build stages, each its instructions from its FROM on."""
    stages = []
    for instruction, args in _instructions():
        if instruction == "FROM":
            stages.append([])
        if stages:
            stages[-1].append((instruction, args))
    return stages


@pytest.fixture(scope="module")
def build_stage() -> list[tuple[str, str]]:
    """The stage that installs the project (``pip install .``)."""
    (stage,) = [s for s in _stages() if any(i == "RUN" and "pip install ." in a for i, a in s)]
    return stage


@pytest.fixture(scope="module")
def dockerfile() -> list[tuple[str, str]]:
    """The final image's stage: what every container runs."""
    return _stages()[-1]


def _services(compose: dict) -> dict:
    return compose["services"]


def _image_workdir_paths(dockerfile) -> dict[str, Path]:
    """Image path -> repository path for every COPY (sources relative to the context)."""
    context = (DOCKER / ".." ).resolve()  # compose: build.context = ".."
    workdir = PurePosixPath("/")
    mapping = {}
    for instruction, args in dockerfile:
        if instruction == "WORKDIR":
            workdir = workdir / args
        elif instruction == "COPY":
            *sources, dest = shlex.split(args)
            if any(s.startswith("--from") for s in sources):
                continue  # from another stage, not from the context
            target = workdir / dest
            for source in sources:
                src = context / source
                if dest.endswith("/") and len(sources) > 1:
                    mapping[str(target / Path(source).name)] = src
                else:
                    mapping[str(target)] = src
    return mapping


def _skyground_services(compose: dict) -> dict:
    """The services of the run (coordinator and participants): every one but the router."""
    return {name: s for name, s in _services(compose).items()
            if s.get("image", "").startswith("skyground") and name != "router"}


def _argv(service: dict) -> list[str]:
    """The argv a participant service execs after its wait-for-config entrypoint."""
    command = service["command"]
    return command[1:] if service.get("entrypoint") else command


# -- Dockerfile --------------------------------------------------------------------------


def test_dockerfile_base_image_is_an_argument_of_both_stages():
    """``--build-arg BASE_IMAGE=...`` (docker/build-base.sh's image where no registry is
    reachable) changes the base of the build and the final image alike."""
    assert _instructions()[0] == ("ARG", "BASE_IMAGE=python:3.11-slim")
    assert [stage[0][1].split()[0] for stage in _stages()] == ["${BASE_IMAGE}", "${BASE_IMAGE}"]


def test_dockerfile_copy_sources_exist():
    copies = [a for i, a in _instructions() if i == "COPY" and not a.startswith("--from")]
    assert copies, "the Dockerfile copies nothing"
    for args in copies:
        for source in shlex.split(args)[:-1]:
            assert (REPO / source).exists(), f"COPY source {source} does not exist"


def test_dockerfile_copies_everything_pip_install_needs(build_stage):
    """pyproject's packages and its readme must be in the build stage before `pip install .`."""
    project = tomllib.loads((REPO / "pyproject.toml").read_text())
    mapping = _image_workdir_paths(build_stage)
    copied = {src.resolve() for src in mapping.values()}
    needed = {REPO / "pyproject.toml", REPO / project["project"]["readme"]}
    needed |= {REPO / pattern.rstrip("*") for pattern in project["tool"]["setuptools"]["packages"]["find"]["include"]}
    assert needed <= copied, f"not copied: {sorted(str(p) for p in needed - copied)}"
    install = next(n for n, (i, a) in enumerate(build_stage) if i == "RUN" and "pip install ." in a)
    last_package_copy = max(
        n for n, (i, a) in enumerate(build_stage)
        if i == "COPY" and any(p.name in a for p in needed)
    )
    assert last_package_copy < install, "pip install runs before the sources are copied"


def test_the_final_image_takes_the_venv_and_no_build_certificate(build_stage, dockerfile):
    """The extra CA certificates of docker/build-ca/ reach the build stage only."""
    assert any(i == "COPY" and "build-ca" in a for i, a in build_stage)
    copies = [shlex.split(a) for i, a in dockerfile if i == "COPY"]
    assert ["--from=build", "/opt/skyground/venv", "/opt/skyground/venv"] in copies
    assert not any("build-ca" in " ".join(c) for c in copies)
    assert "/opt/skyground/venv/bin" in dict(i.split("=", 1) for i in _env(dockerfile))["PATH"]


def _env(stage) -> list[str]:
    return [item for i, a in stage if i == "ENV" for item in a.split()]


def test_dockerignore_keeps_what_the_dockerfile_copies():
    ignore = (REPO / ".dockerignore").read_text().splitlines()
    allowed = {line[1:].rstrip("/") for line in ignore if line.startswith("!")}
    for instruction, args in _instructions():
        if instruction == "COPY" and not args.startswith("--from"):
            for source in shlex.split(args)[:-1]:
                assert source.rstrip("/") in allowed, f"{source} is copied but excluded from the context"


# -- compose ------------------------------------------------------------------------------


def test_compose_builds_from_this_dockerfile(compose):
    for name, service in _skyground_services(compose).items():
        build = service["build"]
        context = (DOCKER / build["context"]).resolve()
        assert context == REPO, f"{name}: build context {context} is not the repository"
        assert (context / build["dockerfile"]).resolve() == DOCKERFILE.resolve()


def _router_args(service: dict) -> argparse.Namespace:
    """The router service's command, parsed by the real ``skyground`` parser."""
    assert service["command"][0] == "skyground"
    args = build_parser().parse_args(service["command"][1:])
    assert args.command == "router" and args.probe is None
    return args


def test_router_service_is_skyground_router_on_the_zenohd_config(compose):
    router = _services(compose)["router"]
    assert router["image"] == _services(compose)["coordinator"]["image"]
    assert router["build"] == _services(compose)["coordinator"]["build"]
    mounts = dict(volume.rsplit(":", 2)[:2] if volume.count(":") == 2 else volume.split(":")
                  for volume in router["volumes"])
    config_arg = str(_router_args(router).config)
    assert config_arg in mounts.values()
    host_file = next(h for h, c in mounts.items() if c == config_arg)
    assert (DOCKER / host_file).resolve() == ZENOHD.resolve()


def _router_port(compose) -> int:
    config = zenoh.Config.from_file(str(ZENOHD))  # zenoh itself must accept the file
    assert json.loads(config.get_json("mode")) == "router"
    assert json.loads(config.get_json("scouting/multicast/enabled")) is False
    (endpoint,) = json.loads(config.get_json("listen/endpoints"))
    match = re.fullmatch(r"tcp/0\.0\.0\.0:(\d+)", endpoint)
    assert match, f"the router must listen on every interface, not {endpoint}"
    return int(match.group(1))


@pytest.mark.skipif(shutil.which("docker-compose") is None, reason="docker-compose (1.29) is not installed")
@pytest.mark.parametrize("path", [COMPOSE, DOCKER / "docker-compose.secure.yml"], ids=lambda p: p.name)
def test_docker_compose_1_29_accepts_the_file(path):
    """Debian's docker-compose 1.29 refuses what Compose v2 added (a top-level `name:`);
    `config` validates without an engine."""
    checked = subprocess.run(["docker-compose", "-f", str(path), "config", "-q"], capture_output=True, text=True,
                             timeout=60)
    assert checked.returncode == 0, checked.stderr


def test_the_documented_zenohd_alternative_matches_the_installed_zenoh():
    """The compose files name eclipse/zenoh as the alternative router: zenoh's wire
    protocol is only promised within a release line, so its tag is the Python package's."""
    installed = importlib.metadata.version("eclipse-zenoh")
    for path in (COMPOSE, DOCKER / "docker-compose.secure.yml"):
        tags = re.findall(r"eclipse/zenoh:(\S+)", path.read_text())
        assert tags, f"{path.name} does not name the zenohd alternative"
        assert all(tag.split(".")[:2] == installed.split(".")[:2] for tag in tags), (tags, installed)


def test_router_ports_match_zenohd_config(compose):
    port = _router_port(compose)
    published = [str(p).split(":") for p in _services(compose)["router"]["ports"]]
    assert [str(port), str(port)] in published


def _connect_endpoints(argv: list[str]) -> list[str]:
    return [argv[i + 1] for i, a in enumerate(argv) if a == "--connect"]


def test_every_skyground_process_connects_to_the_router_service(compose):
    port = _router_port(compose)
    services = _skyground_services(compose)
    assert services
    for name, service in services.items():
        endpoints = _connect_endpoints(_argv(service))
        assert endpoints == [f"tcp/router:{port}"], f"{name}: --connect {endpoints}"
        assert "router" in service["depends_on"], f"{name} may start before the router"


def _coordinator_args(compose) -> argparse.Namespace:
    argv = _services(compose)["coordinator"]["command"]
    assert argv[0] == "skyground"
    args = build_parser().parse_args(argv[1:])  # SystemExit on a bad subcommand/option
    assert args.command == "run"
    return args


def _image_path_to_repo(dockerfile, image_path: str) -> Path:
    for dest, src in sorted(_image_workdir_paths(dockerfile).items(), key=lambda kv: -len(kv[0])):
        if image_path == dest or image_path.startswith(dest + "/"):
            return src / PurePosixPath(image_path).relative_to(dest)
    raise AssertionError(f"{image_path} is not in the image")


def _coordinator_scenario(compose, dockerfile) -> scenarios.Scenario:
    name = _coordinator_args(compose).scenario
    if name in scenarios.bundled_scenarios():
        return scenarios.load(name)
    return scenarios.load(str(_image_path_to_repo(dockerfile, name)))


@pytest.mark.slow
def test_coordinator_command_is_a_real_run_of_a_real_scenario(compose, dockerfile):
    args = _coordinator_args(compose)
    scenario = _coordinator_scenario(compose, dockerfile)
    assert scenario.name in run_cli("list").stdout.split(), "the scenario is not bundled pingpong"
    assert args.out is not None and str(args.out).startswith("/runs/")
    mounts = [v.split(":")[1] for v in _services(compose)["coordinator"]["volumes"]]
    assert "/runs" in mounts


def test_split_scenario_is_the_bundled_one_but_for_external(compose, dockerfile):
    """So a compose run has the digests of `skyground run pingpong` on one machine."""
    split = _coordinator_scenario(compose, dockerfile)
    bundled = scenarios.load(split.name)
    strip = lambda s: [(p.name, p.module, p.params) for p in s.participants]
    assert strip(split) == strip(bundled)
    assert (split.seed, split.step_us, split.duration_s, split.timeout_s) == (
        bundled.seed, bundled.step_us, bundled.duration_s, bundled.timeout_s)
    assert any(p.external for p in split.participants)
    assert not all(p.external for p in split.participants)


def test_participant_services_are_exactly_the_external_participants(compose, dockerfile):
    scenario = _coordinator_scenario(compose, dockerfile)
    external = {p.name for p in scenario.participants if p.external}
    out = str(_coordinator_args(compose).out)
    services = {n: s for n, s in _skyground_services(compose).items() if n != "coordinator"}
    started = {}
    for name, service in services.items():
        argv = _argv(service)
        assert argv[:3] == ["python", "-m", "bridge.runner"], f"{name}: {argv}"
        assert importlib.util.find_spec(argv[2]) is not None
        options = argv[3:]
        runner_parser_options = {"--config", "--connect", "--out-dir"}
        assert set(options[::2]) <= runner_parser_options, f"{name}: unknown runner option"
        config = options[options.index("--config") + 1]
        # the file the launcher writes for that participant, on the shared volume
        match = re.fullmatch(re.escape(out) + r"/logs/([A-Za-z0-9_-]+)\.config\.json", config)
        assert match, f"{name}: --config {config} is not a file the coordinator writes"
        # the entrypoint waits for that very file
        assert service["command"][0] == config
        assert "runs:/runs" in service["volumes"]
        assert "coordinator" in service["depends_on"]
        started[match.group(1)] = name
    assert set(started) == external, "every external participant needs a service, and only those"


def test_runner_accepts_the_participant_service_arguments(compose, monkeypatch, tmp_path):
    """Parse each service's runner arguments with the runner's own parser."""
    seen = []

    def fake_run(config, term=None):
        seen.append(config)
        return 0

    monkeypatch.setattr(runner, "run", fake_run)
    monkeypatch.setattr(runner, "_die_with_parent", lambda: None)
    config = runner.RunnerConfig(
        run_id="r1", name="x", module="mission.pingpong", params={}, seed=1, step_us=10000,
        out_dir="/nowhere", scenario="pingpong", participants=("x",), connection={},
    )
    services = {n: s for n, s in _skyground_services(compose).items() if n != "coordinator"}
    for name, service in services.items():
        argv = list(_argv(service)[3:])
        file = tmp_path / f"{name}.json"
        file.write_text(config.to_json())
        argv[argv.index("--config") + 1] = str(file)
        argv[argv.index("--out-dir") + 1] = str(tmp_path / name)
        assert runner.main(argv) == 0
    assert len(seen) == len(services)
    assert all(c.connection["connect"] == ["tcp/router:7447"] for c in seen)


@pytest.mark.slow
def test_participant_entrypoint_waits_for_the_config_then_execs(compose, tmp_path):
    """Run each service's entrypoint with sh: nothing happens until the file appears."""
    services = {n: s for n, s in _skyground_services(compose).items() if n != "coordinator"}
    for name, service in services.items():
        entry = [part.replace("$$", "$") for part in service["entrypoint"]]  # compose's $ escape
        config = tmp_path / f"{name}.config.json"
        marker = tmp_path / f"{name}.ran"
        proc = subprocess.Popen([*entry, str(config), "touch", str(marker)])
        try:
            time.sleep(1.0)
            assert proc.poll() is None and not marker.exists(), f"{name} did not wait"
            config.write_text("{}")
            assert proc.wait(5) == 0
            assert marker.exists(), f"{name} did not exec its command"
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()


def _probe_args(service: dict) -> argparse.Namespace:
    test = service["healthcheck"]["test"]
    assert test[:2] == ["CMD", "skyground"]
    args = build_parser().parse_args(test[2:])
    assert args.command == "router" and args.probe is not None
    return args


def test_router_healthcheck_probes_its_listen_port(compose):
    """The router is healthy once a zenoh session reaches it on the port it listens on,
    and every skyground service waits for that, not only for the container to start."""
    port = _router_port(compose)
    router = _services(compose)["router"]
    assert _probe_args(router).probe == f"tcp/127.0.0.1:{port}"
    # a probe is a Python start and a zenoh session: seconds on a busy host
    assert _seconds(router["healthcheck"]["timeout"]) >= 5.0
    for name, service in _skyground_services(compose).items():
        depends = service["depends_on"]
        assert isinstance(depends, dict), f"{name}: depends_on without conditions"
        assert depends["router"]["condition"] == "service_healthy", name


def _seconds(text: str) -> float:
    match = re.fullmatch(r"(\d+(?:\.\d+)?)(ms|s|m)", str(text))
    assert match, f"unexpected duration {text!r}"
    return float(match.group(1)) * {"ms": 1e-3, "s": 1.0, "m": 60.0}[match.group(2)]


def test_coordinator_has_time_to_write_its_summary_on_sigterm(compose):
    """compose stops containers with SIGTERM (also under --abort-on-container-exit); the
    launcher stops the run and its children and writes summary.json, which may take its
    whole stop ladder: the grace for clean exits, then SIGTERM's and SIGKILL's waits."""
    from bridge import launcher

    coordinator = _services(compose)["coordinator"]
    ladder = launcher.GRACE_S + 3.0 + 5.0  # _Children.stop_all
    assert _seconds(coordinator["stop_grace_period"]) > ladder + 5.0
    assert "init" in coordinator or coordinator.get("init") is True
    assert signal_name_stops_run("SIGTERM")


def signal_name_stops_run(name: str) -> bool:
    """Whether the launcher handles ``name`` as a stop (rather than dying by it)."""
    import signal

    from bridge.stop_signals import STOP_SIGNALS

    return getattr(signal, name) in STOP_SIGNALS


# -- the secure variant (docker-compose.secure.yml) ---------------------------------------

SECURE = DOCKER / "docker-compose.secure.yml"
CERTS_MOUNT = "/certs"


@pytest.fixture(scope="module")
def secure() -> dict:
    return _load_compose(SECURE)


@pytest.fixture(scope="module")
def secure_certs(tmp_path_factory, compose, dockerfile) -> Path:
    """What `skyground certs init docker/certs --scenario ... --host router` writes."""
    from bridge.security.cli import ROUTER_CONFIG

    folder = tmp_path_factory.mktemp("docker") / "certs"
    scenario = _image_path_to_repo(dockerfile, _coordinator_args(compose).scenario)
    made = run_cli("certs", "init", str(folder), "--scenario", str(scenario), "--host", "router")
    assert made.returncode == 0, made.stderr
    assert (folder / ROUTER_CONFIG).is_file()
    return folder


def test_secure_compose_is_the_plain_one_over_tls(compose, secure):
    """Same services, images, scenario and outputs; only the bus and the mounts differ."""
    plain, tls = _services(compose), _services(secure)
    assert set(plain) == set(tls)
    assert tls["router"]["image"] == plain["router"]["image"]
    assert tls["router"]["build"] == plain["router"]["build"]
    for name in _skyground_services(compose):
        assert _skyground_services(secure)[name]["build"] == plain[name]["build"]
        argv, argv_tls = _argv(plain[name]), _argv(tls[name])
        i = argv_tls.index("--tls")
        assert argv_tls[i + 1] == CERTS_MOUNT
        stripped = [a.replace("tls/", "tcp/", 1) for a in argv_tls[:i] + argv_tls[i + 2:]]
        assert stripped == argv, name
        assert "./certs:/certs:ro" in tls[name]["volumes"], f"{name} does not see the certificates"
        assert tls[name]["depends_on"] == plain[name]["depends_on"]
    plain_check, tls_check = dict(plain["router"]["healthcheck"]), dict(tls["router"]["healthcheck"])
    assert plain_check.pop("test") != tls_check.pop("test") and plain_check == tls_check


def test_secure_router_runs_the_generated_config_from_the_certs_mount(secure, secure_certs):
    from bridge.security import cli as certs_cli

    router = _services(secure)["router"]
    config_arg = str(_router_args(router).config)
    host, target, mode = router["volumes"][0].split(":")
    assert (host, mode) == ("./certs", "ro")
    # certs init writes the router's config with the paths of that mount (its default)
    assert config_arg == f"{target}/{certs_cli.ROUTER_CONFIG}"
    config = zenoh.Config.from_file(str(secure_certs / certs_cli.ROUTER_CONFIG))
    tls = json.loads(config.get_json("transport/link/tls"))
    assert tls["listen_certificate"] == f"{target}/router.crt" and tls["enable_mtls"] is True
    (endpoint,) = json.loads(config.get_json("listen/endpoints"))
    assert endpoint == "tls/0.0.0.0:7447"
    assert ["7447", "7447"] in [str(p).split(":") for p in router["ports"]]
    assert json.loads(config.get_json("access_control/default_permission")) == "deny"
    # the health probe speaks TLS, with the router's certificate from that mount
    probe = _probe_args(router)
    assert probe.probe == "tls/127.0.0.1:7447" and str(probe.tls) == target
    assert (secure_certs / "router.crt").is_file()


def test_secure_compose_commands_parse_with_the_real_parsers(secure, secure_certs, monkeypatch, tmp_path):
    coordinator = build_parser().parse_args(_services(secure)["coordinator"]["command"][1:])
    assert coordinator.connect == ["tls/router:7447"] and str(coordinator.tls) == CERTS_MOUNT
    seen = []
    monkeypatch.setattr(runner, "run", lambda config, term=None: seen.append(config) or 0)
    monkeypatch.setattr(runner, "_die_with_parent", lambda: None)
    for name, service in _skyground_services(secure).items():
        if name == "coordinator":
            continue
        config = runner.RunnerConfig(
            run_id="r1", name=name, module="mission.pingpong", params={}, seed=1, step_us=10000,
            out_dir="/nowhere", scenario="pingpong", participants=(name,),
            connection={"mode": "client", "connect": ["tls/router:7447"], "listen": [],
                        "tls": {"dir": CERTS_MOUNT, "name": name}},
        )
        argv = list(_argv(service)[3:])
        file = tmp_path / f"{name}.json"
        file.write_text(config.to_json())
        argv[argv.index("--config") + 1] = str(file)
        argv[argv.index("--out-dir") + 1] = str(tmp_path / name)
        argv[argv.index("--tls") + 1] = str(secure_certs)  # the mount's content, here
        assert runner.main(argv) == 0
    assert [c.connection["tls"]["name"] for c in seen] == ["charlie", "delta"]
    assert all(c.connection["connect"] == ["tls/router:7447"] for c in seen)


def test_certificates_stay_out_of_the_image_and_the_repository():
    ignore = [line for line in (REPO / ".dockerignore").read_text().splitlines() if not line.startswith("#")]
    assert ignore[0] == "*" and not any("certs" in line for line in ignore if line.startswith("!"))
    assert "certs/" in (DOCKER / ".gitignore").read_text().splitlines()
    assert "*.crt" in (DOCKER / "build-ca" / ".gitignore").read_text().splitlines()
