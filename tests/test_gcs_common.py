"""Shared tools of the ground-tool tests (no tests here): scenarios, runs, a pymavlink GCS.

The GCS is what MAVProxy does with ``--master=udpin:127.0.0.1:<port>``: bind the port the
vehicle sends to, learn the vehicle's address from its first datagram, answer there. It is
pymavlink's MAVLink 2 ``common`` dialect over a plain UDP socket. Wall-clock timeouts
here bound the *test*; nothing on the simulation side reads a wall clock.
"""

from __future__ import annotations

import csv
import math
import socket
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from pymavlink.dialects.v20 import common as mavlink

from vehicles.mav.gcs import GroundStation as CodecStation

from conftest import REPO

GCS_SYSID, GCS_COMPID = 255, mavlink.MAV_COMP_ID_MISSIONPLANNER


@dataclass(frozen=True)
class Ports:
    """UDP ports of one vehicle's two links (bridge.mavlink_udp parameters)."""

    gcs_local: int
    gcs_remote: int
    api_local: int
    api_remote: int

    def params(self) -> dict:
        return {"gcs_local_port": self.gcs_local, "gcs_remote_port": self.gcs_remote,
                "api_local_port": self.api_local, "api_remote_port": self.api_remote}


def free_ports() -> Ports:
    """Four distinct UDP ports free on loopback right now."""
    socks = []
    for _ in range(4):
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        s.bind(("127.0.0.1", 0))
        socks.append(s)
    numbers = [s.getsockname()[1] for s in socks]
    for s in socks:
        s.close()
    return Ports(*numbers)


def _toml(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(value) if math.isfinite(value) else ("inf" if value > 0 else "-inf")
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{k} = {_toml(v)}" for k, v in value.items()) + " }"
    raise TypeError(type(value))


def write_scenario(path: Path, participants: list[tuple[str, str, dict]], duration_s: float,
                   rtf: float, seed: int = 1) -> Path:
    """A scenario TOML with ``participants`` = [(name, module, params), ...]."""
    lines = [f"seed = {seed}", "step_s = 0.01", f"duration_s = {_toml(duration_s)}",
             f"rtf = {_toml(rtf)}", "[bus]", "timeout_s = 20.0", ""]
    for name, module, params in participants:
        lines += ["[[participants]]", f'name = "{name}"', f'module = "{module}"',
                  f"params = {_toml(params)}", ""]
    path.write_text("\n".join(lines))
    return path


def start_run(scenario: Path, out: Path, *extra: str) -> subprocess.Popen:
    """``skyground run`` in the background (stdout/stderr to files beside the run folder)."""
    log = out.parent / f"{out.name}.log"
    return subprocess.Popen(
        [sys.executable, "-m", "skyground", "run", str(scenario), "--out", str(out), "--no-progress",
         *extra], cwd=REPO, stdout=log.open("w"), stderr=subprocess.STDOUT)


def finish_run(proc: subprocess.Popen, timeout_s: float = 60.0) -> int:
    """Wait for the run to end by itself; kill it (and fail) if it does not."""
    try:
        return proc.wait(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait(timeout=10)
        raise AssertionError("run did not end in time") from None


def read_csv(path: Path) -> dict[int, dict[str, float]]:
    """A vehicle's time series keyed by sim time in ms."""
    rows = {}
    with path.open() as f:
        for row in csv.DictReader(f):
            values = {k: float(v) if v not in ("True", "False") else float(v == "True")
                      for k, v in row.items()}
            rows[round(values["t_s"] * 1000)] = values
    return rows


class GroundStation:
    """A pymavlink ground station on ``udpin:127.0.0.1:<port>`` (see the module docstring)."""

    def __init__(self, port: int, signing_key: bytes | None = None) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", port))
        self.sock.settimeout(0.01)
        self.codec = CodecStation(GCS_SYSID, GCS_COMPID)  # packing/parsing, no sockets
        self.mav = self.codec.mav
        if signing_key is not None:
            self.sign_with(signing_key)
        self.peer: tuple[str, int] | None = None
        self.last: dict[str, mavlink.MAVLink_message] = {}
        self.local_positions: list[mavlink.MAVLink_message] = []
        self.statustexts: list[str] = []
        self.acks: list[mavlink.MAVLink_message] = []

    def sign_with(self, key: bytes, link_id: int = 1) -> None:
        """Sign what we send from now on (pymavlink MAVLink 2 signing); accept unsigned input."""
        self.mav.signing.secret_key = key
        self.mav.signing.link_id = link_id
        # like mavutil.setup_signing: the ground station's wall clock, 10 us since 2015
        self.mav.signing.timestamp = int((time.time() - 1_420_070_400) * 100_000)
        self.mav.signing.sign_outgoing = True
        self.mav.signing.allow_unsigned_callback = lambda mav, msg_id: True

    def close(self) -> None:
        self.sock.close()

    def __enter__(self) -> GroundStation:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def poll(self, duration_s: float = 0.0) -> None:
        """Read and parse whatever arrives during ``duration_s`` (at least one read)."""
        end = time.monotonic() + duration_s
        while True:
            try:
                data, peer = self.sock.recvfrom(65535)
            except (TimeoutError, BlockingIOError):
                data = None
            if data:
                self.peer = peer
                for msg in self.mav.parse_buffer(data) or []:
                    kind = msg.get_type()
                    self.last[kind] = msg
                    if kind == "LOCAL_POSITION_NED":
                        self.local_positions.append(msg)
                    elif kind == "STATUSTEXT":
                        self.statustexts.append(msg.text)
                    elif kind == "COMMAND_ACK":
                        self.acks.append(msg)
            if time.monotonic() >= end:
                return

    def wait_for(self, kind: str, timeout_s: float, predicate=lambda m: True):
        """The first new ``kind`` message meeting ``predicate``; AssertionError on timeout."""
        self.last.pop(kind, None)
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            self.poll(0.02)
            msg = self.last.get(kind)
            if msg is not None and predicate(msg):
                return msg
            self.last.pop(kind, None)
        raise AssertionError(f"no {kind} within {timeout_s} s")

    def send(self, msg: mavlink.MAVLink_message) -> None:
        assert self.peer is not None, "no vehicle heard yet"
        self.sock.sendto(self.codec.frame(msg), self.peer)

    def send_raw(self, data: bytes) -> None:
        assert self.peer is not None, "no vehicle heard yet"
        self.sock.sendto(data, self.peer)

    def command(self, target: int, command: int, *params: float, timeout_s: float = 3.0,
                resend_s: float = 0.5) -> int | None:
        """COMMAND_LONG with retries like a GCS; the ACK result, or None if none came."""
        p = list(params) + [0.0] * (7 - len(params))
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            self.acks.clear()
            self.send(mavlink.MAVLink_command_long_message(target, 1, command, 0, *p))
            stop = min(end, time.monotonic() + resend_s)
            while time.monotonic() < stop:
                self.poll(0.02)
                for ack in self.acks:
                    if ack.command == command:
                        return int(ack.result)
        return None

    def attitude_setpoint(self, target: int, thrust: float, q=(1.0, 0.0, 0.0, 0.0)) -> None:
        """SET_ATTITUDE_TARGET: attitude ``q`` (NED/FRD), zero body yaw rate, ``thrust``."""
        self.send(mavlink.MAVLink_set_attitude_target_message(
            0, target, 1, 0b00000011, list(q), 0.0, 0.0, 0.0, thrust))

    def stream(self, target: int, thrust: float, duration_s: float, rate_hz: float = 20.0) -> None:
        """Stream attitude setpoints at ``rate_hz`` (wall clock) while polling."""
        end = time.monotonic() + duration_s
        while time.monotonic() < end:
            self.attitude_setpoint(target, thrust)
            self.poll(1.0 / rate_hz)


def mavsdk_autopilot(sdk, port: int):
    """Connect MAVSDK ``sdk`` on UDP ``port`` (as QGC/MAVSDK listen) and return the first autopilot."""
    import mavsdk

    assert sdk.add_any_connection(f"udpin://127.0.0.1:{port}") == mavsdk.ConnectionResult.SUCCESS
    system = sdk.first_autopilot(30.0)
    assert system is not None, "MAVSDK found no autopilot"
    return system


def custom_main_mode(heartbeat: mavlink.MAVLink_message) -> int:
    """PX4 main mode of a HEARTBEAT (custom_mode = main << 16 | sub << 24)."""
    return (heartbeat.custom_mode >> 16) & 0xFF


def is_armed(heartbeat: mavlink.MAVLink_message) -> bool:
    return bool(heartbeat.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
