"""Replies of the link-level services a vehicle answers (pure): PING, TIMESYNC, MAVLink FTP."""

from __future__ import annotations

from pymavlink.dialects.v20 import common as mavlink

FTP_NAK, FTP_ERR_FAIL = 129, 1


def ping_reply(msg: mavlink.MAVLink_message) -> mavlink.MAVLink_message | None:
    """The answer to a PING request (target_system 0); None for a reply."""
    if msg.target_system != 0:
        return None
    return mavlink.MAVLink_ping_message(msg.time_usec, msg.seq, msg.get_srcSystem(), msg.get_srcComponent())


def timesync_reply(msg: mavlink.MAVLink_message, t_us: int) -> mavlink.MAVLink_message | None:
    """The answer to a TIMESYNC request (tc1 = 0) at sim time ``t_us``; None for a reply."""
    if msg.tc1 != 0:
        return None
    return mavlink.MAVLink_timesync_message(int(t_us) * 1000, msg.ts1)


def ftp_nak(msg: mavlink.MAVLink_message) -> mavlink.MAVLink_message:
    """MAVLink FTP is not offered: every request gets a NAK (so a GCS falls back at once).

    The reply mirrors the request header (seq + 1, session, req_opcode) with opcode
    NAK (129), size 1 and error code 1 (Fail), as PX4's MavlinkFTP answers a request
    it cannot serve.
    """
    request = bytes(msg.payload)
    seq = int.from_bytes(request[0:2], "little") if len(request) >= 2 else 0
    session = request[2] if len(request) > 2 else 0
    opcode = request[3] if len(request) > 3 else 0
    payload = bytearray(251)
    payload[0:2] = ((seq + 1) & 0xFFFF).to_bytes(2, "little")
    payload[2], payload[3], payload[4], payload[5] = session, FTP_NAK, 1, opcode
    payload[12] = FTP_ERR_FAIL
    return mavlink.MAVLink_file_transfer_protocol_message(
        0, msg.get_srcSystem(), msg.get_srcComponent(), list(payload))
