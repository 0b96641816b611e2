"""Issue 3: MAVLink 2 signing end to end over UDP.

The vehicle requires signatures on its UDP links (scenario ``mavlink.signing``). A ground
station's unsigned ARM and an ARM signed with the wrong key are dropped and counted in
summary.json; the same ARM signed with the shared key (pymavlink signing, wall-clock
timestamps as mavutil.setup_signing uses) is accepted and the vehicle arms.
"""

from __future__ import annotations

import hashlib

import pytest

from conftest import read_summary
from test_gcs_common import (GroundStation, finish_run, free_ports, is_armed, start_run,
                             write_scenario)

pytestmark = pytest.mark.usefixtures("no_leftover_processes")

KEY = hashlib.sha256(b"skyground signing test").digest()
ARM = 400


def test_unsigned_arm_refused_signed_arm_accepted(tmp_path):
    ports = free_ports()
    signing = {"signing": {"required": True, "secret_key_hex": KEY.hex()}}
    scenario = write_scenario(tmp_path / "signing.toml", [
        ("quad1", "vehicles.quadrotor_participant",
         {"system_id": 1, "position": [0.0, 0.0, 0.0], "mavlink": signing}),
        ("udp", "bridge.mavlink_udp", {"vehicles": [1], **ports.params()}),
    ], duration_s=7.0, rtf=1.0)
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
