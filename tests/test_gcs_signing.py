"""MAVLink 2 signing end to end over UDP.

The vehicle requires signatures on its UDP links (scenario ``mavlink.signing``). A ground
station's unsigned ARM and an ARM signed with the wrong key are dropped and counted in
summary.json; the same ARM signed with the shared key (pymavlink signing, wall-clock
timestamps as mavutil.setup_signing uses) is accepted and the vehicle arms. A forged
frame carrying a station's ids and a far-future timestamp neither keeps that station
from being admitted as a peer of the UDP link nor makes its later signed frames replays.
"""

from __future__ import annotations

import hashlib
import socket

import pytest

from conftest import read_summary
from test_gcs_common import (GroundStation, finish_run, free_ports, is_armed, start_run,
                             write_scenario)
from vehicles.mav.gcs import GroundStation as CodecStation

pytestmark = [pytest.mark.slow, pytest.mark.usefixtures("no_leftover_processes")]

KEY = hashlib.sha256(b"skyground signing test").digest()
ARM = 400
FAR_FUTURE = 2**48 - 2  # signing timestamp, 10 us units: about 89 years after 2015


def _signing_scenario(path, ports, duration_s: float):
    """A quadrotor requiring signatures on its UDP links, at ``--rtf 1``."""
    signing = {"signing": {"required": True, "secret_key_hex": KEY.hex()}}
    return write_scenario(path, [
        ("quad1", "vehicles.quadrotor_participant",
         {"system_id": 1, "position": [0.0, 0.0, 0.0], "mavlink": signing}),
        ("udp", "bridge.mavlink_udp", {"vehicles": [1], **ports.params()}),
    ], duration_s=duration_s, rtf=1.0)


def test_unsigned_arm_refused_signed_arm_accepted(tmp_path):
    ports = free_ports()
    scenario = _signing_scenario(tmp_path / "signing.toml", ports, duration_s=7.0)
    out = tmp_path / "run"
    with GroundStation(ports.gcs_remote) as gcs:
        proc = start_run(scenario, out)
        try:
            gcs.wait_for("HEARTBEAT", 30.0, lambda m: m.get_srcSystem() == 1)
            unsigned = gcs.command(1, ARM, 1.0, timeout_s=1.0, resend_s=0.25)  # 4 tries
            hb_unsigned = gcs.wait_for("HEARTBEAT", 2.0, lambda m: m.get_srcSystem() == 1)
            gcs.sign_with(hashlib.sha256(b"not the key").digest())
            wrong_key = gcs.command(1, ARM, 1.0, timeout_s=1.0, resend_s=0.25)
            hb_wrong = gcs.wait_for("HEARTBEAT", 2.0, lambda m: m.get_srcSystem() == 1)
            gcs.sign_with(KEY)
            signed = gcs.command(1, ARM, 1.0, timeout_s=2.0)
            hb_signed = gcs.wait_for("HEARTBEAT", 2.0, lambda m: m.get_srcSystem() == 1)
        finally:
            rc = finish_run(proc)
    assert rc == 0, (out.parent / "run.log").read_text()[-2000:]
    assert unsigned is None and not is_armed(hb_unsigned), "unsigned ARM was obeyed"
    assert wrong_key is None and not is_armed(hb_wrong), "ARM signed with a wrong key was obeyed"
    assert signed == 0 and is_armed(hb_signed), "signed ARM refused"
    c = read_summary(out)["participants"]["quad1"]["vehicles"]["quad1"]["mavlink"]
    assert c["unsigned_refused"] >= 4
    assert c["bad_signature_refused"] >= 4
    assert c["internal_errors"] == 0


def test_forged_frame_neither_keeps_out_nor_blocks_a_signed_station(tmp_path):
    ports = free_ports()
    scenario = _signing_scenario(tmp_path / "forged.toml", ports, duration_s=6.0)
    out = tmp_path / "run"
    vehicle = ("127.0.0.1", ports.gcs_local)
    # the forger knows the station's ids (255/190, link 1) but not the key
    forger = CodecStation(255, 190, secret_key=bytes(32), signing_timestamp=FAR_FUTURE, link_id=1)
    with GroundStation(ports.gcs_remote) as gcs, GroundStation(0, KEY) as station, \
            socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as forged:
        station.peer = vehicle  # not the configured station: answered only once admitted
        proc = start_run(scenario, out)
        try:
            gcs.wait_for("HEARTBEAT", 30.0, lambda m: m.get_srcSystem() == 1)
            forged.sendto(forger.command_long(1, ARM, 1), vehicle)  # before the station's first frame
            armed = station.command(1, ARM, 1.0, timeout_s=2.0)
            hb_armed = station.wait_for("HEARTBEAT", 2.0, lambda m: m.get_srcSystem() == 1)
            forged.sendto(forger.command_long(1, ARM, 1), vehicle)  # amid the station's stream
            disarmed = station.command(1, ARM, 0.0, timeout_s=2.0)
            hb_disarmed = station.wait_for("HEARTBEAT", 2.0, lambda m: m.get_srcSystem() == 1)
        finally:
            rc = finish_run(proc)
    assert rc == 0, (out.parent / "run.log").read_text()[-2000:]
    assert armed == 0 and is_armed(hb_armed), "signed ARM after a forged frame not obeyed"
    assert disarmed == 0 and not is_armed(hb_disarmed), "signed DISARM after a forged frame not obeyed"
    c = read_summary(out)["participants"]["quad1"]["vehicles"]["quad1"]["mavlink"]
    assert c["bad_signature_refused"] == 2  # the two forged frames, no signed one
    assert c["internal_errors"] == 0
