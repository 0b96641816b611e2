"""Key expressions of the skyground bus, every one built here (docs/architecture.md, "Keys").

Every key lives under ``sg/<run-id>/`` so that runs sharing a router never mix. Inside a
run, participants name keys relative to that prefix (``state/quad1``); only the bus
prepends it (:class:`RunKeys`). A family of keys is one :class:`KeyTemplate`, whose holes
are filled in order: ``mav_in(1) == "mav/1/in"``, and ``mav_in.any == "mav/*/in"``
matches the whole family. Payload schemas: :mod:`bridge.schemas.net`,
:mod:`bridge.schemas.state`, MAVLink through pymavlink.
"""

from __future__ import annotations

import re

ROOT = "sg"
WAKE_CHUNK = "wake.local"  # "." is not allowed in participant names
_HOLE = re.compile(r"\{\w*\}")


class KeyTemplate:
    """A family of keys: ``template`` with a ``{name}`` hole per varying chunk.

    Calling it fills the holes in order (``KeyTemplate("net/optical/{tx}/{rx}")("a", "b")
    == "net/optical/a/b"``); :attr:`any` is the key expression of the whole family.
    """

    __slots__ = ("template", "any", "_format")

    def __init__(self, template: str) -> None:
        self.template = template
        self.any = _HOLE.sub("*", template)
        self._format = _HOLE.sub("{}", template).format

    def __call__(self, *chunks: object) -> str:
        return self._format(*chunks)

    def under(self, prefix: str) -> KeyTemplate:
        """The same family below ``prefix``."""
        return KeyTemplate(f"{prefix}/{self.template}")

    def __repr__(self) -> str:
        return f"KeyTemplate({self.template!r})"


# -- data keys, relative to the run prefix --------------------------------------------
mav_out = KeyTemplate("mav/{sysid}/out")  # raw MAVLink 2 frames from vehicle sysid
mav_in = KeyTemplate("mav/{sysid}/in")  # raw MAVLink 2 frames to vehicle sysid
# Datagrams to vehicle sysid from UDP ground tools, with their sender (bridge.mavlink_udp;
# bridge.schemas.udp.UdpDatagram). Beside mav/<sysid>/in because the vehicle treats them
# differently: they are checked for a signature when signing is required, bus frames are
# trusted.
mav_in_udp = KeyTemplate("mav/{sysid}/in/udp")
# Vehicle sysid -> its UDP links: the senders it heard an authentic frame from this step
# (bridge.schemas.udp.UdpPeers); only these become peers the links answer.
mav_udp_peers = KeyTemplate("mav/{sysid}/udp/peers")
state = KeyTemplate("state/{name}")  # ground-truth state of body name (bridge.schemas.state)
mocap = KeyTemplate("mocap/{name}")  # motion-capture sample of body name (bridge.schemas.mocap)
# the body on the cargo hook of quadrotor name, and its load (bridge.schemas.hook.HookReport)
hook_key = KeyTemplate("hook/{name}")
# the channel service's topics (payloads in bridge.schemas.net)
rss_key = KeyTemplate("net/rss/{node}")  # RssReport: node's whole neighbour table
optical_key = KeyTemplate("net/optical/{tx}/{rx}")  # OpticalReport of the link tx -> rx
tx_key = KeyTemplate("net/tx/{node}")  # PayloadTx: mission of node -> channel
rx_key = KeyTemplate("net/rx/{node}")  # PayloadRx: channel -> mission of node
gimbal_key = KeyTemplate("mission/{node}/gimbal")  # GimbalReport: node's pan/tilt
# a mission's go signal to others (the optical-tracking sweep's receiver waits for it): the
# start's bus time, µs, as decimal text
start_key = KeyTemplate("mission/{participant}/start")
# a relay moved by an agent (mission.relays.agent_relay): its observation at each call of
# Algorithm 3.2 (a JSON Decision), and the agent's move back (the action's number, decimal text)
decision_key = KeyTemplate("mission/{participant}/decision")
move_key = KeyTemplate("mission/{participant}/move")
# a mission's mode, numbers and target points for the recording and the live view
# (bridge.schemas.mission_state.MissionState, JSON); no participant subscribes to it
mission_state_key = KeyTemplate("mission/{participant}/state")
fmu_key = KeyTemplate("fmu/{participant}")  # FmuOutputs of an FMU participant (bridge.schemas.fmu)
GRAPH_KEY = "net/graph"  # GraphReport (3.22)-(3.24)
COALITION_KEY = "mission/coalition"  # CoalitionAssignment (bridge.schemas.coalition), Ch. 5
# the roles of the team, each revision of the plan (bridge.schemas.team.RoleAssignment)
ROLES_KEY = "mission/coalition/roles"
# a phase of a chained mission started, finished or failed (bridge.schemas.team.PhaseEvent)
phase_key = KeyTemplate("mission/{participant}/phase")
# the first chunks of every data key above: what an observer may read (bridge.security.acl)
DATA_ROOTS = ("mav", "state", "mocap", "hook", "net", "mission", "fmu")

# -- the lockstep protocol's keys (bridge.schemas.clock), reserved ----------------------
TICK = "clock/tick"  # coordinator -> everyone: compute step k (carries step k-1's messages)
# Participant -> the other participants under the one-hop barrier: step k finished. Below
# the tick key, so that one subscriber (TICK_AND_PEERS) reads ticks and the peers' dones in
# the order they arrive, and not the dones meant for the coordinator.
PEER_DONE = KeyTemplate(TICK + "/{participant}")
TICK_AND_PEERS = TICK + "/**"
DONE = KeyTemplate("clock/done/{participant}")  # participant -> coordinator: step k finished
JOIN = "clock/join"  # the coordinator's queryable answering join requests
ALIVE = KeyTemplate("alive/{participant}")  # liveliness token of a participant
RESERVED = frozenset(key.split("/", 1)[0] for key in (TICK, JOIN, ALIVE.template))


class RunKeys:
    """Absolute keys of one run: ``sg/<run-id>/`` and a relative key of this module.

    ``tick``, ``tick_and_peers`` and ``join`` are keys; ``done``, ``peer_done`` and
    ``alive`` key templates (``keys.done("quad1")``, ``keys.done.any``); ``done_wake`` is
    the session-local poke that wakes a coordinator blocked on dones (not a name chunk).

    Parameters
    ----------
    run_id : str
        Identifier of the run; a single key chunk (no ``/``, ``*``, ``$``, ``#`` or ``?``).
    """

    def __init__(self, run_id: str) -> None:
        if not run_id or any(c in run_id for c in "/*$#?"):
            raise ValueError(f"invalid run id {run_id!r}")
        self.run_id = run_id
        self.prefix = f"{ROOT}/{run_id}"
        self.tick, self.tick_and_peers, self.join = map(self.data, (TICK, TICK_AND_PEERS, JOIN))
        self.done, self.peer_done, self.alive = (t.under(self.prefix) for t in (DONE, PEER_DONE, ALIVE))
        self.done_wake = self.done(WAKE_CHUNK)

    def data(self, relative_key: str) -> str:
        """Absolute key of a relative one (data messages are mirrored there for observers)."""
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
    if key.split("/", 1)[0] in RESERVED:
        raise ValueError(f"key {key!r} is reserved for the lockstep protocol")
    return key
