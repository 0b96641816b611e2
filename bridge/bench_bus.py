"""``skyground bench bus``: the bus step rate beside a raw zenoh tick/ack loop.

The baseline is the least a lockstep bus can do over the same transport: one process puts
a tick, N peer processes each put an ack, the first waits for all N, everyone reading
zenoh's FIFO handler in its own thread (faster than a callback feeding a queue). The bus runs the same
number of no-op participants through the full protocol (join, tick with messages, done,
sorting, failure checks). Both use the same zenoh configuration (peer mode, loopback TCP,
express, blocking congestion control) and alternate within one invocation, so load on the
machine affects both alike; the best of ``repeats`` is kept for each (the ``ratio``), and
the medians are printed beside it.

``--tls`` adds, in the same alternation, the bus of a secure run (TLS with mutual
authentication, the coordinator's session a zenoh router enforcing the access control,
the tick barrier; :mod:`bridge.security`) and, to tell the transport's cost from the
barrier's, the plain bus on the tick barrier.
"""

from __future__ import annotations

import queue
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import zenoh

from bridge.barrier import AUTO, BarrierMode
from bridge.connection import ConnectionOptions, hub_and_spokes, open_session
from bridge.launcher import LaunchOptions, launch
from bridge.scenario import ParticipantSpec, Scenario
from bridge.security.certs import init_certs

RAW_PREFIX = "sgbench"


def raw_peer_main(argv: list[str]) -> int:
    """A raw baseline peer: ack every tick. ``argv`` = [endpoint, prefix, index]."""
    endpoint, prefix, index = argv
    with open_session(ConnectionOptions(connect=(endpoint,))) as session:
        sub = session.declare_subscriber(f"{prefix}/tick")  # zenoh's FIFO, read here
        ack = session.declare_publisher(
            f"{prefix}/ack/{index}", congestion_control=zenoh.CongestionControl.BLOCK, express=True
        )
        token = session.liveliness().declare_token(f"{prefix}/alive/{index}")
        while True:
            tick = sub.recv().payload.to_bytes()
            ack.put(tick)
            if tick == b"stop":
                break
        del token
    return 0


def measure_raw(n: int, steps: int) -> float:
    """Steps per second of the raw tick/ack loop with ``n`` peers."""
    hub, spoke = hub_and_spokes()
    prefix = f"{RAW_PREFIX}/{time.monotonic_ns()}"
    with open_session(hub) as session:
        tick_pub = session.declare_publisher(
            f"{prefix}/tick", congestion_control=zenoh.CongestionControl.BLOCK, express=True
        )
        sub = session.declare_subscriber(f"{prefix}/ack/*")
        acks = _Acks(sub)
        procs = [
            subprocess.Popen(
                [sys.executable, "-m", "bridge.bench_bus", spoke.connect[0], prefix, str(i)]
            )
            for i in range(n)
        ]
        try:
            _wait_ready(session, prefix, n, tick_pub, acks)
            start = time.perf_counter()
            for step in range(steps):
                tick_pub.put(step.to_bytes(8, "little"))
                for _ in range(n):
                    sub.recv()
            elapsed = time.perf_counter() - start
            tick_pub.put(b"stop")
        finally:
            for proc in procs:
                try:
                    proc.wait(5.0)
                except subprocess.TimeoutExpired:
                    proc.kill()
                    proc.wait()
        del sub
    return steps / elapsed


class _Acks:
    """Non-blocking view of the ack FIFO for the start-up handshake."""

    def __init__(self, sub) -> None:
        self._sub = sub

    def get(self, timeout: float) -> None:
        deadline = time.monotonic() + timeout
        while self._sub.try_recv() is None:
            if time.monotonic() > deadline:
                raise queue.Empty
            time.sleep(0.001)

    def drain(self) -> None:
        while self._sub.try_recv() is not None:
            pass


def _wait_ready(session, prefix, n, tick_pub, acks) -> None:
    deadline = time.monotonic() + 30.0
    while time.monotonic() < deadline:
        alive = list(session.liveliness().get(f"{prefix}/alive/*", timeout=1.0))
        if len([r for r in alive if r.ok is not None]) >= n:
            # a warm-up tick that every peer must answer: the links carry data both ways
            tick_pub.put(b"warm")
            got = 0
            try:
                while got < n:
                    acks.get(timeout=2.0)
                    got += 1
                return
            except queue.Empty:
                acks.drain()
        time.sleep(0.05)
    raise RuntimeError("raw benchmark peers did not come up")


def _names(n: int) -> list[str]:
    return [f"noop{i}" for i in range(n)]


def measure_bus(n: int, steps: int, tls: Path | None = None, barrier: str = AUTO) -> float:
    """Steps per second of the skyground bus with ``n`` no-op participants (a secure run
    with the certificates of folder ``tls``)."""
    scenario = Scenario(
        name="bench-bus",
        source="<bench>",
        seed=0,
        step_s=0.01,
        duration_s=steps * 0.01,
        barrier=barrier,
        participants=tuple(ParticipantSpec(name, "bridge.noop") for name in _names(n)),
    )
    with tempfile.TemporaryDirectory() as tmp:
        outcome = launch(scenario, LaunchOptions(out_dir=Path(tmp), tls=tls))
    if outcome.error or outcome.result is None:
        raise RuntimeError(f"bus benchmark run failed: {outcome.error}")
    return outcome.result.steps / outcome.result.loop_wall_s


def run_bench(counts: list[int], steps: int, repeats: int, tls: bool = False) -> dict:
    """Measure both (with ``tls``, all four) at every count; return the report printed by the CLI."""
    report: dict = {"steps": steps, "repeats": repeats, "counts": {}}
    with tempfile.TemporaryDirectory(prefix="skyground-bench-certs-") as certs:
        if tls:
            init_certs(Path(certs) / "certs", _names(max(counts)))
        for n in counts:
            report["counts"][str(n)] = _measure_count(n, steps, repeats, Path(certs) / "certs" if tls else None)
    return report


def _measure_count(n: int, steps: int, repeats: int, tls: Path | None) -> dict:
    bus, raw, secure, tick = [], [], [], []
    for _ in range(repeats):
        raw.append(measure_raw(n, steps))
        bus.append(measure_bus(n, steps))
        if tls is not None:
            secure.append(measure_bus(n, steps, tls))
            tick.append(measure_bus(n, steps, barrier=BarrierMode.TICK.value))
    best_bus, best_raw = max(bus), max(raw)
    median_bus, median_raw = statistics.median(bus), statistics.median(raw)
    row = {
        "bus_steps_per_s": round(best_bus, 1),
        "raw_steps_per_s": round(best_raw, 1),
        "ratio": round(best_bus / best_raw, 3),
        # the typical run beside the best one: on a shared VM the raw loop is bimodal
        "bus_median_steps_per_s": round(median_bus, 1),
        "raw_median_steps_per_s": round(median_raw, 1),
        "median_ratio": round(median_bus / median_raw, 3),
    }
    if secure:
        row.update({
            "tls_steps_per_s": round(max(secure), 1),  # TLS + access control, tick barrier
            "tls_ratio": round(max(secure) / best_bus, 3),  # against the plain bus above
            "plain_tick_steps_per_s": round(max(tick), 1),  # plain TCP, tick barrier
            "tls_tick_ratio": round(max(secure) / max(tick), 3),  # the transport's cost alone
            "tls_median_steps_per_s": round(statistics.median(secure), 1),
            "tls_median_ratio": round(statistics.median(secure) / median_bus, 3),
        })
    return row


if __name__ == "__main__":
    sys.exit(raw_peer_main(sys.argv[1:]))
