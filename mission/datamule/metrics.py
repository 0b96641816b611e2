"""Summary figures of the tracking mission, Sec. 4.2.5: t_s, bit-rate statistics, errors."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike


def time_in_cone_for_good(t_s: ArrayLike, inside: ArrayLike) -> float | None:
    """t_s of Sec. 4.2.5: the first time from which Tx is in the cone until the end, s.

    None when the last sample is outside (the transmitter never stays).
    """
    t, flags = np.asarray(t_s, float), np.asarray(inside, bool)
    if flags.size == 0 or not flags[-1]:
        return None
    outside = np.flatnonzero(~flags)
    return float(t[0] if outside.size == 0 else t[outside[-1] + 1])


def rate_stats(t_s: ArrayLike, rate_bps: ArrayLike, since_s: float | None) -> dict:
    """Min, mean and std (population, as the dissertation's) of the bit rate from ``since_s``, Mbit/s."""
    t, rate = np.asarray(t_s, float), np.asarray(rate_bps, float)
    if since_s is None:
        return {"min_mbps": None, "mean_mbps": None, "std_mbps": None, "samples": 0}
    sel = rate[t >= since_s] / 1e6
    if sel.size == 0:
        return {"min_mbps": None, "mean_mbps": None, "std_mbps": None, "samples": 0}
    return {"min_mbps": round(float(sel.min()), 4), "mean_mbps": round(float(sel.mean()), 4),
            "std_mbps": round(float(sel.std()), 4), "samples": int(sel.size)}


def error_stats(error: ArrayLike) -> dict:
    """Max |e| and RMS of an error series."""
    e = np.abs(np.asarray(error, float))
    if e.size == 0:
        return {"max": None, "rms": None}
    return {"max": round(float(e.max()), 4), "rms": round(float(math.sqrt(np.mean(e * e))), 4)}
