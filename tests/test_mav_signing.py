"""MAVLink 2 signing: required over UDP, trusted on the bus, outgoing signatures verify."""

import hashlib

from pymavlink.dialects.v20 import common as mavlink

from vehicles.mav import VehicleEndpoint, VehicleSnapshot, load_endpoint_config
from vehicles.mav.gcs import GroundStation

SYSID = 9
KEY = hashlib.sha256(b"skyground test passphrase").digest()
ARM = mavlink.MAV_CMD_COMPONENT_ARM_DISARM


def make(sign_outgoing=False):
    return VehicleEndpoint(load_endpoint_config(SYSID, "quadrotor", {"signing": {
        "required": True, "secret_key_hex": KEY.hex(), "sign_outgoing": sign_outgoing}}))


def test_unsigned_and_wrongly_signed_udp_commands_are_refused_and_counted():
    ep = make()
    unsigned, wrong = GroundStation(), GroundStation(secret_key=bytes(32))
    ep.receive(unsigned.command_long(SYSID, ARM, 1), 0, "udp")
    ep.receive(wrong.command_long(SYSID, ARM, 1), 0, "udp")
    assert not ep.active_command(0).armed
    assert ep.drain() == []  # no ACK for a refused frame
    assert ep.counters.unsigned_refused == 1 and ep.counters.bad_signature_refused == 1


def test_signed_udp_command_accepted_and_replay_refused():
    ep, gcs = make(), GroundStation(secret_key=KEY, signing_timestamp=10**12)
    frame = gcs.command_long(SYSID, ARM, 1)
    assert frame[2] & mavlink.MAVLINK_IFLAG_SIGNED
    ep.receive(frame, 0, "udp")
    assert ep.active_command(0).armed
    acks = [m for m in GroundStation().parse(ep.drain()) if m.get_type() == "COMMAND_ACK"]
    assert acks[0].result == mavlink.MAV_RESULT_ACCEPTED
    ep.receive(frame, 10, "udp")  # same timestamp again: replay
    assert ep.counters.bad_signature_refused == 1


def test_bus_is_trusted_and_unsigned_heartbeat_allowed_on_udp():
    ep, unsigned = make(), GroundStation()
    ep.receive(unsigned.frame(mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3)), 0, "udp")
    assert ep.counters.unsigned_refused == 0 and ep.counters.frames_handled == 1
    ep.receive(unsigned.command_long(SYSID, ARM, 1), 0, "bus")
    assert ep.active_command(0).armed


def test_outgoing_frames_are_signed_with_sim_time_stamps():
    ep = make(sign_outgoing=True)
    ep.update(1_000_000, VehicleSnapshot.at_rest())
    frames = ep.drain()
    verifier = mavlink.MAVLink(None)
    verifier.robust_parsing = True
    verifier.signing.secret_key = KEY
    verifier.signing.allow_unsigned_callback = lambda _mav, _mid: False
    msgs = [m for f in frames for m in verifier.parse_buffer(f) or []]
    assert msgs and all(m.get_type() != "BAD_DATA" and m.get_signed() for m in msgs)
    # timestamp = (epoch + t) since 2015-01-01 in 10 us units, + 1 per frame
    stamp = int.from_bytes(frames[0][-12:-6], "little")
    expected = (1_704_067_200_000_000 + 1_000_000 - 1_420_070_400_000_000) // 10
    assert stamp == expected
