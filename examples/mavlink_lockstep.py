"""A MAVLink script of your own, driven in lockstep: arm, take off, switch to Hold, land.

Run ``python mavlink_lockstep.py`` beside ``mavlink_lockstep.toml`` (one quadrotor, no
mission). The script is the vehicle's only commander: it talks to it through the API's
MAVLink client, ``sim.mavlink("quad1")`` (pymavlink frames, commands tracked to their
COMMAND_ACK and resent in *simulated* time), and reads the raw pymavlink messages the
vehicle sent at the last step with ``sim.latest("mav/1/out")``. Nothing waits on the wall
clock, so the same script prints the same lines on every run.
"""

import argparse
from collections import Counter
from pathlib import Path

from pymavlink.dialects.v20 import common as mavlink

import skyground
from vehicles.mav.px4_modes import FlightMode  # PX4's modes, as the client takes them

HERE = Path(__file__).resolve().parent
TAKEOFF_M = 1.5


class Watch:
    """What the vehicle sent, as pymavlink messages: a count by type and the last HEARTBEAT."""

    def __init__(self) -> None:
        self.counts: Counter[str] = Counter()
        self.heartbeat = None

    def take(self, messages) -> None:
        for message in messages:
            self.counts[message.get_type()] += 1
            if message.get_type() == "HEARTBEAT":
                self.heartbeat = message

    @property
    def state(self) -> str:
        """MAV_STATE of the last HEARTBEAT, by its pymavlink enum name."""
        if self.heartbeat is None:
            return "?"
        return mavlink.enums["MAV_STATE"][self.heartbeat.system_status].name.removeprefix("MAV_STATE_")


def step_until(sim, watch: Watch, done, timeout_s: float, what: str) -> None:
    """Step ``sim`` until ``done()`` holds, watching every step's frames; fail after
    ``timeout_s`` of simulated time."""
    deadline_s = sim.t_s + timeout_s
    while not done():
        if sim.t_s >= deadline_s or sim.step() == 0:
            raise SystemExit(f"{what}: not done after {timeout_s:g} s (at {sim.t_s:g} s)")
        watch.take(sim.latest("mav/1/out", []))


def report(sim, quad, watch: Watch, event: str) -> None:
    """One line: sim time, the vehicle's own telemetry (ENU z) and state."""
    z_m = quad.local_position.position_m[2]
    mode = quad.mode.name if quad.mode else "?"
    print(f"t = {sim.t_s:5.2f} s  {event:<24} z = {z_m:6.3f} m  armed {quad.armed!s:<5}  "
          f"mode {mode:<12} MAV_STATE {watch.state}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="runs/mavlink-lockstep", help="run folder (new or empty)")
    args = parser.parse_args()
    with skyground.open(HERE / "mavlink_lockstep.toml", seed=1, out=args.out) as sim:
        quad, watch = sim.mavlink("quad1"), Watch()
        step_until(sim, watch, lambda: quad.local_position is not None and watch.heartbeat, 2.0, "telemetry")
        report(sim, quad, watch, "first telemetry")

        arm = quad.arm()
        step_until(sim, watch, lambda: quad.result(arm).done, 3.0, "arm")
        print(f"arm: {quad.result(arm).status.name} after {quad.result(arm).tries} send(s)")
        takeoff = quad.takeoff(TAKEOFF_M)
        step_until(sim, watch, lambda: quad.result(takeoff).done, 3.0, "takeoff command")
        report(sim, quad, watch, f"takeoff {quad.result(takeoff).status.name}")
        step_until(sim, watch, lambda: quad.local_position.position_m[2] > TAKEOFF_M - 0.05, 15.0, "climb")
        report(sim, quad, watch, f"within 5 cm of {TAKEOFF_M} m")

        hold = quad.set_mode(FlightMode.AUTO_LOITER)  # PX4's Hold
        step_until(sim, watch, lambda: quad.result(hold).done, 3.0, "hold")
        print(f"set_mode AUTO_LOITER: {quad.result(hold).status.name}")
        sim.run_until(sim.t_s + 2.0)
        report(sim, quad, watch, "held 2 s")
        land = quad.land()
        step_until(sim, watch, lambda: quad.result(land).done, 3.0, "land command")
        step_until(sim, watch, lambda: not quad.armed, 20.0, "landing")
        report(sim, quad, watch, "landed, disarmed")
    print("messages from quad1:", ", ".join(f"{kind} {n}" for kind, n in sorted(watch.counts.items())))
    summary = sim.summary()
    print(f"{summary['steps']} steps; outputs in {sim.out_dir}")


if __name__ == "__main__":
    main()
