"""At least 10,000 random and mutated frames at the UDP port of a hovering quadrotor.

The quadrotor takes off over the bus (mission.takeoff_hold: ARM, NAV_TAKEOFF to 1.5 m,
then Hold). Once its telemetry shows it settled, a ground station throws garbage,
truncated frames, bad CRCs, mangled headers, frames for other system ids, and NaN / inf /
out-of-range setpoints and commands at the GCS link. No frame is a valid in-range command
to the vehicle's own system id (those would be legitimate). The vehicle must stay within
5 cm of where it hovered, the run must end with exit 0, and summary.json must show every
kind of bad frame counted, with no internal error.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink

from conftest import read_summary
from test_gcs_common import (GroundStation, custom_main_mode, finish_run, free_ports, is_armed,
                             read_csv, start_run, write_scenario)
from vehicles.mav.codec import MavCodec

pytestmark = pytest.mark.usefixtures("no_leftover_processes")

SYSID = 1
ALTITUDE_M = 1.5
N_FRAMES = 12_000
FRAMES_PER_STEP = 25  # the fuzz lasts 4.8 s of simulated time, however fast the host runs
AUTO, LOITER = 4, 3
NAN, INF = float("nan"), float("inf")


def _bad_setpoints() -> list[mavlink.MAVLink_message]:
    """SET_ATTITUDE_TARGET to our vehicle that must be refused (docs/mavlink.md)."""
    level = [1.0, 0.0, 0.0, 0.0]
    tilt80 = [math.cos(math.radians(40)), math.sin(math.radians(40)), 0.0, 0.0]
    att = mavlink.MAVLink_set_attitude_target_message
    return [
        att(0, SYSID, 1, 0b011, [NAN, 0, 0, 0], 0, 0, 0, 0.4),
        att(0, SYSID, 1, 0b011, level, 0, 0, 0, NAN),
        att(0, SYSID, 1, 0b011, level, 0, 0, 0, INF),
        att(0, SYSID, 1, 0b011, level, 0, 0, 0, 1.5),
        att(0, SYSID, 1, 0b011, level, 0, 0, 0, -0.1),
        att(0, SYSID, 1, 0b011, [2.0, 0, 0, 0], 0, 0, 0, 0.4),
        att(0, SYSID, 1, 0b011, tilt80, 0, 0, 0, 0.4),
        att(0, SYSID, 1, 0b011, level, 0, 0, 100.0, 0.4),
        att(0, SYSID, 1, 0b011, level, 0, 0, -INF, 0.4),
        att(0, SYSID, 1, 0b11000111, level, 0, 0, 0, 0.4),  # ignores every field
        att(0, SYSID, 1, 0b10000000, level, 1.0, 1.0, 0, 0.4),  # rate control
    ]


def _bad_commands() -> list[mavlink.MAVLink_message]:
    """Commands to our vehicle with NaN / out-of-range parameters or unknown ids."""
    cmd = mavlink.MAVLink_command_long_message
    return [
        cmd(SYSID, 1, 400, 0, NAN, 0, 0, 0, 0, 0, 0),
        cmd(SYSID, 1, 400, 0, 7.0, 0, 0, 0, 0, 0, 0),
        cmd(SYSID, 1, 400, 0, INF, 21196, 0, 0, 0, 0, 0),
        cmd(SYSID, 1, 176, 0, NAN, 6, 0, 0, 0, 0, 0),
        cmd(SYSID, 1, 176, 0, 1, 99, 0, 0, 0, 0, 0),
        cmd(SYSID, 1, 176, 0, 1, -INF, 0, 0, 0, 0, 0),
        cmd(SYSID, 1, 176, 0, 1, 4, 77, 0, 0, 0, 0),
        cmd(SYSID, 1, 176, 0, 1e9, 6, 0, 0, 0, 0, 0),
        cmd(SYSID, 1, 40001, 0, 1, 2, 3, 4, 5, 6, 7),
        cmd(SYSID, 1, 65535, 0, NAN, NAN, NAN, NAN, NAN, NAN, NAN),
        mavlink.MAVLink_set_position_target_local_ned_message(  # a quadrotor refuses it
            0, SYSID, 1, 1, 0b110000111111, 0, 0, 0, 0, 0, 0, NAN, 1, 0, 0, 0),
    ]


def _other_targets(rng: np.random.Generator) -> mavlink.MAVLink_message:
    """A legitimate command, but for another system id."""
    other = int(rng.integers(2, 255))
    choice = int(rng.integers(4))
    if choice == 0:
        return mavlink.MAVLink_command_long_message(other, 1, 400, 0, 0, 21196, 0, 0, 0, 0, 0)
    if choice == 1:
        return mavlink.MAVLink_command_long_message(other, 1, 21, 0, 0, 0, 0, 0, 0, 0, 0)
    if choice == 2:
        return mavlink.MAVLink_set_attitude_target_message(
            0, other, 1, 0b011, [0.9, 0.43, 0, 0], 0, 0, 0, 1.0)
    return mavlink.MAVLink_set_mode_message(other, 1, 6 << 16)


def fuzz_frames(rng: np.random.Generator, n: int) -> tuple[list[bytes], dict[str, int]]:
    """``n`` hostile datagrams, and how many of each kind."""
    codec = MavCodec(255, 190)
    setpoints, commands = _bad_setpoints(), _bad_commands()
    kinds = ("garbage", "truncated", "bad_crc", "header", "other_target", "bad_setpoint",
             "bad_command")
    counts = dict.fromkeys(kinds, 0)
    out = []

    def valid_frame() -> bytes:
        msg = (setpoints + commands)[int(rng.integers(len(setpoints) + len(commands)))]
        return codec.pack(msg)

    for _ in range(n):
        kind = kinds[int(rng.integers(len(kinds)))]
        counts[kind] += 1
        if kind == "garbage":
            data = rng.integers(0, 256, int(rng.integers(1, 300)), dtype=np.uint8).tobytes()
            if rng.random() < 0.5:
                data = bytes([0xFD]) + data  # looks like a MAVLink 2 start
            out.append(data)
        elif kind == "truncated":
            frame = valid_frame()
            out.append(frame[: int(rng.integers(1, len(frame)))])
        elif kind == "bad_crc":
            frame = bytearray(valid_frame())
            i = int(rng.integers(10, len(frame)))  # payload or checksum byte
            frame[i] ^= int(rng.integers(1, 256))
            out.append(bytes(frame))
        elif kind == "header":
            frame = bytearray(valid_frame())
            field = int(rng.integers(1, 10))  # len, flags, seq, ids, msgid
            if field == 1:  # a payload length that does not match
                frame[1] = (frame[1] + 1 + int(rng.integers(200))) % 256
            else:
                frame[field] = int(rng.integers(0, 256))
            out.append(bytes(frame))
        elif kind == "other_target":
            out.append(codec.pack(_other_targets(rng)))
        elif kind == "bad_setpoint":
            out.append(codec.pack(setpoints[int(rng.integers(len(setpoints)))]))
        else:
            out.append(codec.pack(commands[int(rng.integers(len(commands)))]))
    return out, counts


def test_fuzz_frames_are_what_they_claim():
    """The generator's valid-looking kinds decode to refusable frames (no legit command)."""
    frames, counts = fuzz_frames(np.random.default_rng(7), 2000)
    assert sum(counts.values()) == 2000 and min(counts.values()) > 200
    parser = mavlink.MAVLink(None)
    parser.robust_parsing = True
    for frame in frames:
        for msg in parser.parse_buffer(frame) or []:
            if msg.get_type() == "BAD_DATA":
                continue
            target = getattr(msg, "target_system", None)
            assert target != SYSID or msg.get_type() in ("COMMAND_LONG", "SET_ATTITUDE_TARGET",
                                                         "SET_POSITION_TARGET_LOCAL_NED")
        parser.buf, parser.buf_index = bytearray(), 0
        parser.expected_length = mavlink.HEADER_LEN_V1 + 2


@pytest.mark.slow
def test_fuzz_at_udp_port_while_hovering(tmp_path):
    ports = free_ports()
    scenario = write_scenario(tmp_path / "fuzz.toml", [
        # PX4 raises a takeoff below MIS_TAKEOFF_ALT (2.5 m) to it: lower it for a 1.5 m hover
        ("quad1", "vehicles.quadrotor_participant",
         {"system_id": SYSID, "position": [0.5, -0.25, 0.0], "yaw_deg": 90.0,
          "mavlink": {"params": {"MIS_TAKEOFF_ALT": 1.0}}}),
        ("mission", "mission.takeoff_hold", {"system_id": SYSID, "altitude_m": ALTITUDE_M}),
        ("udp", "bridge.mavlink_udp", {"vehicles": [SYSID], **ports.params()}),
    ], duration_s=14.0, rtf=1.0)
    out = tmp_path / "run"
    frames, kinds = fuzz_frames(np.random.default_rng(2024), N_FRAMES)
    with GroundStation(ports.gcs_remote) as gcs:
        proc = start_run(scenario, out)
        try:
            settled = gcs.wait_for("LOCAL_POSITION_NED", 40.0, lambda m: (
                abs(m.z + ALTITUDE_M) < 0.02 and abs(m.vz) < 0.02))
            t_start_ms = settled.time_boot_ms
            sent = 0
            while sent < len(frames):  # paced by the vehicle's clock (its telemetry), not the host's
                assert proc.poll() is None, "the run ended before every frame was sent"
                elapsed_ms = gcs.local_positions[-1].time_boot_ms - t_start_ms
                due = min(len(frames), FRAMES_PER_STEP * (elapsed_ms // 10 + 1))
                for frame in frames[sent:due]:
                    gcs.send_raw(frame)
                sent = max(sent, due)
                gcs.poll(0.008)
            hb = gcs.wait_for("HEARTBEAT", 3.0, lambda m: m.get_srcSystem() == SYSID)
            t_end_ms = gcs.local_positions[-1].time_boot_ms
        finally:
            rc = finish_run(proc)
    assert rc == 0, (out.parent / "run.log").read_text()[-2000:]
    assert is_armed(hb) and custom_main_mode(hb) == AUTO and (hb.custom_mode >> 24) == LOITER
    rows = read_csv(out / "quad1.csv")
    start = np.array([rows[t_start_ms][k] for k in ("x_m", "y_m", "z_m")])
    window = [t for t in rows if t >= t_start_ms]
    assert max(window) - t_end_ms >= 0 and t_end_ms - t_start_ms >= 2000
    deviation = max(np.linalg.norm(np.array([rows[t][k] for k in ("x_m", "y_m", "z_m")]) - start)
                    for t in window)
    assert deviation <= 0.05, f"moved {deviation:.4f} m under fuzz"
    summary = read_summary(out)
    assert summary["completed"] is True
    udp = summary["participants"]["udp"]["sys1/gcs"]
    assert udp["datagrams_in"] >= 10_000
    c = summary["participants"]["quad1"]["vehicles"]["quad1"]["mavlink"]
    assert c["internal_errors"] == 0
    for counter in ("bad_crc", "bad_frames", "truncated", "other_target", "rejected_setpoints",
                    "rejected_commands"):
        assert c[counter] > 100, f"{counter} = {c[counter]}: fuzz not seen"
    assert c["other_target"] >= kinds["other_target"]
    assert c["rejected_setpoints"] >= kinds["bad_setpoint"]
