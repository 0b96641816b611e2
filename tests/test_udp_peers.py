"""The UDP peer table, the datagram/verdict schemas and the vehicle's verdict, without processes.

The end-to-end flood runs in tests/test_gcs_flood.py.
"""

from __future__ import annotations

import hashlib

import pytest
from pymavlink.dialects.v20 import common as mavlink

from bridge.participant import StepInfo, in_process
from bridge.schemas.clock import Message, SchemaError
from bridge.schemas.keys import mav_in_udp, mav_out, mav_udp_peers
from bridge.schemas.udp import UdpDatagram, UdpPeer, UdpPeers
from bridge.udp_peers import PeerTable
from vehicles.mav import VehicleEndpoint, load_endpoint_config
from vehicles.mav.gcs import GroundStation

KEY = hashlib.sha256(b"skyground peer table test").digest()
DEFAULT = ("127.0.0.1", 14550)
S = 1_000_000  # 1 s in us


def _table(capacity: int = 2) -> PeerTable:
    return PeerTable("sys1/gcs", DEFAULT, capacity, timeout_us=10 * S)


def test_schemas_round_trip_and_refuse_malformed_payloads():
    peer = UdpPeer(1, "192.168.4.20", 54321)
    datagram = UdpDatagram(peer, b"\xfd\x00anything")
    assert UdpDatagram.decode(datagram.encode()) == datagram
    assert UdpDatagram.decode(UdpDatagram(peer, b"").encode()).data == b""
    verdict = UdpPeers((peer, UdpPeer(0, "127.0.0.1", 1)))
    assert UdpPeers.decode(verdict.encode()) == verdict
    assert UdpPeers.decode(UdpPeers(()).encode()) == UdpPeers(())
    for bad in (b"", b"\x02" + datagram.encode()[1:], datagram.encode()[:5]):
        with pytest.raises(SchemaError):
            UdpDatagram.decode(bad)
    for bad in (b"", verdict.encode()[:-1], verdict.encode() + b"\x00"):
        with pytest.raises(SchemaError):
            UdpPeers.decode(bad)
    with pytest.raises(SchemaError):
        UdpPeer(0, "::1", 5).pack()


def test_full_table_of_live_peers_refuses_a_newcomer():
    table = _table()
    assert table.heard(("127.0.0.1", 1), 0) and table.heard(("127.0.0.1", 2), 1 * S)
    assert not table.heard(("127.0.0.1", 3), 10 * S)  # peer 1 silent exactly the timeout: live
    assert table.destinations == [DEFAULT, ("127.0.0.1", 1), ("127.0.0.1", 2)]
    assert (table.admitted, table.evicted, table.refused) == (2, 0, 1)


def test_a_silent_peer_gives_its_place_least_recently_heard_first():
    table = _table()
    table.heard(("127.0.0.1", 1), 0)
    table.heard(("127.0.0.1", 2), 1 * S)
    table.heard(("127.0.0.1", 1), 2 * S)  # peer 1 heard again: peer 2 is now the stalest
    assert table.heard(("127.0.0.1", 3), 11 * S + 1)
    assert table.destinations == [DEFAULT, ("127.0.0.1", 1), ("127.0.0.1", 3)]
    assert (table.admitted, table.evicted, table.refused) == (3, 1, 0)


def test_the_configured_peer_is_never_in_the_table():
    table = _table(capacity=0)
    assert table.heard(DEFAULT, 0) and not table.heard(("127.0.0.1", 9), 100 * S)
    assert table.destinations == [DEFAULT] and table.admitted == 0


def _endpoint(required: bool) -> VehicleEndpoint:
    signing = {"signing": {"required": True, "secret_key_hex": KEY.hex()}} if required else {}
    return VehicleEndpoint(load_endpoint_config(1, overrides=signing))


def test_vehicle_verdict_needs_an_authentic_frame():
    heartbeat = mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3)
    unsigned, signed = GroundStation(), GroundStation(secret_key=KEY, signing_timestamp=1000)
    wrong_key = GroundStation(secret_key=hashlib.sha256(b"other").digest())
    frame = unsigned.frame(heartbeat)
    bad_crc = frame[:-1] + bytes([frame[-1] ^ 0xFF])
    unknown = bytearray(frame)
    unknown[7:10] = (60000).to_bytes(3, "little")  # a message id the dialect does not know
    open_vehicle, signing_vehicle = _endpoint(False), _endpoint(True)
    for data in (b"\x00", b"\xfd" * 30, bad_crc, bytes(unknown), frame[:-3]):
        assert not open_vehicle.receive(data, 0, "udp")
    assert open_vehicle.receive(frame, 0, "udp")
    assert open_vehicle.receive(b"\x00" + frame, 0, "udp")  # junk before a good frame
    # a signing vehicle accepts an unsigned HEARTBEAT (MAVLink practice) but it vouches for nobody
    received = signing_vehicle.counters.frames_received
    assert not signing_vehicle.receive(frame, 0, "udp")
    assert signing_vehicle.counters.frames_received == received + 1
    assert not signing_vehicle.receive(wrong_key.frame(heartbeat), 0, "udp")
    assert signing_vehicle.receive(signed.frame(heartbeat), 0, "udp")
    assert signing_vehicle.receive(frame, 0, "bus")  # bus frames are trusted


def test_vehicle_participant_returns_the_senders_of_authentic_frames_only(tmp_path):
    mounted = in_process(__import__("vehicles.quadrotor_participant", fromlist=["create"]), "quad1",
                         {"system_id": 1, "position": [0.0, 0.0, 0.0]}, tmp_path)
    station = GroundStation()
    good, garbage, api = UdpPeer(0, "127.0.0.1", 40001), UdpPeer(0, "127.0.0.1", 40002), UdpPeer(1, "10.0.0.7", 40003)
    heartbeat = station.frame(mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3))
    datagrams = [UdpDatagram(good, heartbeat), UdpDatagram(garbage, b"\x00"), UdpDatagram(api, heartbeat),
                 UdpDatagram(good, heartbeat)]
    messages = [Message("udp", i, mav_in_udp(1), d.encode()) for i, d in enumerate(datagrams)]
    try:
        mounted.step(StepInfo(0, 0, 10_000), messages)
        _, _, outbox = mounted.context.take_outbox()
        mounted.context.run_deferred()
    finally:
        mounted.close()
    verdicts = [UdpPeers.decode(payload) for _, key, payload in outbox if key == mav_udp_peers(1)]
    assert verdicts == [UdpPeers((good, api))]
    assert any(key == mav_out(1) for _, key, _ in outbox)
