"""Thrust error: a per-vehicle thrust-map gain drawn once, and battery sag over the flight.

The FCU maps a thrust command to rotor speed through an identified thrust map; a real
vehicle's map is off by a few percent (propeller wear, identification error, air density)
and, at a fixed command, thrust falls as the battery voltage drops (rotor speed ~ voltage,
thrust ~ speed^2). The applied thrust is ``command * gain(t)``:

    gain(t) = g_0 (1 - s min(t / T_flight, 1)),     g_0 ~ N(1, sigma_g^2),

s the fractional thrust lost over a whole flight T_flight (linear: a LiPo's voltage is
nearly linear in the middle of its discharge, where flights are flown). Values and sources:
docs/vehicles.md, "Realism models".
"""

from __future__ import annotations

import dataclasses

import numpy as np

from bridge.params import param


@dataclasses.dataclass(frozen=True)
class ThrustErrorParams:
    """Thrust-map gain error and battery sag (default: unity gain, no sag).

    Attributes
    ----------
    gain_sigma : float
        sigma_g, 1-sigma relative error of the thrust map, dimensionless.
    max_gain_error : float
        Truncation of |g_0 - 1| (a draw beyond it is clipped), dimensionless.
    sag_fraction : float
        s, relative thrust lost at a fixed command over a whole flight.
    flight_time_s : float
        T_flight, s, the battery's flight time; the sag stops growing after it.
    """

    gain_sigma: float = param(0.0, ge=0, lt=0.5, doc="thrust-map gain error, 1 sigma")
    max_gain_error: float = param(0.1, gt=0, lt=1, doc="clip of |gain - 1|")
    sag_fraction: float = param(0.0, ge=0, lt=1, doc="thrust lost over a whole flight")
    flight_time_s: float = param(1200.0, unit="s", gt=0, doc="battery flight time")

    @property
    def enabled(self) -> bool:
        return self.gain_sigma > 0 or self.sag_fraction > 0


def draw_gains(params: ThrustErrorParams, count: int, rng: np.random.Generator) -> np.ndarray:
    """g_0 of ``count`` vehicles, shape (N,); exactly ones (and no draws) with no gain error."""
    if params.gain_sigma == 0:
        return np.ones(count)
    error = np.clip(params.gain_sigma * rng.standard_normal(count),
                    -params.max_gain_error, params.max_gain_error)
    return 1.0 + error


def gain(params: ThrustErrorParams, gains: np.ndarray, time_s: float) -> np.ndarray:
    """gain(t) of every vehicle, shape (N,), at ``time_s`` seconds of flight (>= 0)."""
    if params.sag_fraction == 0:
        return gains
    fraction = min(max(time_s, 0.0) / params.flight_time_s, 1.0)
    return gains * (1.0 - params.sag_fraction * fraction)


def apply(params: ThrustErrorParams, gains: np.ndarray, time_s: float, thrust_n: np.ndarray
          ) -> np.ndarray:
    """Applied thrust, N, shape (N,) or (N, R) (per rotor), for commanded ``thrust_n``.

    Returns ``thrust_n`` itself when the model is off.
    """
    if not params.enabled:
        return thrust_n
    g = gain(params, gains, time_s)
    return thrust_n * (g if np.ndim(thrust_n) == 1 else g[:, None])
