"""A flood of datagrams from many source ports cannot take a ground station's place.

A quadrotor runs at ``--rtf 1`` with its UDP links (bridge.mavlink_udp). Besides the
configured ground station (the GCS link's default peer, 14550 in PX4 SITL), a second
pymavlink ground station talks to the vehicle from its own port, sending HEARTBEAT at
1 Hz as QGroundControl and MAVSDK do, and is admitted as a peer. Then:

1. 40 one-byte datagrams arrive from 40 distinct source ports (the attack that evicted
   the second station when any datagram registered a peer);
2. a second later, 10 more sources each send one valid MAVLink frame (a HEARTBEAT, and
   an ARM): without signing these are legitimate newcomers, 7 are admitted (max_peers 8,
   the second station holds one place) and 3 refused, because a full table of live
   peers refuses newcomers; with signing required they are unsigned, so none is admitted.

What is asserted and why: every LOCAL_POSITION_NED (10 Hz) the vehicle sent from before
the flood to 2 s after it reached both stations, checked in simulated time
(``time_boot_ms``) so machine load cannot fake or hide a gap: no gap above 0.2 s (two
stream periods, room for one datagram lost by the kernel). An evicted station would lose
everything until its next heartbeat re-registered it; the flood is sent 0.15 s after a
heartbeat, so that gap would be about 0.85 s. The flood's sources receive nothing, and
summary.json lists the second station (and, without signing, the 7 newcomers) as the
link's peers.
"""

from __future__ import annotations

import hashlib
import socket
import time

import pytest
from pymavlink.dialects.v20 import common as mavlink

from conftest import read_summary
from test_gcs_common import GroundStation, finish_run, free_ports, start_run, write_scenario
from vehicles.mav.gcs import GroundStation as CodecStation

pytestmark = [pytest.mark.slow, pytest.mark.usefixtures("no_leftover_processes")]

SYSID = 1
KEY = hashlib.sha256(b"skyground flood test").digest()
HEARTBEAT_S = 1.0  # the second station's heartbeat interval (QGC, MAVSDK: 1 Hz)
STREAM_PERIOD_MS = 100  # LOCAL_POSITION_NED at 10 Hz (vehicles/mav/px4_defaults.toml)
MAX_PEERS = 8  # bridge.mavlink_udp's default
N_GARBAGE, N_VALID = 40, 10


def _heartbeat() -> mavlink.MAVLink_heartbeat_message:
    return mavlink.MAVLink_heartbeat_message(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID,
                                             0, 0, mavlink.MAV_STATE_ACTIVE, 3)


class Stations:
    """The configured station and the second one, polled in turn; the second beats at 1 Hz."""

    def __init__(self, gcs: GroundStation, second: GroundStation) -> None:
        self.gcs, self.second = gcs, second
        for station in (gcs, second):
            station.sock.settimeout(0.002)
        self.last_beat = -HEARTBEAT_S

    def run(self, duration_s: float) -> None:
        end = time.monotonic() + duration_s
        while time.monotonic() < end:
            if time.monotonic() - self.last_beat >= HEARTBEAT_S:
                self.second.send(_heartbeat())
                self.last_beat = time.monotonic()
            self.second.poll(0.01)
            self.gcs.poll(0.01)


def _sources(n: int) -> list[socket.socket]:
    socks = []
    for _ in range(n):
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sock.bind(("127.0.0.1", 0))
        sock.setblocking(False)
        socks.append(sock)
    return socks


def _received(sock: socket.socket) -> int:
    """Datagrams waiting at ``sock`` (it is drained)."""
    count = 0
    while True:
        try:
            sock.recvfrom(65535)
        except BlockingIOError:
            return count
        count += 1


def _largest_gap_ms(station: GroundStation, start_ms: int, end_ms: int) -> int:
    times = sorted({m.time_boot_ms for m in station.local_positions if start_ms <= m.time_boot_ms <= end_ms})
    assert times and times[0] - start_ms <= STREAM_PERIOD_MS and end_ms - times[-1] <= STREAM_PERIOD_MS
    return max(b - a for a, b in zip(times, times[1:], strict=False))


@pytest.mark.parametrize("signing", [False, True], ids=["unsigned", "signing"])
def test_flood_from_many_ports_leaves_a_second_station_uninterrupted(tmp_path, signing):
    ports = free_ports()
    mavlink_params = {"signing": {"required": True, "secret_key_hex": KEY.hex()}} if signing else {}
    scenario = write_scenario(tmp_path / "flood.toml", [
        ("quad1", "vehicles.quadrotor_participant",
         {"system_id": SYSID, "position": [0.0, 0.0, 0.0], "mavlink": mavlink_params}),
        ("udp", "bridge.mavlink_udp", {"vehicles": [SYSID], **ports.params()}),
    ], duration_s=9.0, rtf=1.0)
    out = tmp_path / "run"
    vehicle = ("127.0.0.1", ports.gcs_local)
    garbage, valid = _sources(N_GARBAGE), _sources(N_VALID)
    newcomer = CodecStation()  # unsigned frames, as a pymavlink station packs them
    try:
        with GroundStation(ports.gcs_remote) as gcs, GroundStation(0, KEY if signing else None) as second:
            second.peer = vehicle
            second_address = "127.0.0.1:%d" % second.sock.getsockname()[1]
            stations = Stations(gcs, second)
            proc = start_run(scenario, out)
            try:
                gcs.wait_for("HEARTBEAT", 30.0, lambda m: m.get_srcSystem() == SYSID)
                stations.run(1.5)
                assert second.local_positions, "the second station was never admitted"
                start_ms = second.local_positions[-1].time_boot_ms
                stations.run(stations.last_beat + 0.15 + HEARTBEAT_S - time.monotonic())
                for sock in garbage:
                    sock.sendto(b"\x00", vehicle)
                stations.run(1.0)
                for sock in valid:
                    sock.sendto(newcomer.frame(_heartbeat()), vehicle)
                    sock.sendto(newcomer.command_long(SYSID, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1.0), vehicle)
                stations.run(2.0)
                end_ms = min(s.local_positions[-1].time_boot_ms for s in (gcs, second))
            finally:
                rc = finish_run(proc)
        assert rc == 0, (out.parent / "run.log").read_text()[-2000:]
        assert end_ms - start_ms >= 3500
        for station in (gcs, second):
            gap = _largest_gap_ms(station, start_ms, end_ms)
            assert gap <= 2 * STREAM_PERIOD_MS, f"telemetry interrupted for {gap} ms of sim time"
        assert sum(_received(sock) for sock in garbage) == 0, "a one-byte datagram made its sender a peer"
        answered = [_received(sock) > 0 for sock in valid]
        admitted = 0 if signing else MAX_PEERS - 1
        assert sum(answered) == admitted, f"{sum(answered)} of {N_VALID} newcomers answered"
    finally:
        for sock in garbage + valid:
            sock.close()
    link = read_summary(out)["participants"]["udp"]["sys1/gcs"]
    assert link["peers"][0] == second_address and len(link["peers"]) == 1 + admitted
    assert link["peers_refused"] == (0 if signing else N_VALID - admitted)
    assert link["datagrams_in"] >= N_GARBAGE + 2 * N_VALID
    c = read_summary(out)["participants"]["quad1"]["vehicles"]["quad1"]["mavlink"]
    assert c["truncated"] + c["bad_frames"] >= N_GARBAGE
    if signing:
        assert c["unsigned_refused"] >= N_VALID  # the ARMs; the unsigned HEARTBEATs pass, admit nobody
