"""The summary of an optical tracking run (Sec. 4.2.5): t_s, the bit rates after it, the
filter errors and the pointing error, from the rows the mission recorded.

``optical`` rows are :class:`mission.datamule.records.OpticalStepRecord` rows (sim time, time
after the receiver's start, distance, phi, psi, down/up bit rate, in-cone, link); ``errors`` rows
are (time after the receiver's start, x error, y error, heading error) of the particle filter's
estimate. Every ``*_s`` instant of the summary is sim time; ``*_after_start_s`` counts from
the receiver's start (``start.started_s`` of a sweep, 0 with ``start = "here"``), as Sec. 4.2.5's
t_s does, and ``settle_s`` counts from it too.
"""

from __future__ import annotations

import math

import numpy as np

from bridge.records import column_names
from channel.cone import ConnectivityCone
from mission.datamule import metrics
from mission.datamule.particle_filter import ParticleFilter
from mission.datamule.records import OpticalStepRecord
from mission.datamule.tracking_params import Params

OPTICAL_COLUMNS = column_names(OpticalStepRecord)


def summarise(p: Params, cone: ConnectivityCone, optical: list[tuple], errors: list[tuple],
              pf: ParticleFilter | None, extra: dict) -> dict:
    """The summary entry; ``extra`` (sim times of offboard, of the first estimate in the cone
    and of the receiver's start ``start_s``, the sweep's start, refused commands) is merged in
    where the keys belong."""
    o = np.array(optical, float).reshape(-1, len(OPTICAL_COLUMNS))

    def column(name: str) -> np.ndarray:
        return o[:, OPTICAL_COLUMNS.index(name)]

    t, inside = column("t_s"), column("in_cone").astype(bool)
    t_s = metrics.time_in_cone_for_good(t, inside)
    start_s = extra["start_s"]
    t_s_after = None if t_s is None or start_s is None else round(t_s - start_s, 6)
    first_est = extra["first_in_estimated_cone_s"]
    after = t >= t_s if t_s is not None else np.zeros(t.size, bool)
    e = np.array(errors, float).reshape(-1, 4)
    settled = e[e[:, 0] >= p.settle_s]
    phi, psi = column("phi_rad"), column("psi_rad")
    return {
        "tx": p.tx, "rx": p.rx,
        "cone": {"slant_height_m": round(cone.slant_height_m, 4),
                 "radius_m": round(cone.radius_m, 4), "height_m": round(cone.height_m, 4)},
        "offboard_since_s": extra["offboard_since_s"],
        "start": extra["start"],
        "t_s": t_s,
        "t_s_after_start_s": t_s_after,
        "stays_in_cone": t_s is not None,
        "first_in_estimated_cone_s": first_est,
        "first_in_estimated_cone_after_start_s": (None if first_est is None or start_s is None
                                                  else round(first_est - start_s, 6)),
        "downlink": metrics.rate_stats(t, column("down_bps"), t_s),
        "uplink": metrics.rate_stats(t, column("up_bps"), t_s),
        "downlink_link_after_t_s": bool(np.all(column("down_link")[after])) if t_s is not None else False,
        "filter_error": {"x_m": metrics.error_stats(e[:, 1]), "y_m": metrics.error_stats(e[:, 2]),
                         "theta_rad": metrics.error_stats(e[:, 3])},
        "filter_error_settled": {"from_after_start_s": p.settle_s, "x_m": metrics.error_stats(settled[:, 1]),
                                 "y_m": metrics.error_stats(settled[:, 2]),
                                 "theta_rad": metrics.error_stats(settled[:, 3])},
        "filter_error_after_t_s": None if t_s_after is None else {
            k: metrics.error_stats(e[e[:, 0] >= t_s_after - 1e-9, i])
            for i, k in ((1, "x_m"), (2, "y_m"), (3, "theta_rad"))},
        "filter_resamplings": 0 if pf is None else pf.resampled,
        "filter_updates": 0 if pf is None else pf.updates,
        "pointing_error_after_t_s_deg": (
            {"max": round(math.degrees(float(phi[after].max())), 4),
             "mean": round(math.degrees(float(phi[after].mean())), 4)} if after.any() else None),
        "incidence_after_t_s_deg": (
            {"max": round(math.degrees(float(psi[after].max())), 4)} if after.any() else None),
        "use_true_receiver": p.use_true_receiver,
        "refused_commands": extra["refused_commands"],
    }
