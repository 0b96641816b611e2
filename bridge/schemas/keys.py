"""Key expressions of the skyground bus (DESIGN.md, "Keys").

Every key lives under ``sg/<run-id>/`` so that runs sharing a router never mix. Inside a
run, participants name keys relative to that prefix (``state/quad1``); only the bus
prepends the prefix.
"""

from __future__ import annotations

from dataclasses import dataclass

ROOT = "sg"
WAKE_CHUNK = "wake.local"  # "." is not allowed in participant names


@dataclass(frozen=True)
class RunKeys:
    """Absolute key expressions of one run.

    Parameters
    ----------
    run_id : str
        Identifier of the run; a single key chunk (no ``/``, ``*``, ``$``, ``#`` or ``?``).
    """

    run_id: str

    def __post_init__(self) -> None:
        if not self.run_id or any(c in self.run_id for c in "/*$#?"):
            raise ValueError(f"invalid run id {self.run_id!r}")

    @property
    def prefix(self) -> str:
        return f"{ROOT}/{self.run_id}"

    @property
    def tick(self) -> str:
        """Coordinator -> everyone: compute step k (carries the messages of step k-1)."""
        return f"{self.prefix}/clock/tick"

    def done(self, participant: str) -> str:
        """Participant -> coordinator: step k finished (carries its step-k messages)."""
        return f"{self.prefix}/clock/done/{participant}"

    @property
    def done_any(self) -> str:
        return f"{self.prefix}/clock/done/*"

    def peer_done(self, participant: str) -> str:
        """Participant -> the other participants: step k finished (the one-hop barrier).

        Below the tick key, so that one subscriber (:attr:`tick_and_peers`) reads ticks
        and the peers' dones in the order they arrive, and not the dones meant for the
        coordinator."""
        return f"{self.tick}/{participant}"

    @property
    def tick_and_peers(self) -> str:
        """Ticks and every peer done: what a participant under the one-hop barrier reads."""
        return f"{self.tick}/**"

    @property
    def done_wake(self) -> str:
        """Session-local poke that wakes a coordinator blocked on dones (not a name chunk)."""
        return f"{self.prefix}/clock/done/{WAKE_CHUNK}"

    @property
    def join(self) -> str:
        """Queryable of the coordinator answering join requests."""
        return f"{self.prefix}/clock/join"

    def alive(self, participant: str) -> str:
        """Liveliness token of a participant."""
        return f"{self.prefix}/alive/{participant}"

    @property
    def alive_any(self) -> str:
        return f"{self.prefix}/alive/*"

    def data(self, relative_key: str) -> str:
        """Absolute key of a data message (mirrored for read-only observers)."""
        return f"{self.prefix}/{relative_key}"


def validate_relative_key(key: str) -> str:
    """Check a participant-facing key (``state/quad1``) and return it.

    Raises
    ------
    ValueError
        If the key is empty, absolute, or uses a reserved first chunk.
    """
    if not key or key.startswith("/") or key.endswith("/") or "//" in key:
        raise ValueError(f"invalid key {key!r}")
    if key.split("/", 1)[0] in {"clock", "alive"}:
        raise ValueError(f"key {key!r} is reserved for the lockstep protocol")
    return key


def mav_out(sysid: int) -> str:
    """Raw MAVLink 2 frames from vehicle ``sysid``."""
    return f"mav/{sysid}/out"


def mav_in(sysid: int) -> str:
    """Raw MAVLink 2 frames to vehicle ``sysid``."""
    return f"mav/{sysid}/in"


def state(name: str) -> str:
    """Ground-truth state of body ``name``."""
    return f"state/{name}"


def mav_in_udp(sysid: int) -> str:
    """Raw MAVLink 2 frames to vehicle ``sysid`` from UDP ground tools (``bridge.mavlink_udp``).

    Beside ``mav/<sysid>/in`` because the vehicle treats them differently: they are checked
    for a signature when signing is required, bus frames are trusted.
    """
    return f"{mav_in(sysid)}/udp"
