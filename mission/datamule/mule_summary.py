"""What the data mule measures of its run, and its ``summary.json`` entry (Sec. 4.3.4, (4.48)).

Every ``*_s`` instant is sim time; ``*_after_search_start_s`` is the same minus
``search_start_s``, the start of the search (t = 0 of Sec. 4.3.4). Proximity indices (4.48): eps_xy = Delta_xy / Delta_xy0 and
eps_z = Delta_z / Delta_z0, Delta_0 at the start of the search, from the mule's mocap and
the sensor's true position. "After convergence" is from the first time the average O
passed tau_OW to the end of the run.
"""

from __future__ import annotations

import math

import numpy as np


def _r(x: float | None, digits: int = 6) -> float | None:
    return None if x is None or not math.isfinite(x) else round(float(x), digits)


class MuleRecord:
    """Running record of the search, hover and upload (module docstring)."""

    def __init__(self) -> None:
        self.t0_us: int | None = None
        self.delta0: tuple[float, float] | None = None
        self.start: np.ndarray | None = None
        self.sensor: np.ndarray | None = None
        self.last_eps = (math.nan, math.nan)
        self.last_delta = (math.nan, math.nan)
        self.position: np.ndarray | None = None
        self.t_detected_us: int | None = None
        self.t_threshold_us: int | None = None
        self.after: list[float] = []          # P_OW samples after convergence, dBm
        self.after_o: list[float] = []
        self.hover_steps = 0
        self.max_xy_after = 0.0
        self.z_after: list[float] = []
        self.min_height = math.inf
        self.o_max = -math.inf
        self.on_ground_us: int | None = None
        self.requests: list[tuple[int, int]] = []
        self.first_chunk_us: int | None = None
        self.complete_us: int | None = None
        self.bytes_delivered = 0

    def sample(self, t_us: int, t0_us: int, position: np.ndarray, sensor: np.ndarray, strength_dbm: float,
               o_dbm: float | None, hovering: bool) -> None:
        d_xy = float(math.hypot(*(position[:2] - sensor[:2])))
        d_z = abs(float(position[2] - sensor[2]))
        if self.delta0 is None:
            self.t0_us, self.delta0 = t0_us, (d_xy, d_z)
            self.start, self.sensor = position.copy(), sensor.copy()
        self.last_delta = (d_xy, d_z)
        self.last_eps = (d_xy / self.delta0[0], d_z / self.delta0[1])
        self.position = position.copy()
        self.min_height = min(self.min_height, float(position[2]))
        if o_dbm is not None:
            self.o_max = max(self.o_max, o_dbm)
        if self.on_ground_us is None and position[2] < 0.05:
            self.on_ground_us = t_us
        if self.t_detected_us is None and math.isfinite(strength_dbm):
            self.t_detected_us = t_us
        if self.t_threshold_us is None and hovering:
            self.t_threshold_us = t_us
        if self.t_threshold_us is not None:
            self.after.append(strength_dbm)
            self.after_o.append(o_dbm if o_dbm is not None else math.nan)
            self.hover_steps += int(hovering)
            self.max_xy_after = max(self.max_xy_after, d_xy)
            self.z_after.append(float(position[2] - sensor[2]))

    def request(self, t_us: int, first_chunk: int) -> None:
        self.requests.append((t_us, first_chunk))

    def chunk(self, delivered_t_us: int, size: int, complete: bool) -> None:
        if self.first_chunk_us is None:
            self.first_chunk_us = delivered_t_us
        self.bytes_delivered += size
        if complete and self.complete_us is None:
            self.complete_us = delivered_t_us

    def rel_s(self, t_us: int | None) -> float | None:
        """Sim time ``t_us`` after the start of the search, s."""
        return None if t_us is None or self.t0_us is None else round((t_us - self.t0_us) / 1e6, 6)


def _sim_s(t_us: int | None) -> float | None:
    return None if t_us is None else round(t_us / 1e6, 6)


def _failure(rec: MuleRecord, expected: int | None) -> str | None:
    if rec.delta0 is None:
        return "the search never started (no pose of the mule or the sensor)"
    if rec.t_detected_us is None:
        return "optical never detected: the mule never came within the detector's field of view of the sensor"
    if rec.t_threshold_us is None:
        return (f"optical detected at {rec.rel_s(rec.t_detected_us)} s but the average O never exceeded "
                f"tau_OW (max {_r(rec.o_max, 2)} dBm)")
    if rec.complete_us is None:
        return (f"upload incomplete: {rec.bytes_delivered} of {expected if expected else '?'} bytes delivered "
                f"({len(rec.requests)} requests)")
    return None


def summarise(rec: MuleRecord, p, flight, expected_bytes: int | None, chunk_count: int | None) -> dict:
    """The mule's summary entry (module docstring)."""
    after = np.asarray(rec.after, float)
    lit = after[np.isfinite(after)]
    o_after = np.asarray(rec.after_o, float)
    out = {
        "mule": p.mule,
        "sensor": p.sensor,
        "phase": flight.phase.name.lower(),
        "search_start_s": None if flight.search_since_us is None else flight.search_since_us / 1e6,
        "start_m": None if rec.start is None else [round(float(v), 6) for v in rec.start],
        "sensor_m": None if rec.sensor is None else [round(float(v), 6) for v in rec.sensor],
        "final_m": None if rec.position is None else [round(float(v), 6) for v in rec.position],
        "delta_xy0_m": None if rec.delta0 is None else _r(rec.delta0[0]),
        "delta_z0_m": None if rec.delta0 is None else _r(rec.delta0[1]),
        "delta_xy_m": _r(rec.last_delta[0]),
        "delta_z_m": _r(rec.last_delta[1]),
        "eps_xy": _r(rec.last_eps[0]),
        "eps_z": _r(rec.last_eps[1]),
        "t_optical_detected_s": _sim_s(rec.t_detected_us),
        "optical_detected_after_search_start_s": rec.rel_s(rec.t_detected_us),
        "t_threshold_s": _sim_s(rec.t_threshold_us),
        "threshold_after_search_start_s": rec.rel_s(rec.t_threshold_us),
        "max_average_o_dbm": _r(rec.o_max),
        "optical_after_convergence_dbm": {
            "mean": _r(float(lit.mean())) if lit.size else None,
            "min": _r(float(lit.min())) if lit.size else None,
            "max": _r(float(lit.max())) if lit.size else None,
            "mean_of_average_o": _r(float(np.nanmean(o_after))) if o_after.size else None,
            "samples": int(after.size),
            "dark_samples": int(after.size - lit.size),
        },
        "hover": {
            "fraction_after_threshold": _r(rec.hover_steps / after.size, 4) if after.size else None,
            "max_delta_xy_after_threshold_m": _r(rec.max_xy_after) if after.size else None,
            "height_after_threshold_m": ({"min": _r(min(rec.z_after)), "max": _r(max(rec.z_after))}
                                         if rec.z_after else None),
        },
        "min_height_m": _r(rec.min_height),
        "touched_ground_s": _sim_s(rec.on_ground_us),
        "upload": {
            "requests": len(rec.requests),
            "requested_s": _sim_s(rec.requests[0][0]) if rec.requests else None,
            "first_chunk_s": _sim_s(rec.first_chunk_us),
            "completed_s": _sim_s(rec.complete_us),
            "completed_after_search_start_s": rec.rel_s(rec.complete_us),
            "duration_s": (None if rec.complete_us is None or not rec.requests
                           else round((rec.complete_us - rec.requests[0][0]) / 1e6, 6)),
            "bytes_delivered": rec.bytes_delivered,
            "bytes_expected": expected_bytes,
            "chunks_expected": chunk_count,
            "complete": rec.complete_us is not None,
        },
        "hover_thrust_k_m_s2": _r(flight.hte.k),
        "refused_commands": flight.refused,
    }
    out["failure_reason"] = _failure(rec, expected_bytes)
    return out
