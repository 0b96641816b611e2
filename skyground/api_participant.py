"""The Python API's own participant: what the caller of :func:`skyground.open` reads and sends.

:func:`skyground.open` adds one participant of this module to the scenario (named
``api`` by default), so the caller's code takes part in the run like any participant,
under the same lockstep rule: between two steps of the :class:`skyground.api.Simulation`
the caller sees what every participant gets at the next step (the messages of the step
just computed), and what it publishes then goes out with that next step, so its
subscribers get it one step later.

It subscribes to every data key (``**``, raw payloads: decoding is left to the reader),
and publishes on ``mav/<sysid>/in`` (MAVLink to any vehicle, through one
:class:`vehicles.mav.client.VehicleClient` per vehicle, the client every mission uses)
and on the keys of its ``publishes`` parameter.
"""

from __future__ import annotations

from dataclasses import dataclass

from bridge.inbox import Inbox, Received
from bridge.params import param
from bridge.participant import ParticipantContext, StepInfo
from bridge.schemas.keys import mav_in, mav_out
from vehicles.mav.client import VehicleClient

API_SYSID = 245
"""The API's own MAVLink system id (VehicleClient's default, an onboard computer)."""
EVERY_KEY = "**"


@dataclass(frozen=True)
class Params:
    """What the API participant may do on the bus."""

    publishes: tuple[str, ...] = param((), doc="keys (or key patterns) the caller may publish on, "
                                       "besides mav/<sysid>/in")
    system_id: int = param(API_SYSID, ge=1, le=255, doc="the caller's own MAVLink system id")


class ApiParticipant:
    """The participant the :class:`skyground.api.Simulation` drives (module docstring).

    Attributes
    ----------
    latest : dict of str -> Received
        The last message seen on every key, by key (relative).
    t_us : int
        Sim time of the step whose input was seen last, us.
    """

    def __init__(self, context: ParticipantContext) -> None:
        self.context = context
        self.publishes = (mav_in.any, *context.params.publishes)
        self.subscribes = {mav_out.any: None, EVERY_KEY: None}
        self.latest: dict[str, Received] = {}
        self.t_us = 0
        self._seen_step = -1
        self._clients: dict[int, VehicleClient] = {}
        self._published = 0

    def observe(self, info: StepInfo, inbox: Inbox) -> None:
        """Take ``inbox``, the input of step ``info``: the latest values and the vehicles'
        MAVLink frames (once per step, however often it is called)."""
        if info.step == self._seen_step:
            return
        self._seen_step, self.t_us = info.step, info.t_us
        frames: dict[str, list[bytes]] = {}
        for item in inbox:
            self.latest[item.key] = item
            if item.pattern == mav_out.any:
                frames.setdefault(item.key, []).append(item.payload)
        for client in self._clients.values():
            client.receive(b"".join(frames.get(client.out_key, ())), info.t_us)

    def client(self, system_id: int) -> VehicleClient:
        """The MAVLink client of vehicle ``system_id`` (made on first use)."""
        client = self._clients.get(system_id)
        if client is None:
            client = VehicleClient(system_id, system_id=self.context.params.system_id)
            client.t_us = self.t_us
            self._clients[system_id] = client
        return client

    def publish(self, key: str, payload: bytes) -> None:
        """Publish ``payload`` on ``key``: it leaves with the next step's messages, after what
        was published before it.

        Raises
        ------
        bridge.participant.PublishError
            ``key`` is not one this participant declared.
        """
        self.context.publish(key, payload)
        self._published += 1

    def step(self, info: StepInfo, inbox: Inbox) -> None:
        """Send the MAVLink clients' frames after what the caller published since the last step."""
        self.observe(info, inbox)
        for system_id in sorted(self._clients):
            client = self._clients[system_id]
            frames = client.take_frames()
            if frames:
                self.context.publish(client.in_key, frames)
                self._published += 1

    def finish(self, info: StepInfo, inbox: Inbox) -> dict:
        """The summary: how many messages the caller sent."""
        self.observe(info, inbox)
        return {"messages_published": self._published}


def create(context: ParticipantContext) -> ApiParticipant:
    """The API participant of ``context`` (the SDK calls this)."""
    return ApiParticipant(context)
