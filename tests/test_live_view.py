"""``skyground run lift --view PORT``: a WebSocket client sees the run live, as Foxglove would.

The client speaks the Foxglove WebSocket protocol with the ``websockets`` package: it reads
the server's info and advertised channels, subscribes to ``/scene`` and ``/pose/quad1``,
and decodes their messages with the schemas the server advertised, while the run goes.
"""

from __future__ import annotations

import asyncio
import base64
import json
import os
import re
import socket
import struct
import subprocess
import sys
import time
from pathlib import Path

import pytest

from conftest import REPO, read_summary
from foxglove_helpers import decode, stamp_ns

pytestmark = pytest.mark.slow

websockets = pytest.importorskip("websockets")

DURATION_S = 3.0  # sim seconds, paced to real time by --view
# foxglove-sdk serves foxglove.sdk.v1, the successor of foxglove.websocket.v1 (same
# operations); a client offers both, as the Foxglove app does
SUBPROTOCOLS = ["foxglove.sdk.v1", "foxglove.websocket.v1"]
WANTED = ("/scene", "/pose/quad1", "/bus/mission/lift/state")
MESSAGE_DATA, TIME = 0x01, 0x02


def _free_tcp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _start(out: Path, port: int, *extra: str) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    return subprocess.Popen([sys.executable, "-m", "skyground", "run", "lift", "--view", str(port), "--duration",
                             f"{DURATION_S:g}", "--no-progress", "--out", str(out), *extra],
                            cwd=REPO, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


async def _watch(port: int, run: subprocess.Popen, timeout_s: float = 60.0) -> dict:
    """Connect, subscribe to WANTED, and return what arrived before the run ended."""
    deadline = time.monotonic() + timeout_s
    while True:
        try:
            ws = await websockets.connect(f"ws://127.0.0.1:{port}", subprotocols=SUBPROTOCOLS, open_timeout=5)
            break
        except (OSError, websockets.exceptions.InvalidHandshake):
            assert run.poll() is None, run.communicate()
            assert time.monotonic() < deadline, "the live view never accepted a connection"
            await asyncio.sleep(0.1)
    seen = {"protocol": ws.subprotocol, "channels": {}, "messages": {}, "times": [], "server": None}
    subscriptions: dict[int, dict] = {}
    async with ws:
        while len(seen["messages"]) < len(WANTED) or not seen["times"]:
            try:
                raw = await asyncio.wait_for(ws.recv(), timeout=max(0.1, deadline - time.monotonic()))
            except websockets.exceptions.ConnectionClosed:  # the run ended: what arrived is checked
                break
            if isinstance(raw, str):
                message = json.loads(raw)
                if message["op"] == "serverInfo":
                    seen["server"] = message
                elif message["op"] == "status":
                    seen.setdefault("status", []).append(message)
                    # foxglove-sdk 0.30 can advertise a channel a moment before it takes
                    # subscriptions to it (seen under load): subscribe again, a few times at most
                    unknown = re.fullmatch(r"Unknown channel ID: (\d+)", message["message"])
                    retry = unknown and next((sid for sid, c in subscriptions.items()
                                              if c["id"] == int(unknown.group(1))), None)
                    if retry and len(seen["status"]) <= 10:
                        await asyncio.sleep(0.05)
                        await ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                            {"id": retry, "channelId": subscriptions[retry]["id"]}]}))
                elif message["op"] == "advertise":
                    for channel in message["channels"]:
                        seen["channels"][channel["topic"]] = channel
                        if channel["topic"] in WANTED:
                            sid = len(subscriptions) + 1
                            subscriptions[sid] = channel
                            await ws.send(json.dumps({"op": "subscribe",
                                                      "subscriptions": [{"id": sid, "channelId": channel["id"]}]}))
            elif raw[0] == MESSAGE_DATA:
                sid, log_time = struct.unpack_from("<IQ", raw, 1)
                channel = subscriptions[sid]
                value = _decode(channel, raw[13:])
                # the first of each topic (of the scene: the first showing the vehicle)
                if channel["topic"] not in seen["messages"] and (
                        channel["topic"] != "/scene" or any(e["id"] == "quad1" for e in value["entities"])):
                    seen["messages"][channel["topic"]] = (log_time, value, run.poll())
            elif raw[0] == TIME:
                seen["times"].append((struct.unpack_from("<Q", raw, 1)[0], run.poll()))
    return seen


def _decode(channel: dict, data: bytes) -> dict:
    encoding = channel.get("schemaEncoding", "")
    schema = base64.b64decode(channel["schema"]) if encoding == "protobuf" else channel["schema"].encode()
    return decode(channel["schemaName"], encoding, schema, channel["encoding"], data)


def _outputs(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.suffix in (".csv", ".tlog", ".toml")}


@pytest.mark.parametrize("bus", ["multi-process", "in-process"])
def test_a_websocket_client_sees_lift_while_it_runs(tmp_path, bus):
    from vehicles.mav.config import DEFAULT_EPOCH_US

    port = _free_tcp_port()
    extra = ("--in-process",) if bus == "in-process" else ()
    run = _start(tmp_path / "view", port, *extra)
    try:
        seen = asyncio.run(_watch(port, run))
    finally:
        out, err = run.communicate(timeout=120)
    assert run.returncode == 0, err
    assert f"ws://localhost:{port}" in out
    assert read_summary(tmp_path / "view")["rtf"] <= 1.05  # paced to real time (lift alone runs at ~5x)
    assert seen["protocol"] in SUBPROTOCOLS and "time" in seen["server"]["capabilities"]
    channels = seen["channels"]
    assert set(seen["messages"]) == set(WANTED), (sorted(seen["messages"]), seen.get("status"), len(seen["times"]))
    assert {"/scene", "/tf", "/pose/quad1", "/bus/state/quad1", "/bus/mission/lift/state",
            "/mavlink/1/out/HEARTBEAT", "/mavlink/1/in/SET_ATTITUDE_TARGET"} <= set(channels)
    assert channels["/scene"]["schemaName"] == "foxglove.SceneUpdate"
    assert channels["/pose/quad1"]["schemaName"] == "foxglove.PoseInFrame"
    epoch_ns, end_ns = DEFAULT_EPOCH_US * 1000, DEFAULT_EPOCH_US * 1000 + round(DURATION_S * 1e9)
    for topic in WANTED:
        log_time, value, exit_code = seen["messages"][topic]
        assert exit_code is None, f"{topic}: arrived after the run ended"
        assert epoch_ns <= log_time <= end_ns, topic  # sim time on the tlog's epoch
    _, pose, _ = seen["messages"]["/pose/quad1"]
    assert pose["frame_id"] == "world" and stamp_ns(pose["timestamp"]) == seen["messages"]["/pose/quad1"][0]
    _, scene, _ = seen["messages"]["/scene"]
    (quad,) = [e for e in scene["entities"] if e["id"] == "quad1"]
    assert quad["cubes"] and quad["texts"][0]["text"] == "quad1"
    _, state, _ = seen["messages"]["/bus/mission/lift/state"]
    assert state["mission"] == "lift" and "reference" in state["points"]
    assert all(epoch_ns <= t <= end_ns and code is None for t, code in seen["times"])
    if bus == "in-process":  # the view changes nothing computed: the same files as a run without it
        plain = tmp_path / "plain"
        result = subprocess.run([sys.executable, "-m", "skyground", "run", "lift", "--in-process", "--duration",
                                 f"{DURATION_S:g}", "--no-progress", "--out", str(plain)], cwd=REPO,
                                env={**os.environ, "PYTHONPATH": str(REPO)}, capture_output=True, text=True,
                                timeout=120)
        assert result.returncode == 0, result.stderr
        assert _outputs(tmp_path / "view") == _outputs(plain) and len(_outputs(plain)) == 4  # scenario.toml too
    assert not (tmp_path / "view" / "run.mcap").exists()

def test_view_refuses_a_port_in_use(tmp_path):
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        result = subprocess.run([sys.executable, "-m", "skyground", "run", "lift", "--view", str(port), "--in-process",
                                 "--duration", "0.1", "--out", str(tmp_path / "run")], cwd=REPO,
                                env={**os.environ, "PYTHONPATH": str(REPO)}, capture_output=True, text=True,
                                timeout=60)
    assert result.returncode == 2
    assert f"--view {port}: cannot listen on 127.0.0.1:{port}" in result.stderr
    assert not (tmp_path / "run").exists()


def test_a_simulation_stepped_from_python_is_served_and_recorded(tmp_path):
    """skyground.open(..., record="mcap", view=PORT): each step goes to Foxglove as it is computed."""
    from mcap.reader import make_reader
    from websockets.sync.client import connect

    import skyground
    from bridge.scenario import ScenarioError

    port = _free_tcp_port()
    with skyground.open("lift", out=tmp_path / "api", overrides={"duration_s": 1.0}, record="mcap", view=port) as sim:
        # close_timeout: foxglove-sdk 0.30 was seen not to answer a close handshake while it serves
        with connect(f"ws://127.0.0.1:{port}", subprotocols=SUBPROTOCOLS, open_timeout=10, close_timeout=0.5) as ws:
            assert json.loads(ws.recv(timeout=10))["op"] == "serverInfo"
            sim.step(20)
            topics = set()
            while "/pose/quad1" not in topics:
                raw = ws.recv(timeout=10)
                if isinstance(raw, str) and (message := json.loads(raw))["op"] == "advertise":
                    topics |= {c["topic"] for c in message["channels"]}
        with pytest.raises(ScenarioError, match=f"live view: cannot listen on 127.0.0.1:{port}"):
            skyground.open("lift", out=tmp_path / "taken", view=port)
        steps = sim.steps
    with open(tmp_path / "api" / "run.mcap", "rb") as stream:
        poses = [m for _, channel, m in make_reader(stream).iter_messages() if channel.topic == "/pose/quad1"]
    assert steps == 20 and len(poses) == steps
