"""Aerodynamic drag on the quadrotor and the load, from the air-relative velocity.

    F = -R C_lin R^T v_a - 1/2 rho C_d A |v_a| v_a,       v_a = v - v_wind,

the first term the rotor (blade-flapping / induced) drag of a quadrotor, linear in the
air-relative velocity and expressed in the body frame (Faessler, Franchi and Scaramuzza,
RA-L 2018), the second the parasitic (form) drag of the frame or of the load ball. The
forces are world-frame (ENU) newtons. Values and sources: docs/vehicles.md,
"Realism models".
"""

from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np

from bridge.params import param

SPHERE_DRAG_COEFFICIENT = 0.47  # smooth sphere, 1e3 < Re < 2e5 (Newton regime)


@dataclasses.dataclass(frozen=True)
class DragParams:
    """Drag of one body (default: none).

    Attributes
    ----------
    linear_body_n_s_per_m : tuple of 3 float
        Diagonal of C_lin, body frame (x, y, z), N s/m (rotor drag; zero for the load).
    drag_coefficient : float
        C_d, dimensionless.
    area_m2 : float
        Reference area A, m^2 (frontal area; pi r^2 for a sphere).
    air_density_kg_m3 : float
        rho, kg/m^3.
    """

    linear_body_n_s_per_m: tuple[float, float, float] = param(
        (0.0, 0.0, 0.0), unit="N s/m", ge=0, doc="rotor drag, body x, y, z")
    drag_coefficient: float = param(0.0, ge=0, doc="form-drag coefficient C_d")
    area_m2: float = param(0.0, unit="m^2", ge=0, doc="reference area of C_d")
    air_density_kg_m3: float = param(1.204, unit="kg/m^3", gt=0, doc="air density (20 C, sea level)")

    @functools.cached_property
    def enabled(self) -> bool:
        return self.has_linear or self.form_factor > 0

    @functools.cached_property
    def has_linear(self) -> bool:
        """Whether there is a linear (rotor) drag term."""
        return any(c > 0 for c in self.linear_body_n_s_per_m)

    @functools.cached_property
    def linear(self) -> np.ndarray:
        """C_lin's diagonal as an array, N s/m, shape (3,)."""
        return np.asarray(self.linear_body_n_s_per_m, dtype=float)

    @functools.cached_property
    def form_factor(self) -> float:
        """k = rho C_d A / 2 of the quadratic term, kg/m."""
        return 0.5 * self.air_density_kg_m3 * self.drag_coefficient * self.area_m2

    @classmethod
    def sphere(cls, radius_m: float, drag_coefficient: float = SPHERE_DRAG_COEFFICIENT,
               air_density_kg_m3: float = 1.204) -> DragParams:
        """Form drag of a sphere of radius ``radius_m`` (A = pi r^2)."""
        return cls(drag_coefficient=drag_coefficient, area_m2=math.pi * radius_m ** 2,
                   air_density_kg_m3=air_density_kg_m3)


def drag_force(params: DragParams, velocity: np.ndarray, wind: np.ndarray | None = None,
               rotation: np.ndarray | None = None) -> np.ndarray:
    """Drag force on N bodies.

    Parameters
    ----------
    params : DragParams
    velocity : numpy.ndarray
        Body velocity, m/s, ENU, shape (N, 3).
    wind : numpy.ndarray, optional
        Air velocity at the bodies, m/s, ENU, shape (N, 3) or (3,); still air if None.
    rotation : numpy.ndarray, optional
        Body to world, shape (N, 3, 3); needed only with a linear (rotor) term.

    Returns
    -------
    numpy.ndarray
        Force, N, ENU, shape (N, 3); exactly zero when the model is off.
    """
    velocity = np.asarray(velocity, dtype=float)
    if not params.enabled:
        return np.zeros_like(velocity)
    relative = velocity if wind is None else velocity - wind
    force = np.zeros_like(relative)
    if params.has_linear:
        if rotation is None:
            raise ValueError("a linear (rotor) drag term needs the body rotation")
        body = np.einsum("nji,nj->ni", rotation, relative)                 # R^T v_a
        force -= np.einsum("nij,nj->ni", rotation, params.linear * body)   # R C_lin R^T v_a
    if params.form_factor > 0:
        speed = np.sqrt(np.einsum("ij,ij->i", relative, relative))[:, None]
        force -= params.form_factor * speed * relative
    return force
