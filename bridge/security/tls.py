"""Zenoh's TLS transport with mutual authentication, from a certificate folder.

A secure run's processes all read one folder laid out as :mod:`bridge.security.certs`
writes it (``ca.crt``, ``<name>.crt``, ``<name>.key``); each presents the certificate of
its own name, listening and connecting, and accepts only peers whose certificate the CA
signed (``enable_mtls``). Clients also check the name of the host they connect to
against its certificate (``verify_name_on_connect``). An existing PKI fits as long as
its certificates' common names are the process names (docs/multihost.md).
"""

from __future__ import annotations

from pathlib import Path

from bridge.security.certs import CA, CertError, verify

TLS_SCHEME = "tls/"


def tls_settings(folder: str | Path, name: str) -> dict:
    """The ``transport/link/tls`` table of zenoh's config for process ``name``."""
    folder = Path(folder).absolute()
    key, crt = str(folder / f"{name}.key"), str(folder / f"{name}.crt")
    return {
        "root_ca_certificate": str(folder / f"{CA}.crt"),
        "listen_private_key": key,
        "listen_certificate": crt,
        "connect_private_key": key,
        "connect_certificate": crt,
        "enable_mtls": True,
        "verify_name_on_connect": True,
    }


def check_endpoints(endpoints, option: str) -> None:
    """Refuse any endpoint that is not TLS: plain TCP is not allowed in a secure run."""
    for endpoint in endpoints:
        if not endpoint.startswith(TLS_SCHEME):
            raise CertError(f"{option} {endpoint}: a secure run accepts only tls/<host>:<port> endpoints")


def check_folder(folder: str | Path, names) -> None:
    """Every one of ``names`` has a certificate and key in ``folder``, signed by its CA."""
    for name in names:
        verify(Path(folder), name)
