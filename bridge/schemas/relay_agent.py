"""``mission/<participant>/decision`` and ``.../move``: a relay of Sec. 3.2 moved by an agent.

One definition per topic, like the other schemas (docs/architecture.md, "Keys"). The
decision is JSON bytes (four calls a second, read by the agent through the Python API and
readable to a zenoh observer), with the schema ``version`` and a ``schema`` tag so a
message decoded with the wrong schema fails loudly; the move is the action's number as
decimal text, like ``mission/<participant>/start``.

==================================  ======================  ===============================
key                                 payload                 publisher
==================================  ======================  ===============================
``mission/<participant>/decision``  :class:`RelayDecision`  mission.relays.agent_relay
``mission/<participant>/move``      :func:`encode_move`     the agent (skyground.gym_relay)
==================================  ======================  ===============================
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass

from bridge.schemas.clock import SchemaError
from bridge.schemas.keys import decision_key, move_key  # built with every other key

__all__ = ["N_MOVES", "VERSION", "RelayDecision", "decision_key", "decode_move", "encode_move", "move_key"]
VERSION = 1
_TAG = "relay_decision"
N_MOVES = 5
"""North, South, East, West, Stay (Sec. 3.2.4; mission.relays.qlearning.ACTIONS)."""


@dataclass(frozen=True)
class RelayDecision:
    """What the relay observes at one call of Algorithm 3.2.

    Attributes
    ----------
    t_us : int
        Sim time of the call, us.
    call : int
        The call's number t on the grid of Algorithm 3.2 (0 at its first call).
    state : int
        x_j: the antenna A_rj of (3.28), 0-based (0-3), or 4 when no sensor is in the
        vicinity (mission.relays.agent_relay).
    rss_dbw : float
        RSS_rj of (3.28), dBW; ``-inf`` when no sensor is in the vicinity (``null`` in JSON).
    reward : float
        rho_j of (3.29): 100 if RSS_rj > v, else 0.
    sensors_in_vicinity : int
        |N_rj ∩ S| of (3.27).
    """

    t_us: int
    call: int
    state: int
    rss_dbw: float
    reward: float
    sensors_in_vicinity: int

    def encode(self) -> bytes:
        return json.dumps({"version": VERSION, "schema": _TAG, "t_us": self.t_us, "call": self.call,
                           "state": self.state, "rss_dbw": self.rss_dbw if math.isfinite(self.rss_dbw) else None,
                           "reward": self.reward, "sensors_in_vicinity": self.sensors_in_vicinity},
                          sort_keys=True, separators=(",", ":")).encode()

    @classmethod
    def decode(cls, data: bytes) -> RelayDecision:
        try:
            raw = json.loads(bytes(data))
        except (ValueError, UnicodeDecodeError) as exc:
            raise SchemaError(f"relay decision is not JSON: {exc}") from None
        if not isinstance(raw, dict) or raw.get("schema") != _TAG:
            raise SchemaError("expected a relay decision")
        if raw.get("version") != VERSION:
            raise SchemaError(f"relay decision has schema version {raw.get('version')}, expected {VERSION}")
        try:
            rss = raw["rss_dbw"]
            return cls(int(raw["t_us"]), int(raw["call"]), int(raw["state"]),
                       -math.inf if rss is None else float(rss), float(raw["reward"]),
                       int(raw["sensors_in_vicinity"]))
        except (KeyError, TypeError, ValueError) as exc:
            raise SchemaError(f"malformed relay decision: {exc!r}") from None


def encode_move(move: int) -> bytes:
    """The payload of move ``move`` (0-4)."""
    if not 0 <= move < N_MOVES:
        raise ValueError(f"a move is 0-{N_MOVES - 1}, got {move}")
    return str(int(move)).encode()


def decode_move(data: bytes) -> int:
    """The move (0-4) of a payload; :class:`SchemaError` for anything else."""
    text = bytes(data).decode(errors="replace")
    if not (text.isdigit() and len(text) == 1 and int(text) < N_MOVES):
        raise SchemaError(f"a move is one digit 0-{N_MOVES - 1}, got {text[:20]!r}")
    return int(text)
