"""``skyground router``: the zenoh router of a multi-host run, from the skyground install.

A run spread over hosts or containers needs a process everyone connects to
(docs/multihost.md, section 2). ``zenohd`` (the ``eclipse/zenoh`` image) is one; this
command is another that needs nothing but the ``eclipse-zenoh`` package skyground already
depends on: a zenoh session in router mode that routes for its clients (every skyground
process behind a router is a client, :func:`bridge.connection.hub_and_spokes`) until
SIGTERM, SIGINT or SIGHUP, then closes and exits 0.

Its configuration is a zenohd file, read by zenoh itself, so one file serves both routers:
``docker/zenohd.json5`` (plain TCP) or the ``zenohd.json5`` that ``skyground certs init``
writes (TLS with mutual authentication and the scenario's access control,
:func:`bridge.security.cli.router_config`). ``--listen`` replaces the file's endpoints;
a configuration with access control accepts only ``tls/`` ones.

``--probe ENDPOINT`` is the health check of a deployment (the compose files'
``healthcheck``): it opens a client session to ``ENDPOINT`` and exits 0 when a router
answers there, 1 otherwise; with ``--tls DIR`` over TLS, presenting the ``router``
certificate of ``DIR`` (the one the router's own container holds).
"""

from __future__ import annotations

import json
import logging
import sys
import threading
from pathlib import Path

import zenoh

from bridge.connection import BusError, ConnectionOptions, open_session
from bridge.exit_codes import EXIT_BAD_INPUT, EXIT_FAILED, EXIT_OK
from bridge.security.cli import ROUTER_PORT
from bridge.stop_signals import handling

log = logging.getLogger(__name__)

DEFAULT_LISTEN = f"tcp/0.0.0.0:{ROUTER_PORT}"
PROBE_IDENTITY = "router"  # the certificate a TLS probe presents (bridge.security.certs.ROUTER)


def router_config(config_file: Path | None = None, listen: tuple[str, ...] = ()) -> zenoh.Config:
    """The zenoh configuration of the router: ``config_file`` (a zenohd JSON5 file) or
    zenoh's defaults, in router mode, multicast scouting off unless the file says
    otherwise, listening on ``listen`` if given (else the file's endpoints, else
    :data:`DEFAULT_LISTEN`).

    Raises ``CertError`` for a non-TLS endpoint in a configuration with access control
    (a secure deployment accepts no plain TCP).
    """
    if config_file is None:
        config = zenoh.Config()
        config.insert_json5("scouting/multicast/enabled", "false")
    else:
        config = zenoh.Config.from_file(str(config_file))
    config.insert_json5("mode", json.dumps("router"))
    if listen:
        config.insert_json5("listen/endpoints", json.dumps(list(listen)))
    elif not json.loads(config.get_json("listen/endpoints") or "[]"):
        config.insert_json5("listen/endpoints", json.dumps([DEFAULT_LISTEN]))
    if json.loads(config.get_json("access_control/enabled") or "false"):
        from bridge.security.tls import check_endpoints

        check_endpoints(json.loads(config.get_json("listen/endpoints")), "--listen")
    return config


def serve(config: zenoh.Config) -> int:
    """Route with ``config`` until a stop signal; 0 once the session is closed."""
    stop = threading.Event()
    endpoints = ", ".join(json.loads(config.get_json("listen/endpoints")))
    with handling(lambda signum, frame: stop.set()):
        zenoh.try_init_log_from_env()  # RUST_LOG, e.g. the access control's refusals
        try:
            session = zenoh.open(config)
        except zenoh.ZError as exc:
            raise BusError(f"cannot open the router ({endpoints}): {str(exc).strip().splitlines()[0]}") from None
        try:
            print(f"skyground router {session.info.zid()} listening on {endpoints}", file=sys.stderr, flush=True)
            while not stop.wait(3600):
                pass
        finally:
            session.close()
    return EXIT_OK


def probe(endpoint: str, tls_dir: Path | None = None) -> bool:
    """Whether a zenoh router answers at ``endpoint`` (a client session gets its id)."""
    tls = {"dir": str(tls_dir), "name": PROBE_IDENTITY} if tls_dir is not None else None
    options = ConnectionOptions(mode="client", connect=(endpoint,), listen=(), tls=tls)
    try:
        with open_session(options) as session:
            return bool(list(session.info.routers_zid()))
    except BusError as exc:
        log.info("%s", exc)
        return False


def add_router_parser(subparsers) -> None:
    parser = subparsers.add_parser(
        "router", help="a zenoh router for runs across hosts or containers (no zenohd needed)",
        description="Route zenoh for the clients of a multi-host run until SIGTERM/SIGINT (exit 0), "
        "or with --probe check that a router answers (exit 0) or not (exit 1).")
    parser.add_argument("--config", type=Path, metavar="FILE",
                        help="a zenohd configuration (JSON5): docker/zenohd.json5, or the zenohd.json5 "
                        "of `skyground certs init` for TLS and access control")
    parser.add_argument("--listen", action="append", default=[], metavar="ENDPOINT",
                        help=f"endpoint to listen on (repeatable); default: the file's, else {DEFAULT_LISTEN}")
    parser.add_argument("--probe", metavar="ENDPOINT",
                        help="do not route: exit 0 if a router answers at ENDPOINT, else 1")
    parser.add_argument("--tls", type=Path, metavar="DIR",
                        help=f"with --probe: connect over TLS with DIR's {PROBE_IDENTITY} certificate")
    parser.set_defaults(handler=_router)


def _router(args) -> int:
    if args.probe is not None:
        if args.config is not None or args.listen:
            print("skyground router: --probe takes no --config or --listen", file=sys.stderr)
            return EXIT_BAD_INPUT
        answered = probe(args.probe, args.tls)
        print(f"skyground router: {'a router answers' if answered else 'no router'} at {args.probe}",
              file=sys.stderr)
        return EXIT_OK if answered else EXIT_FAILED
    if args.tls is not None:
        print("skyground router: --tls is for --probe; a router's TLS is in its --config", file=sys.stderr)
        return EXIT_BAD_INPUT
    try:
        config = router_config(args.config, tuple(args.listen))
    except zenoh.ZError as exc:  # a configuration zenoh refuses
        print(f"skyground router: {args.config}: {str(exc).strip().splitlines()[0]}", file=sys.stderr)
        return EXIT_BAD_INPUT
    return serve(config)
