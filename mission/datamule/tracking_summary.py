"""The summary of an optical tracking run (Sec. 4.2.5): t_s, the bit rates after it, the
filter errors and the pointing error, from the rows the mission recorded.

``optical`` rows are :class:`mission.datamule.records.OpticalStepRecord` rows (time from
the experiment's start, distance, phi, psi, down/up bit rate, in-cone, link); ``errors`` rows are (time,
x error, y error, heading error) of the particle filter's estimate.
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
    """The summary entry; ``extra`` (times of offboard and of the start, refused commands)
    is merged in where the keys belong."""
    o = np.array(optical, float).reshape(-1, len(OPTICAL_COLUMNS))
    t, inside = o[:, OPTICAL_COLUMNS.index("t_s")], o[:, OPTICAL_COLUMNS.index("in_cone")].astype(bool)
    t_s = metrics.time_in_cone_for_good(t, inside)
    after = t >= t_s if t_s is not None else np.zeros(t.size, bool)
    e = np.array(errors, float).reshape(-1, 4)
    settled = e[e[:, 0] >= p.settle_s]
    return {
        "tx": p.tx, "rx": p.rx,
        "cone": {"slant_height_m": round(cone.slant_height_m, 4),
                 "radius_m": round(cone.radius_m, 4), "height_m": round(cone.height_m, 4)},
        "offboard_since_s": extra["offboard_since_s"],
        "start": extra["start"],
        "t_s": t_s,
        "stays_in_cone": t_s is not None,
        "first_in_estimated_cone_s": extra["first_in_estimated_cone_s"],
        "downlink": metrics.rate_stats(t, o[:, 4], t_s),
        "uplink": metrics.rate_stats(t, o[:, 5], t_s),
        "downlink_link_after_t_s": bool(np.all(o[after, 7])) if t_s is not None else False,
        "filter_error": {"x_m": metrics.error_stats(e[:, 1]), "y_m": metrics.error_stats(e[:, 2]),
                         "theta_rad": metrics.error_stats(e[:, 3])},
        "filter_error_settled": {"from_s": p.settle_s, "x_m": metrics.error_stats(settled[:, 1]),
                                 "y_m": metrics.error_stats(settled[:, 2]),
                                 "theta_rad": metrics.error_stats(settled[:, 3])},
        "filter_error_after_t_s": None if t_s is None else {
            k: metrics.error_stats(e[e[:, 0] >= t_s, i]) for i, k in ((1, "x_m"), (2, "y_m"), (3, "theta_rad"))},
        "filter_resamplings": 0 if pf is None else pf.resampled,
        "filter_updates": 0 if pf is None else pf.updates,
        "pointing_error_after_t_s_deg": (
            {"max": round(math.degrees(float(o[after, 2].max())), 4),
             "mean": round(math.degrees(float(o[after, 2].mean())), 4)} if after.any() else None),
        "incidence_after_t_s_deg": (
            {"max": round(math.degrees(float(o[after, 3].max())), 4)} if after.any() else None),
        "use_true_receiver": p.use_true_receiver,
        "refused_commands": extra["refused_commands"],
    }
