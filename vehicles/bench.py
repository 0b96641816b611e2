"""``skyground bench vehicles``: sim-seconds per wall-second of N quadrotors on the bus.

For each count N, one quadrotor participant process flies ``count = N`` vehicles (1 kHz
physics, PX4-like MAVLink endpoints, tlogs and CSV time series, as in any run), all armed
and climbing under one bus mission that arms them and streams attitude setpoints, through
a real multi-process lockstep run at full speed. Beside it, in the same invocation, the
baseline: the same participant class (same physics batch, same endpoints, same frames
in) stepped in this process with no bus, so the ratio is what the bus costs. The physics
alone (``physics_ms_per_step``; ``python -m vehicles.bench physics`` prints it with and
without a load) shows what is left for MAVLink and the participant.

Target (issue 3): 50 quadrotors at >= 1x real time on a 2-core machine.
"""

from __future__ import annotations

import json
import logging
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bridge.launcher import LaunchOptions, launch
from bridge.local_bus import LocalBus
from bridge.params import param
from bridge.participant import ParticipantContext, StepInfo
from bridge.scenario import ParticipantSpec, Scenario
from vehicles import load as load_model
from vehicles import quadrotor
from vehicles.mav.client import VehicleClient
from vehicles.mav.px4_modes import FlightMode
from vehicles.params import load_load_params, load_quadrotor_params

log = logging.getLogger(__name__)
STEP_US = 10_000


def _specs(n: int) -> tuple[ParticipantSpec, ...]:
    quads = ParticipantSpec("quad", "vehicles.quadrotor_participant",
                            {"system_id": 1, "count": n, "position": [0.0, 0.0, 0.0]})
    pilot = ParticipantSpec("pilot", "vehicles.bench", {"vehicles": n})
    return quads, pilot


def measure_bus(n: int, sim_s: float) -> dict:
    """Run the N-vehicle scenario through the launcher; sim-s per loop wall-s."""
    scenario = Scenario(name="bench-vehicles", source="<bench>", seed=0, step_s=STEP_US * 1e-6,
                        duration_s=sim_s, participants=_specs(n))
    with tempfile.TemporaryDirectory() as tmp:
        outcome = launch(scenario, LaunchOptions(out_dir=Path(tmp)))
    if outcome.error or outcome.result is None:
        raise RuntimeError(f"vehicles benchmark run failed: {outcome.error}")
    summary = outcome.summary
    vehicles = summary["participants"]["quad"]["vehicles"]
    flying = sum(v["max_altitude_m"] > 0.5 for v in vehicles.values())
    cpu = summary["cpu"]["quad"]
    return {"sim_s_per_wall_s": summary["sim_time_s"] / outcome.result.loop_wall_s,
            "flying": flying,
            # the vehicle process (summary.json cpu): its own step thread, the whole process, its peak
            "cpu_s_per_sim_s": (cpu["step_us"] + cpu["deferred_us"]) * 1e-6 * cpu["steps"] / summary["sim_time_s"],
            "process_cpu_s_per_sim_s": cpu["process_cpu_s"] / summary["sim_time_s"],
            "max_rss_mb": cpu["max_rss_mb"]}


def measure_inprocess(n: int, sim_s: float) -> float:
    """The same two participants on the in-process bus (bridge.local_bus): sim-s per loop wall-s."""
    scenario = Scenario(name="bench-vehicles", source="<bench>", seed=0, step_s=STEP_US * 1e-6,
                        duration_s=sim_s, participants=_specs(n))
    with tempfile.TemporaryDirectory() as tmp:
        outcome = LocalBus(scenario, Path(tmp)).run()
    if outcome.error:
        raise RuntimeError(f"vehicles benchmark in-process run failed: {outcome.error}")
    return float(outcome.summary["rtf"])


def run_bench(counts: tuple[int, ...] = (1, 10, 50, 200), sim_s: float = 10.0) -> dict:
    """Sim-seconds per wall-second on the bus and in-process, for each vehicle count.

    Returns
    -------
    dict
        ``{"sim_s": ..., "physics_rate_hz": 1000, "counts": {"N": {"bus_rtf": ...,
        "inprocess_rtf": ..., "ratio": bus/inprocess, "flying": vehicles above 0.5 m,
        "vehicle_cpu_s_per_sim_s", "vehicle_process_cpu_s_per_sim_s",
        "vehicle_process_max_rss_mb": the vehicle process on the bus}}}``.
    """
    report: dict = {"sim_s": sim_s, "step_s": STEP_US * 1e-6, "physics_rate_hz": 1000,
                    "counts": {}}
    for n in counts:
        base = measure_inprocess(n, sim_s)
        bus = measure_bus(n, sim_s)
        report["counts"][str(n)] = {
            "physics_ms_per_step": round(physics_step_cost_s(n, with_load=False) * 1e3, 3),
            "bus_rtf": round(bus["sim_s_per_wall_s"], 3),
            "inprocess_rtf": round(base, 3),
            "ratio": round(bus["sim_s_per_wall_s"] / base, 3),
            "flying": bus["flying"],
            "vehicle_cpu_s_per_sim_s": round(bus["cpu_s_per_sim_s"], 3),
            "vehicle_process_cpu_s_per_sim_s": round(bus["process_cpu_s_per_sim_s"], 3),
            "vehicle_process_max_rss_mb": bus["max_rss_mb"],
        }
        log.info("%d vehicles: bus %.2fx, in-process %.2fx", n, bus["sim_s_per_wall_s"], base)
    return report


# --- physics alone, without participant, MAVLink or bus ---
def _batch(n: int, with_load: bool):
    params, load_params = load_quadrotor_params(), load_load_params()
    pos = np.zeros((n, 3))
    pos[:, 0] = np.arange(n)
    pos[:, 2] = 3.0
    total = params.mass_kg + (load_params.mass_kg if with_load else 0.0)
    load = None
    if with_load:
        load = load_model.initial_load_state(load_params, pos, pos - [0.0, 0.0, load_params.cable_length_m])
    state = quadrotor.initial_state(params, pos, rotor_thrust_n=total * params.gravity_m_s2 / 4, load=load)
    cmd = quadrotor.AttitudeCommand(np.full(n, 0.05), np.full(n, -0.03), np.full(n, 0.1),
                                    np.full(n, total * params.gravity_m_s2))
    return params, load_params, state, cmd


def physics_step_cost_s(n: int, with_load: bool, steps: int = 100, repeats: int = 5, dt_s: float = 0.01) -> float:
    """Physics alone: best-of-``repeats`` mean wall time of one 0.01 s bus step (10 substeps), s."""
    params, load_params, state, cmd = _batch(n, with_load)
    best = np.inf
    for _ in range(repeats):
        s = state
        t0 = time.perf_counter()
        for _ in range(steps):
            s = quadrotor.step(params, s, cmd, dt_s, None, load_params)
        best = min(best, (time.perf_counter() - t0) / steps)
    return best


# --- the benchmark's pilot: a bus participant arming every vehicle and climbing slowly ---
@dataclass(frozen=True)
class Params:
    """Parameters of the benchmark's pilot."""

    vehicles: int = param(1, ge=1, le=254, doc="how many vehicles to fly: MAVLink system ids 1..N")


class _Pilot:
    """Arms vehicles 1..N at 0.1 s, streams level setpoints, OFFBOARD at 0.2 s."""

    def __init__(self, context: ParticipantContext) -> None:
        self.context = context
        # the pilot is MAVLink's ground-station id 255, apart from every vehicle's 1..N
        self.clients = [VehicleClient(s, system_id=255) for s in range(1, context.params.vehicles + 1)]
        self.publishes = tuple(mav.in_key for mav in self.clients)
        self.subscribes = {mav.out_key: None for mav in self.clients}

    def step(self, info: StepInfo, inbox) -> None:
        for mav in self.clients:
            mav.receive(inbox.payload(mav.out_key), info.t_us)
            mav.attitude_setpoint(info.t_us, 0.0, 0.0, yaw_rate=0.0, thrust=0.38)
            if info.t_us == 100_000:
                mav.arm()
            elif info.t_us == 200_000:
                mav.set_mode(FlightMode.OFFBOARD)
            self.context.publish(mav.in_key, mav.take_frames())

    def finish(self, info: StepInfo, inbox) -> dict:
        offboard = sum(all(r.accepted for r in mav.results()) for mav in self.clients)
        return {"vehicles": len(self.clients), "armed_and_offboard": offboard}


def create(context: ParticipantContext) -> _Pilot:
    return _Pilot(context)


def main(argv: list[str]) -> int:
    """``python -m vehicles.bench`` (the CLI report) or ``python -m vehicles.bench physics``."""
    if argv[:1] == ["physics"]:
        print("vehicles  load   ms/step  real-time factor (0.01 s step)")
        for with_load in (False, True):
            for n in (1, 10, 50):
                cost = physics_step_cost_s(n, with_load)
                print(f"{n:8d}  {'yes' if with_load else 'no ':5s} {cost * 1e3:8.3f}  {0.01 / cost:8.1f}")
        return 0
    print(json.dumps(run_bench(), indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
