"""Zenoh connection options shared by every skyground process.

Like zenoh-python's examples share one ``common.py``, every process (coordinator,
participants, benchmarks, observers) builds its session from one
:class:`ConnectionOptions`, so mode, endpoints and scouting are set in exactly one place.

On one machine the coordinator listens on a free loopback TCP port and every participant
connects to it in peer mode with multicast scouting off: no router, nothing leaves the
host. Across machines every process gets ``--connect tcp/<router>:7447`` instead.
"""

from __future__ import annotations

import argparse
import json
import logging
import re
import socket
import threading
from dataclasses import dataclass, replace

import zenoh

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class ConnectionOptions:
    """How a process joins the zenoh bus.

    Attributes
    ----------
    mode : str
        ``"peer"`` (default), ``"client"``, or ``"router"`` (the hub of a secure run).
    connect : tuple of str
        Endpoints to connect to, e.g. ``("tcp/127.0.0.1:7447",)``.
    listen : tuple of str
        Endpoints to listen on. Loopback only unless told otherwise.
    multicast_scouting : bool
        Multicast discovery; off by default so that runs never find each other by accident.
    tls : dict or None
        A secure run (:mod:`bridge.security.tls`): ``{"dir": certificate folder, "name":
        whose certificate to present}``; None: plain TCP.
    access_control : dict or None
        Zenoh's ``access_control`` table this session enforces (:mod:`bridge.security.acl`);
        only the process everyone connects to has one.
    """

    mode: str = "peer"
    connect: tuple[str, ...] = ()
    listen: tuple[str, ...] = ("tcp/127.0.0.1:0",)
    multicast_scouting: bool = False
    tls: dict | None = None
    access_control: dict | None = None

    def to_config(self) -> zenoh.Config:
        """Return the equivalent :class:`zenoh.Config`."""
        config = zenoh.Config()
        config.insert_json5("mode", json.dumps(self.mode))
        config.insert_json5("connect/endpoints", json.dumps(list(self.connect)))
        listen = list(self.listen) if self.mode != "client" else []
        config.insert_json5("listen/endpoints", json.dumps(listen))
        config.insert_json5("scouting/multicast/enabled", json.dumps(self.multicast_scouting))
        if self.tls is not None:
            from bridge.security.tls import tls_settings

            config.insert_json5("transport/link/tls", json.dumps(tls_settings(self.tls["dir"], self.tls["name"])))
        if self.access_control is not None:
            config.insert_json5("access_control", json.dumps(self.access_control))
        return config

    def as_identity(self, name: str) -> ConnectionOptions:
        """The same options presenting ``name``'s certificate (unchanged without TLS)."""
        if self.tls is None:
            return self
        return replace(self, tls={"dir": self.tls["dir"], "name": name}, access_control=None)

    def to_json(self) -> dict:
        """Plain-data form, for handing to a child process."""
        return {
            "mode": self.mode,
            "connect": list(self.connect),
            "listen": list(self.listen),
            "multicast_scouting": self.multicast_scouting,
            **({"tls": dict(self.tls)} if self.tls is not None else {}),
        }

    @classmethod
    def from_json(cls, data: dict) -> ConnectionOptions:
        defaults = cls()
        return cls(
            mode=data.get("mode", defaults.mode),
            connect=tuple(data.get("connect", defaults.connect)),
            listen=tuple(data.get("listen", defaults.listen)),
            multicast_scouting=bool(data.get("multicast_scouting", defaults.multicast_scouting)),
            tls=dict(data["tls"]) if data.get("tls") else None,
        )


def free_loopback_endpoint(host: str = "127.0.0.1") -> str:
    """Return ``tcp/<host>:<port>`` with a port that was free a moment ago."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.bind((host, 0))
        port = sock.getsockname()[1]
    return f"tcp/{host}:{port}"


def hub_and_spokes(
    connect: tuple[str, ...] = (), listen: tuple[str, ...] = (), tls_dir: str | None = None,
    access_control: dict | None = None,
) -> tuple[ConnectionOptions, ConnectionOptions]:
    """Options for the coordinator (hub) and for the processes that join it (spokes).

    With nothing given, the hub listens on a free loopback port and the spokes connect to
    it. ``listen`` makes the hub listen there instead (so participants on other hosts can
    join a remote coordinator). ``connect`` (a zenoh router) makes everyone a client of
    that router.

    ``tls_dir`` (a secure run, :mod:`bridge.security`): every endpoint is TLS, and the
    hub is a zenoh router enforcing ``access_control`` for its clients, the spokes;
    behind a ``connect`` router, that router enforces it. The spokes present the
    certificate of the name :meth:`ConnectionOptions.as_identity` gives them.
    """
    if tls_dir is not None:
        return _secure_hub_and_spokes(connect, listen, tls_dir, access_control)
    if connect:
        # A zenoh router does not route between peers (it expects them to reach each
        # other directly); clients it does route for. Behind a router everyone is a client.
        router = ConnectionOptions(mode="client", connect=tuple(connect), listen=())
        return router, router
    endpoints = tuple(listen) or (free_loopback_endpoint(),)
    hub = ConnectionOptions(listen=endpoints)
    spoke = ConnectionOptions(connect=tuple(_reachable(e) for e in endpoints))
    return hub, spoke


def _secure_hub_and_spokes(connect, listen, tls_dir, access_control):
    from bridge.security.certs import COORDINATOR
    from bridge.security.tls import check_endpoints

    check_endpoints(connect, "--connect")
    check_endpoints(listen, "--listen")
    identity = {"dir": str(tls_dir), "name": COORDINATOR}
    if connect:
        router = ConnectionOptions(mode="client", connect=tuple(connect), listen=(), tls=identity)
        return router, router
    # Clients of the coordinator, not peers: they accept no connection themselves, and
    # everything they send passes the hub's access control.
    endpoints = tuple(listen) or (free_loopback_endpoint().replace("tcp/", "tls/", 1),)
    hub = ConnectionOptions(mode="router", listen=endpoints, tls=identity, access_control=access_control)
    spoke = ConnectionOptions(mode="client", connect=tuple(_reachable(e) for e in endpoints), listen=(),
                              tls=identity)
    return hub, spoke


def _reachable(endpoint: str) -> str:
    """An endpoint a local process can connect to, for one the hub listens on."""
    return endpoint.replace("/0.0.0.0:", "/127.0.0.1:").replace("/[::]:", "/[::1]:")


class BusError(RuntimeError):
    """The zenoh session could not be opened (a router that is not there, a port in use)."""


CLOSE_WAIT_S = 2.0
FAILED_CLOSE_WAIT_S = 0.5  # a failed run has written its outputs; a dead link must not delay its exit


class BusSession:
    """A zenoh session as a context manager that closes it on exit.

    ``close_wait_s`` is how long the exit waits for zenoh's close (see :func:`_close`);
    a caller that knows the run failed may shorten it before leaving the block.
    """

    def __init__(self, options: ConnectionOptions) -> None:
        self.options = options
        self.close_wait_s = CLOSE_WAIT_S
        self.session: zenoh.Session | None = None

    def __enter__(self) -> zenoh.Session:
        try:
            # RUST_LOG (e.g. zenoh::net::routing::interceptor::access_control=trace, which
            # names every put the access control refuses) is honoured; without it, silence
            zenoh.try_init_log_from_env()
            self.session = zenoh.open(self.options.to_config())
        except zenoh.ZError as exc:
            where = ", ".join(self.options.connect or self.options.listen) or "no endpoint"
            reason = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            reason = re.sub(r"\s+at \S+\.rs:\d+\.?$", "", reason)  # zenoh's Rust source location
            raise BusError(f"cannot open the zenoh session ({self.options.mode}, {where}): {reason}") from None
        return self.session

    def __exit__(self, *exc_info) -> None:
        assert self.session is not None
        _close(self.session, self.close_wait_s)


def open_session(options: ConnectionOptions) -> BusSession:
    """Open a zenoh session (``with open_session(options) as session:``), closed on exit."""
    return BusSession(options)


def _close(session: zenoh.Session, wait_s: float = CLOSE_WAIT_S) -> None:
    """Close ``session``, waiting at most ``wait_s``.

    After a network cut zenoh's close waits ~10 s for the dead link and then raises; a run
    that has already failed must not hang on it, so the close goes on in the background.
    """
    errors: list[Exception] = []

    def close() -> None:
        try:
            session.close()
        except zenoh.ZError as exc:
            errors.append(exc)

    closer = threading.Thread(target=close, name="zenoh-close", daemon=True)
    closer.start()
    closer.join(wait_s)
    if closer.is_alive():
        log.warning("zenoh session still closing after %.1f s; not waiting", wait_s)
    elif errors:
        log.warning("zenoh session did not close cleanly: %s", errors[0])


def direct(callback):
    """Run ``callback`` on zenoh's own thread instead of a Python relay thread.

    zenoh-python relays callbacks through a Python thread by default (``indirect=True``),
    a thread wake-up per message. For short callbacks that never block (liveliness
    events, join replies) running them directly is safe and cheaper. The lockstep hot path
    (ticks, dones) reads zenoh's FIFO handler instead.
    """
    return zenoh.handlers.Callback(callback, indirect=False)


def add_connection_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the ``--connect`` option every skyground command shares."""
    parser.add_argument(
        "--connect",
        action="append",
        default=[],
        metavar="ENDPOINT",
        help="zenoh endpoint of a router or remote coordinator, e.g. tcp/10.0.0.2:7447 "
        "(repeatable); default: a private loopback bus on this machine",
    )
    parser.add_argument(
        "--listen",
        action="append",
        default=[],
        metavar="ENDPOINT",
        help="endpoint the coordinator listens on, e.g. tcp/10.0.0.1:7447, so participants "
        "on other hosts can join; default: a free loopback port",
    )
