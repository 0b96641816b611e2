"""``skyground certs init DIR --scenario X``: the certificates of a secure deployment.

Writes the CA and one certificate per participant of the scenario (and for the
coordinator, the router and observers) with ``openssl`` (:mod:`bridge.security.certs`),
and ``zenohd.json5``: the configuration of a zenoh router for that scenario, with TLS,
mutual authentication and the access control generated from it (:mod:`bridge.security.acl`).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from bridge import scenario as scenarios
from bridge.exit_codes import EXIT_OK
from bridge.security.acl import access_control
from bridge.security.certs import ROUTER, init_certs
from bridge.security.declared import declared_keys
from bridge.security.tls import tls_settings

ROUTER_CONFIG = "zenohd.json5"
ROUTER_PORT = 7447


def add_certs_parser(subparsers) -> None:
    parser = subparsers.add_parser("certs", help="certificates for secure runs (TLS, access control)")
    what = parser.add_subparsers(dest="what", required=True)
    init = what.add_parser("init", help="a CA, a certificate per participant of a scenario, a router config",
                           description="Create DIR with a CA (ca.crt, ca.key), <name>.crt and <name>.key for "
                           "every participant of SCENARIO and for coordinator, router and observer, and "
                           f"{ROUTER_CONFIG} for a zenoh router enforcing the scenario's access control.")
    init.add_argument("dir", type=Path, help="folder to create (must not hold a CA yet)")
    init.add_argument("--scenario", required=True, help="bundled scenario name or TOML file")
    init.add_argument("--host", action="append", default=[], metavar="NAME_OR_IP",
                      help="a host name or address the coordinator or router is reached at "
                      "(repeatable; localhost and 127.0.0.1 are always included)")
    init.add_argument("--router-dir", default="/etc/zenoh/certs",
                      help=f"where the router finds this folder, written into {ROUTER_CONFIG} "
                      "(default: /etc/zenoh/certs, the secure compose file's mount)")
    init.set_defaults(handler=_init)


def router_config(declared: dict, cert_dir: str, port: int = ROUTER_PORT) -> dict:
    """A zenohd configuration: TLS on every interface, this deployment's access control."""
    tls = tls_settings(cert_dir, ROUTER)
    return {
        "mode": "router",
        "listen": {"endpoints": [f"tls/0.0.0.0:{port}"]},
        "scouting": {"multicast": {"enabled": False}},
        "transport": {"link": {"tls": tls}},
        "access_control": access_control(declared),
    }


def _init(args) -> int:
    scenario = scenarios.load(args.scenario)
    declared = declared_keys(scenario)
    names = init_certs(args.dir, [p.name for p in scenario.participants], args.host)
    config = router_config(declared, args.router_dir)
    header = (f"// zenohd configuration for scenario {scenario.name!r}: TLS with mutual authentication and\n"
              "// the access control of its participants. Written by `skyground certs init`.\n")
    (args.dir / ROUTER_CONFIG).write_text(header + json.dumps(config, indent=2) + "\n")
    print(f"{args.dir}: CA and certificates for {', '.join(names)}; {ROUTER_CONFIG} for the router", file=sys.stderr)
    return EXIT_OK
