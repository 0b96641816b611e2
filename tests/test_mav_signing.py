"""MAVLink 2 signing: required over UDP, trusted on the bus, outgoing signatures verify."""

import hashlib

from pymavlink.dialects.v20 import common as mavlink

from vehicles.mav import VehicleEndpoint, VehicleSnapshot, load_endpoint_config
from vehicles.mav.codec import new_parser, parse_datagram
from vehicles.mav.config import SigningConfig
from vehicles.mav.gcs import GroundStation
from vehicles.mav.signing import require_signatures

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


FAR_FUTURE = 2**48 - 2  # the largest 48-bit signing timestamp but one


def forged_frame(ids_of: GroundStation, target: int) -> bytes:
    """An ARM with ``ids_of``'s system, component and link id, a far-future timestamp and a
    signature made with the wrong key (as anyone who has seen the station's frames can)."""
    sign = ids_of.mav.signing
    forger = GroundStation(ids_of.mav.srcSystem, ids_of.mav.srcComponent, secret_key=bytes(32),
                           signing_timestamp=FAR_FUTURE, link_id=sign.link_id)
    return forger.command_long(target, ARM, 1)


def test_forged_far_future_frame_does_not_block_the_signed_stream():
    ep, gcs = make(), GroundStation(secret_key=KEY, signing_timestamp=10**12)
    old = gcs.command_long(SYSID, ARM, 1)
    assert ep.receive(old, 0, "udp") and ep.active_command(0).armed
    assert not ep.receive(forged_frame(gcs, SYSID), 10, "udp")
    assert ep.counters.bad_signature_refused == 1
    # the station's next signed frames still count: DISARM is obeyed, then ARM again
    assert ep.receive(gcs.command_long(SYSID, ARM, 0), 20, "udp")
    assert not ep.active_command(20).armed
    assert ep.receive(gcs.command_long(SYSID, ARM, 1), 30, "udp")
    assert ep.active_command(30).armed
    assert ep.counters.bad_signature_refused == 1
    # replay protection holds: the first ARM again is refused
    assert not ep.receive(old, 40, "udp")
    assert ep.counters.bad_signature_refused == 2


def test_forged_frame_before_a_new_station_does_not_keep_it_out():
    """The forged frame comes first: the station's stream is new to the vehicle."""
    ep, gcs = make(), GroundStation(secret_key=KEY, signing_timestamp=10**12)
    assert not ep.receive(forged_frame(gcs, SYSID), 0, "udp")
    assert not ep.active_command(0).armed
    # receive() is the verdict bridge/udp_peers.py admits a peer on
    assert ep.receive(gcs.command_long(SYSID, ARM, 1), 10, "udp")
    assert ep.active_command(10).armed
    assert ep.counters.bad_signature_refused == 1


def test_bare_parser_keeps_the_stream_timestamp_of_verified_frames_only():
    gcs = GroundStation(secret_key=KEY, signing_timestamp=10**12)
    parser = new_parser()
    require_signatures(parser, SigningConfig(required=True, secret_key=KEY))
    first = gcs.command_long(SYSID, ARM, 1)
    assert parse_datagram(parser, first).messages[0].get_type() == "COMMAND_LONG"
    stamps = dict(parser.signing.stream_timestamps)
    refused = parse_datagram(parser, forged_frame(gcs, SYSID)).messages
    assert [m.get_type() for m in refused] == ["BAD_DATA"]
    assert parser.signing.stream_timestamps == stamps
    assert parse_datagram(parser, gcs.command_long(SYSID, ARM, 0)).messages[0].get_type() == "COMMAND_LONG"
    assert parse_datagram(parser, first).messages[0].get_type() == "BAD_DATA"  # replay


def test_the_tlog_gets_every_frame_that_arrived_refused_or_not():
    ep = make()
    unsigned, wrong, good = GroundStation(), GroundStation(secret_key=bytes(32)), GroundStation(
        secret_key=KEY, signing_timestamp=10**12)
    sent = [unsigned.command_long(SYSID, ARM, 1), wrong.command_long(SYSID, ARM, 1),
            good.command_long(SYSID, ARM, 1)]
    logged = [ep.receive_logged(frame, 0, "udp") for frame in sent]
    assert [authentic for authentic, _ in logged] == [False, False, True]
    assert [frames for _, frames in logged] == [[frame] for frame in sent]  # as received, signature included
    assert ep.receive_logged(b"\x00" + sent[0], 10, "bus") == (True, [sent[0]])  # junk is not a frame
