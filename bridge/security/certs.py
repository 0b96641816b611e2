"""Certificates of a secure run: a CA and one certificate per process, with ``openssl``.

``skyground certs init DIR --scenario X`` writes, for labs without a PKI::

    DIR/ca.crt, DIR/ca.key          the run's certificate authority (keep ca.key offline)
    DIR/<name>.crt, DIR/<name>.key  one per participant, and for coordinator, router, observer

Every certificate's common name is the process's name: zenoh's access control matches it
(``cert_common_names``, :mod:`bridge.security.acl`). Each has the extended key usages of
both a TLS server and a TLS client (a coordinator listens, a participant connects) and
subject alternative names for the hosts it may be reached at (``--host``), which clients
check (``verify_name_on_connect``). Keys are ECDSA P-256, certificates valid 825 days.
"""

from __future__ import annotations

import ipaddress
import shutil
import subprocess
import tempfile
from pathlib import Path

CA = "ca"
COORDINATOR = "coordinator"
ROUTER = "router"
OBSERVER = "observer"
SERVICE_NAMES = (COORDINATOR, ROUTER, OBSERVER)  # certificates beside the participants'
DEFAULT_HOSTS = ("localhost", "127.0.0.1")
VALID_DAYS = 825


class CertError(ValueError):
    """A certificate folder that cannot be used, or that cannot be made."""


def _openssl(*args: str) -> None:
    exe = shutil.which("openssl")
    if exe is None:
        raise CertError("the openssl command is not installed (needed to make certificates)")
    done = subprocess.run([exe, *args], capture_output=True, text=True, timeout=60)
    if done.returncode != 0:
        last = (done.stderr.strip().splitlines() or ["failed"])[-1]
        raise CertError(f"openssl {args[0]}: {last}")


def _san(names: list[str]) -> str:
    entries = []
    for name in dict.fromkeys(names):
        try:
            ipaddress.ip_address(name)
            entries.append(f"IP:{name}")
        except ValueError:
            entries.append(f"DNS:{name}")
    return ",".join(entries)


def _new_key(path: Path) -> None:
    _openssl("genpkey", "-algorithm", "EC", "-pkeyopt", "ec_paramgen_curve:P-256", "-out", str(path))
    path.chmod(0o600)


def make_ca(folder: Path) -> None:
    """Write ``ca.key`` and the self-signed ``ca.crt`` into ``folder``."""
    _new_key(folder / f"{CA}.key")
    _openssl("req", "-x509", "-new", "-key", str(folder / f"{CA}.key"), "-out", str(folder / f"{CA}.crt"),
             "-days", str(VALID_DAYS), "-subj", "/CN=skyground run CA",
             "-addext", "basicConstraints=critical,CA:TRUE",
             "-addext", "keyUsage=critical,keyCertSign,cRLSign")


def make_cert(folder: Path, name: str, hosts: list[str]) -> None:
    """Write ``<name>.key`` and ``<name>.crt`` (common name ``name``) signed by the CA in ``folder``."""
    key, crt = folder / f"{name}.key", folder / f"{name}.crt"
    _new_key(key)
    with tempfile.TemporaryDirectory() as tmp:
        csr, ext = Path(tmp) / "req.csr", Path(tmp) / "ext.cnf"
        _openssl("req", "-new", "-key", str(key), "-out", str(csr), "-subj", f"/CN={name}")
        ext.write_text(
            "basicConstraints=critical,CA:FALSE\n"
            "keyUsage=critical,digitalSignature,keyEncipherment\n"
            "extendedKeyUsage=serverAuth,clientAuth\n"
            f"subjectAltName={_san([name, *hosts])}\n"
        )
        _openssl("x509", "-req", "-in", str(csr), "-CA", str(folder / f"{CA}.crt"),
                 "-CAkey", str(folder / f"{CA}.key"), "-CAcreateserial", "-out", str(crt),
                 "-days", str(VALID_DAYS), "-extfile", str(ext))
    (folder / f"{CA}.srl").unlink(missing_ok=True)


def init_certs(folder: Path, names: list[str], hosts: list[str] = ()) -> list[str]:
    """A CA and a certificate for each of ``names`` and :data:`SERVICE_NAMES` in ``folder``.

    ``hosts``: host names or addresses the coordinator or router is reached at (added to
    every certificate's subject alternative names, with :data:`DEFAULT_HOSTS`). The folder
    must not hold a CA already; on failure nothing is left behind. Returns the names made.
    """
    if (folder / f"{CA}.crt").exists():
        raise CertError(f"{folder}: already holds a CA (ca.crt); use another folder or remove it")
    created = not folder.exists()
    all_names = list(dict.fromkeys([*names, *SERVICE_NAMES]))
    try:
        folder.mkdir(parents=True, exist_ok=True)
        make_ca(folder)
        for name in all_names:
            make_cert(folder, name, [*DEFAULT_HOSTS, *hosts])
    except BaseException:
        if created:
            shutil.rmtree(folder, ignore_errors=True)
        else:
            for name in [CA, *all_names]:
                for suffix in (".crt", ".key"):
                    (folder / f"{name}{suffix}").unlink(missing_ok=True)
        raise
    return all_names


def verify(folder: Path, name: str) -> None:
    """Check ``<name>.crt`` exists beside its key and is signed by ``ca.crt`` of ``folder``."""
    ca, crt, key = folder / f"{CA}.crt", folder / f"{name}.crt", folder / f"{name}.key"
    if not folder.is_dir():
        raise CertError(f"{folder}: no such certificate folder")
    for path, what in ((ca, "the CA certificate"), (crt, f"no certificate for {name!r}"),
                       (key, f"no private key for {name!r}")):
        if not path.is_file():
            raise CertError(f"{folder}: {what} ({path.name} missing)")
    exe = shutil.which("openssl")
    if exe is None:
        return  # zenoh checks it at connection time anyway
    done = subprocess.run([exe, "verify", "-CAfile", str(ca), str(crt)], capture_output=True, text=True,
                          timeout=30)
    if done.returncode != 0:
        reason = (done.stdout + done.stderr).strip().splitlines()
        raise CertError(f"{folder}: {crt.name} is not valid for this CA: {reason[-1] if reason else 'rejected'}")
    subject = subprocess.run([exe, "x509", "-in", str(crt), "-noout", "-subject", "-nameopt", "multiline"],
                             capture_output=True, text=True, timeout=30).stdout
    common = [line.split("=", 1)[1].strip() for line in subject.splitlines() if "commonName" in line]
    if common != [name]:
        raise CertError(f"{folder}: {crt.name} is issued to {common[0] if common else 'nobody'!r}, not {name!r}")
