"""The figures of a relays run (Sec. 3.1.3, 3.2.5) from the recorded exact states.

:class:`Record` collects, per step, the sensors' and relays' positions and the channel's
connectivity index c (3.24), and the sensor reports delivered to the base station;
:func:`summarize` turns it into the ``summary.json`` entry:

* ``targets``: first time each target region is sensed (any sensor within d_osens of its
  centre), sim time and after the mission's start;
* clearances between sensor platforms (circle of ``footprint_radius_m``) and from a
  platform to an obstacle polygon; a collision is a step with a clearance <= 0;
* relay-sensor distances in x-y (Definition 3.3) and in 3-D; Def. 3.3 connectivity
  (every sensor within delta_r of a relay) as a fraction of the mission time;
* c from ``net/graph``: time average, minimum, fraction of steps with c = 1;
* bytes delivered from each sensor to the base station.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from bridge.schemas.net import PayloadRx
from mission.relays.obstacles import World


class Record:
    """Per-step positions and c of one run (exact states), and deliveries to the base."""

    def __init__(self, sensors: Sequence[str], relays: Sequence[str]) -> None:
        self.sensors, self.relays = tuple(sensors), tuple(relays)
        self.start_us: int | None = None
        self.t_us: list[int] = []
        self._sensors: list[NDArray[np.float64]] = []
        self._relays: list[NDArray[np.float64]] = []
        self._c: list[float] = []
        self.bytes_from: dict[str, int] = {s: 0 for s in self.sensors}
        self.latencies_us: list[int] = []

    def add(self, t_us: int, sensors: NDArray[np.float64], relays: NDArray[np.float64], c: float | None) -> None:
        self.t_us.append(int(t_us))
        self._sensors.append(np.array(sensors, float))
        self._relays.append(np.array(relays, float))
        self._c.append(math.nan if c is None else float(c))

    def delivered(self, rx: PayloadRx) -> None:
        if rx.src in self.bytes_from:
            self.bytes_from[rx.src] += int(rx.size_bytes)
            self.latencies_us.append(int(rx.delivered_t_us - rx.sent_t_us))

    @property
    def t_s(self) -> NDArray[np.float64]:
        return np.asarray(self.t_us, float) / 1e6

    @property
    def sensor_positions(self) -> NDArray[np.float64]:
        """m, ENU, shape (T, N, 3)."""
        return np.asarray(self._sensors).reshape(len(self.t_us), len(self.sensors), 3)

    @property
    def relay_positions(self) -> NDArray[np.float64]:
        """m, ENU, shape (T, M, 3)."""
        return np.asarray(self._relays).reshape(len(self.t_us), len(self.relays), 3)

    @property
    def c(self) -> NDArray[np.float64]:
        return np.asarray(self._c, float)

    @property
    def mission(self) -> NDArray[np.bool_]:
        """Steps from mission time 0 on."""
        start = math.inf if self.start_us is None else self.start_us
        return np.asarray(self.t_us) >= start


def relay_sensor_distances(record: Record, planar: bool = True) -> NDArray[np.float64]:
    """Distance of each relay to each sensor, m, shape (T, M, N); x-y (Def. 3.3) or 3-D."""
    axes = slice(0, 2) if planar else slice(0, 3)
    delta = record.relay_positions[:, :, None, axes] - record.sensor_positions[:, None, :, axes]
    return np.linalg.norm(delta, axis=-1)


def sensor_clearances(record: Record, world: World, footprint_radius_m: float
                      ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Per step: the smallest sensor-sensor and sensor-obstacle clearance, m, shapes (T,)."""
    p = record.sensor_positions[:, :, :2]
    n = p.shape[1]
    pair = np.full(len(p), math.inf)
    if n > 1:
        d = np.linalg.norm(p[:, :, None] - p[:, None, :], axis=-1) + np.where(np.eye(n, dtype=bool), math.inf, 0)
        pair = d.min(axis=(1, 2)) - 2.0 * footprint_radius_m
    obstacle = np.full(len(p), math.inf)
    for o in world.obstacles:
        signed = o.signed_distances(p.reshape(-1, 2)).reshape(p.shape[:2])
        obstacle = np.minimum(obstacle, signed.min(axis=1) - footprint_radius_m)
    return pair, obstacle


def _events(flags: NDArray[np.bool_]) -> int:
    """Number of runs of True (contacts) in a step sequence."""
    f = np.asarray(flags, bool)
    return int(np.count_nonzero(f[1:] & ~f[:-1]) + (1 if f.size and f[0] else 0))


def _r(x: float, nd: int = 4) -> float | None:
    return None if x is None or not math.isfinite(x) else round(float(x), nd)


def summarize(record: Record, world: World, delta_r: float, d_osens: float, footprint_radius_m: float) -> dict:
    """The ``summary.json`` entry of a relays run (module docstring)."""
    out: dict = {"world": world.name, "mission_start_s": None if record.start_us is None else record.start_us / 1e6}
    if not record.t_us:
        return {**out, "steps": 0}
    t, start = record.t_s, (record.start_us or 0) / 1e6
    mission = record.mission
    targets = {}
    for target in world.targets:
        d = np.linalg.norm(record.sensor_positions[:, :, :2] - target.centre, axis=-1)
        hit = np.flatnonzero((d < d_osens).any(axis=1) & mission)
        first = None if hit.size == 0 else int(hit[0])
        targets[target.name] = {
            "first_sensed_s": None if first is None else _r(t[first], 3),
            "first_sensed_after_start_s": None if first is None else _r(t[first] - start, 3),
            "by": None if first is None else record.sensors[int(np.argmin(d[first]))],
            "closest_m": _r(float(d[mission].min()) if mission.any() else math.nan),
        }
    out["targets"] = targets
    out["all_targets_sensed"] = all(v["first_sensed_s"] is not None for v in targets.values())
    pair, obstacle = sensor_clearances(record, world, footprint_radius_m)
    out["min_sensor_sensor_clearance_m"] = _r(pair.min())
    out["min_sensor_obstacle_clearance_m"] = _r(obstacle.min())
    out["collisions"] = {"sensor_sensor": _events(pair <= 0.0), "sensor_obstacle": _events(obstacle <= 0.0)}
    planar, spatial = relay_sensor_distances(record, True), relay_sensor_distances(record, False)
    nearest = planar.min(axis=1)  # each sensor's nearest relay, (T, N)
    if mission.any():
        out["max_relay_sensor_distance_m"] = _r(planar[mission].max())
        out["max_relay_sensor_distance_per_sensor_m"] = {
            s: _r(planar[mission][:, :, i].max()) for i, s in enumerate(record.sensors)}
        out["max_relay_sensor_distance_3d_m"] = _r(spatial[mission].max())
        out["relay_sensor_below_delta_r"] = bool(planar[mission].max() < delta_r)
        covered = (nearest[mission] < delta_r).all(axis=1)
        out["def_3_3_connected_fraction"] = _r(covered.mean())
        c = record.c[mission]
        c = c[np.isfinite(c)]
        if c.size:
            out["connectivity_index"] = {"mean": _r(c.mean()), "min": _r(c.min()),
                                         "connected_fraction": _r(np.mean(c >= 1.0 - 1e-9))}
        relay_z = record.relay_positions[mission][:, :, 2]
        out["relay_height_m"] = {"min": _r(relay_z.min()), "max": _r(relay_z.max())}
        out["mission_duration_s"] = _r(t[mission][-1] - start, 3)
    out["max_relay_sensor_distance_whole_run_m"] = _r(planar.max())
    inside = [world.inside_workspace(q) for q in record.sensor_positions.reshape(-1, 3)]
    out["sensors_stayed_in_workspace"] = bool(all(inside))
    out["bytes_delivered_to_base"] = dict(record.bytes_from)
    out["bytes_delivered_to_base_total"] = int(sum(record.bytes_from.values()))
    if record.latencies_us:
        out["delivery_latency_mean_s"] = _r(np.mean(record.latencies_us) / 1e6)
    return out
