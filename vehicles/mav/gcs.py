"""A ground-station-side codec for tests and tools (pure, in-memory).

Plays QGC/MAVSDK at the frame level: packs single frames addressed to a vehicle and parses
what the vehicle sends, through the same :class:`~vehicles.mav.codec.MavCodec` as the
vehicles and :class:`~vehicles.mav.client.VehicleClient` (which adds command tracking and
typed telemetry on top).
"""

from __future__ import annotations

from collections.abc import Iterable

from pymavlink.dialects.v20 import common as mavlink

from vehicles.mav.codec import MavCodec, command_long


class GroundStation(MavCodec):
    """Pack and parse MAVLink 2 frames as system ``system_id`` (255 = GCS).

    Parameters
    ----------
    system_id, component_id : int
        Sender ids (MAV_COMP_ID_MISSIONPLANNER = 190 as QGC uses).
    secret_key : bytes, optional
        Sign outgoing frames with this 32-byte key.
    signing_timestamp : int
        Initial signing timestamp (10 us units since 2015-01-01).
    link_id : int
        Link id of the signatures.
    """

    def __init__(self, system_id: int = 255, component_id: int = 190,
                 secret_key: bytes | None = None, signing_timestamp: int = 1,
                 link_id: int = 1) -> None:
        super().__init__(system_id, component_id)
        if secret_key is not None:
            self.mav.signing.secret_key = secret_key
            self.mav.signing.sign_outgoing = True
            self.mav.signing.link_id = link_id
            self.mav.signing.timestamp = signing_timestamp

    def frame(self, msg: mavlink.MAVLink_message) -> bytes:
        """One packed frame of ``msg`` (sequence number advanced)."""
        return self.pack(msg)

    def parse(self, frames: Iterable[bytes]) -> list[mavlink.MAVLink_message]:
        """Decoded messages of ``frames`` (BAD_DATA entries dropped)."""
        out = []
        for data in frames:
            out.extend(msg for msg in self.mav.parse_buffer(data) or [] if msg.get_type() != "BAD_DATA")
        return out

    def command_long(self, target: int, command: int, *params: float,
                     target_component: int = 1) -> bytes:
        """COMMAND_LONG frame with up to seven params (missing ones 0)."""
        return self.pack(command_long(target, target_component, command, params))
