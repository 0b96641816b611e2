"""What a secure run changes in the launcher, in one place (docs/multihost.md).

:func:`secure_run` checks the certificate folder before anything runs (one line, no run
folder) and gives the launcher what it needs: the zenoh access control of the run, the
coordinator's check of the keys inside dones, and the barrier mode (ticks: under the
one-hop barrier participants would read each other's dones, unchecked).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

from bridge.barrier import BarrierMode
from bridge.scenario import Scenario
from bridge.security.acl import access_control
from bridge.security.certs import COORDINATOR
from bridge.security.declared import DoneKeys, declared_keys
from bridge.security.tls import check_folder

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class SecureRun:
    """The security of one run; every field None in a plain run."""

    tls_dir: Path | None = None
    acl: dict | None = None
    done_keys: DoneKeys | None = None

    def hub_arguments(self) -> tuple:
        """``tls_dir, access_control`` of :func:`bridge.connection.hub_and_spokes`."""
        return (None if self.tls_dir is None else str(self.tls_dir)), self.acl

    def barrier(self, mode: BarrierMode) -> BarrierMode:
        """The run's barrier: ticks when secure, so every message passes the coordinator's check."""
        return BarrierMode.TICK if self.tls_dir is not None else mode

    def report(self, result) -> None:
        """One line per participant whose dones the coordinator refused."""
        for name, count in sorted(getattr(result, "refused", {}).items()):
            log.warning("refused %d done(s) claiming to be from participant %r (messages on keys it did "
                        "not declare); the run used none of them", count, name)


def secure_run(scenario: Scenario, tls_dir: Path | None, run_id: str) -> SecureRun:
    """The security of a run of ``scenario``: ``tls_dir`` (``--tls``) or the scenario's
    ``[bus.security]`` folder; a plain run when neither is set.

    Raises
    ------
    bridge.security.certs.CertError
        A certificate of the coordinator or of a locally started participant is missing or
        not signed by the folder's CA (external participants bring their own).
    """
    folder = tls_dir or (Path(scenario.tls_dir) if scenario.tls_dir else None)
    if folder is None:
        return SecureRun()
    local = [p.name for p in scenario.participants if not p.external]
    check_folder(folder, [COORDINATOR, *local])
    declared = declared_keys(scenario)
    return SecureRun(folder.resolve(), access_control(declared, run_id), DoneKeys(declared))
