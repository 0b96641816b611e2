"""Robustness: >= 10,000 random, mutated and hostile-but-valid frames never raise."""

import math

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from vehicles.mav import VehicleEndpoint, VehicleSnapshot, load_endpoint_config
from vehicles.mav.gcs import GroundStation

SYSID = 5
INT_RANGES = {"uint8_t": (0, 255), "int8_t": (-128, 127), "uint16_t": (0, 65535),
              "int16_t": (-32768, 32767), "uint32_t": (0, 2**32 - 1),
              "int32_t": (-2**31, 2**31 - 1), "uint64_t": (0, 2**64 - 1),
              "int64_t": (-2**63, 2**63 - 1)}
TYPES = [mavlink.MAVLink_command_long_message, mavlink.MAVLink_command_int_message,
         mavlink.MAVLink_set_attitude_target_message,
         mavlink.MAVLink_set_position_target_local_ned_message,
         mavlink.MAVLink_param_set_message, mavlink.MAVLink_param_request_read_message,
         mavlink.MAVLink_param_request_list_message, mavlink.MAVLink_set_mode_message,
         mavlink.MAVLink_ping_message, mavlink.MAVLink_timesync_message,
         mavlink.MAVLink_mission_request_list_message, mavlink.MAVLink_heartbeat_message]
COMMANDS = [400, 176, 22, 21, 520, 512, 511, 510, 519, 410, 246, 183, 0, 65535]


def hostile_float(rng):
    if rng.random() < 0.3:
        return float(rng.choice([math.nan, math.inf, -math.inf, 0.0, 1.0, 21196.0, -1.0, 1e30]))
    return float(np.frombuffer(rng.integers(0, 2**32, dtype=np.uint64).astype(np.uint32)
                               .tobytes(), dtype=np.float32)[0])


def hostile_value(rng, ftype, name):
    if name == "target_system":
        return SYSID if rng.random() < 0.7 else int(rng.integers(0, 256))
    if name == "target_component":
        return int(rng.choice([0, 1, 1, 190]))
    if name == "command":
        return int(rng.choice(COMMANDS))
    if ftype in ("float", "double"):
        return hostile_float(rng)
    if ftype == "char":
        return bytes(rng.integers(0, 256, size=int(rng.integers(0, 17)), dtype=np.uint8))
    lo, hi = INT_RANGES[ftype]
    if rng.random() < 0.5:
        return [lo, hi, 0, 1][int(rng.integers(4))]
    return lo + int(rng.integers(0, 2**62)) % (hi - lo + 1)


def random_message(rng):
    cls = TYPES[int(rng.integers(len(TYPES)))]
    args = []
    lengths = dict(zip(cls.ordered_fieldnames, cls.array_lengths))  # wire order
    for name, ftype in zip(cls.fieldnames, cls.fieldtypes):
        length = lengths[name]
        if length and ftype != "char":
            args.append([hostile_value(rng, ftype, name) for _ in range(length)])
        else:
            args.append(hostile_value(rng, ftype, name))
    return cls(*args)


def mutate(rng, frame):
    data = bytearray(frame)
    op = int(rng.integers(5))
    if op == 0 and data:
        for _ in range(int(rng.integers(1, 4))):
            data[int(rng.integers(len(data)))] ^= 1 << int(rng.integers(8))
    elif op == 1:
        data = data[:int(rng.integers(len(data) + 1))]
    elif op == 2:
        pos = int(rng.integers(len(data) + 1))
        data[pos:pos] = bytes(rng.integers(0, 256, size=int(rng.integers(1, 20)), dtype=np.uint8))
    elif op == 3:
        data = bytes(rng.integers(0, 256, size=int(rng.integers(0, 300)), dtype=np.uint8))
    else:
        data = bytes([0xFD]) + bytes(data[1:])  # keep marker, maybe garbage header
    return bytes(data)


def command_is_sane(cmd):
    values = [cmd.roll_rad, cmd.pitch_rad, cmd.yaw_rate_radps, cmd.thrust_normalized,
              cmd.forward_accel_mps2, cmd.turn_rate_radps]
    return all(math.isfinite(v) for v in values) and 0.0 <= cmd.thrust_normalized <= 1.0


def test_fuzz_frames_never_raise_and_command_stays_sane():
    rng = np.random.default_rng(20240611)
    gcs = GroundStation()
    endpoints = [VehicleEndpoint(load_endpoint_config(SYSID, kind)) for kind in ("quadrotor", "rover")]
    snap = VehicleSnapshot(np.array([0.0, 0.0, 1.0]), np.zeros(3), np.array([1.0, 0, 0, 0]),
                           np.zeros(3), np.array([0.0, 0.0, 9.81]), landed=False)
    t_us = 0
    for i in range(12_000):
        frame = gcs.frame(random_message(rng))
        data = frame if rng.random() < 0.5 else mutate(rng, frame)
        if rng.random() < 0.1:
            data = data + gcs.frame(random_message(rng))  # several frames per datagram
        ep = endpoints[i % 2]
        ep.receive(data, t_us, "udp" if rng.random() < 0.5 else "bus")
        if i % 50 == 0:
            t_us += 10_000
            ep.update(t_us, snap)
            assert command_is_sane(ep.active_command(t_us))
            ep.drain()
    total = {k: sum(ep.counters_dict()[k] for ep in endpoints) for k in endpoints[0].counters_dict()}
    assert total["internal_errors"] == 0, total  # no parser or handler exception was swallowed
    # the corpus did reach the interesting paths
    assert total["bad_crc"] > 500 and total["truncated"] > 500
    assert total["rejected_setpoints"] > 100 and total["rejected_commands"] > 100
    assert total["frames_handled"] > 1000
    # after the fuzz each vehicle still answers a well-formed frame from a fresh tool
    for ep in endpoints:
        ep.drain()
        tool = GroundStation()
        ep.receive(tool.frame(mavlink.MAVLink_ping_message(42, 9, 0, 0)), t_us, "udp")
        pings = [m for m in tool.parse(ep.drain()) if m.get_type() == "PING"]
        assert [(m.time_usec, m.seq, m.target_system) for m in pings] == [(42, 9, 255)]
