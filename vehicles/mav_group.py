"""MAVLink side of a vehicle participant: one :class:`VehicleEndpoint` per vehicle.

Frames arrive on ``mav/<sysid>/in`` (missions on the bus: trusted) and
``mav/<sysid>/in/udp`` (ground tools relayed by ``bridge.mavlink_udp``: subject to
signing when required). Each step's outgoing frames go out concatenated in one
``mav/<sysid>/out`` message; the senders of the step's authentic UDP frames go back to the
link on ``mav/<sysid>/udp/peers``, the only way a ground tool becomes a peer it answers. ``<run>/<name>.tlog`` holds both directions, as MAVProxy's
does: the frames the vehicle received (stamped with the step that received them) and then
those it sent, stamped with simulated time plus the epoch.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from pathlib import Path

from bridge.inbox import Received
from bridge.participant import ParticipantContext
from bridge.schemas.keys import mav_in, mav_in_udp, mav_out, mav_udp_peers
from bridge.schemas.udp import UdpDatagram, UdpPeers
from vehicles.mav import TlogWriter, VehicleCommand, VehicleEndpoint, VehicleSnapshot, load_endpoint_config
from vehicles.mav.commands import attitudes_by_message
from vehicles.mav.profile import VehicleProfile


class MavlinkGroup:
    """The endpoints, tlogs and bus keys of the vehicles of one participant.

    Parameters
    ----------
    context : ParticipantContext
    names : sequence of str
        Vehicle names (output file stems).
    system_ids : sequence of int
        MAVLink system ids, one per vehicle.
    profile : VehicleProfile
        What kind of vehicles they are (vehicles.mav.profile).
    overrides : dict
        The scenario's ``mavlink`` table (streams, home, params, signing, epoch_us).
    airframe_limits : dict, optional
        Parameter defaults the airframe sets (vehicles.mav.config.load_endpoint_config).
    grippers : bool
        Whether the vehicles have a cargo hook (MAV_CMD_DO_GRIPPER, vehicles.mav.gripper).
    """

    def __init__(
        self,
        context: ParticipantContext,
        names: Sequence[str],
        system_ids: Sequence[int],
        profile: VehicleProfile,
        overrides: dict,
        airframe_limits: dict[str, float] | None = None,
        grippers: bool = False,
    ) -> None:
        if len(set(system_ids)) != len(system_ids):
            raise ValueError(f"duplicate MAVLink system ids {list(system_ids)}")
        for sysid in system_ids:
            if not 1 <= sysid <= 255:
                raise ValueError(f"system id {sysid} outside 1..255")
        self.context = context
        self.names = list(names)
        self.system_ids = list(system_ids)
        self.profile = profile
        self.endpoints = [load_endpoint_config(s, profile, overrides, airframe_limits) for s in system_ids]
        self.endpoints = [VehicleEndpoint(config, grippers) for config in self.endpoints]
        self._index = {sysid: i for i, sysid in enumerate(system_ids)}
        self._sources = {}
        for sysid in system_ids:
            self._sources[mav_in(sysid)] = (self._index[sysid], "bus")
            self._sources[mav_in_udp(sysid)] = (self._index[sysid], "udp")
        epoch = self.endpoints[0].config.epoch_us
        out_dir = Path(context.out_dir)
        self.tlogs = [TlogWriter(out_dir / f"{name}.tlog", epoch) for name in self.names]

    @property
    def publishes(self) -> list[str]:
        return [key for s in self.system_ids for key in (mav_out(s), mav_udp_peers(s))]

    @property
    def subscribes(self) -> dict:
        return {key: decoder for s in self.system_ids
                for key, decoder in ((mav_in(s), None), (mav_in_udp(s), UdpDatagram.decode))}

    def receive(self, inbox: Sequence[Received], t_us: int) -> None:
        """Hand every frame addressed to our vehicles to its endpoint; tell the links who is authentic."""
        arrived = []
        for message in inbox:
            target = self._sources.get(message.key)
            if target is not None:
                index, source = target
                data = message.value.data if source == "udp" else message.payload
                arrived.append((message, index, source, data, self.endpoints[index].parse(data, source)))
        # every vehicle's SET_ATTITUDE_TARGET of the step converted at once (vehicles.mav.commands)
        attitudes = attitudes_by_message([msg for *_, datagram in arrived for msg in datagram.messages])
        heard: dict[int, dict] = {}
        for message, index, source, data, datagram in arrived:
            endpoint = self.endpoints[index]
            authentic = endpoint.consume(datagram, t_us, source, attitudes)
            if authentic and source == "udp":
                heard.setdefault(index, {})[message.value.peer] = None
            frames = endpoint.logged_frames(data, source, datagram.messages)
            if frames:
                self.context.defer(functools.partial(self.tlogs[index].write_all, t_us, frames))
        for index, peers in heard.items():
            self.context.publish(mav_udp_peers(self.system_ids[index]), UdpPeers(tuple(peers)).encode())

    def commands(self, t_us: int) -> list[VehicleCommand]:
        """What each vehicle's low-level controller tracks from ``t_us`` on."""
        return [endpoint.active_command(t_us) for endpoint in self.endpoints]

    def report(self, t_us: int, snapshots: Sequence[VehicleSnapshot]) -> None:
        """Queue the telemetry due at ``t_us``; publish and log this step's frames."""
        for index, (endpoint, snapshot) in enumerate(zip(self.endpoints, snapshots, strict=True)):
            endpoint.update(t_us, snapshot)
            frames = endpoint.drain()
            if frames:
                # the tlog waits until the done is sent (ParticipantContext.defer)
                self.context.defer(functools.partial(self.tlogs[index].write_all, t_us, frames))
                self.context.publish(mav_out(self.system_ids[index]), b"".join(frames))

    def summary(self) -> dict:
        return {
            name: {"system_id": sysid, "mavlink": endpoint.counters_dict()}
            for name, sysid, endpoint in zip(self.names, self.system_ids, self.endpoints, strict=True)
        }

    def close(self) -> None:
        for tlog in self.tlogs:
            tlog.close()
