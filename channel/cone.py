"""Connectivity cone of an optical receiver, (4.10)-(4.11), (4.25)-(4.33).

The cone has its apex at the receiver, its axis along e_3 (up), half-angle Psi_c (the
receiver FOV) and slant height d_C = the range (4.10) at the worst pointing error
phi_max. Inside it the bit rate is at least B_min whenever phi <= phi_max.
The closest point is exact: the solid cone is a body of revolution, so the nearest
point lies in the meridian half-plane of the query point, where the cone is a right
triangle; projecting onto its slant and top edges replaces Algorithm 4.4's 25 triangles.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from channel.optical import link_range
from channel.params import OpticalParams

E3 = (0.0, 0.0, 1.0)


@dataclass(frozen=True)
class ConnectivityCone:
    """Connectivity cone C, Fig. 4.3(a).

    Attributes
    ----------
    slant_height_m : d_C, m (range (4.10) at phi_max on the FOV edge).
    half_angle_rad : Psi_C, rad (receiver half-angle FOV).
    radius_m : r_C = d_C sin Psi_C, m.
    height_m : h_C = d_C cos Psi_C, m, (4.11).
    """

    slant_height_m: float
    half_angle_rad: float
    radius_m: float
    height_m: float


def connectivity_cone(params: OpticalParams, bit_rate_bps: float, max_pointing_error_rad: float,
                      ber: float | None = None) -> ConnectivityCone:
    """Cone guaranteeing ``bit_rate_bps`` at the target BER for phi <= phi_max, (4.10)-(4.11).

    For Table 4.1, 10 Mbit/s, BER 1e-4 and phi_max = 25 deg: d_C = 3.67 m, h_C = r_C = 2.59 m.
    """
    psi_c = float(np.deg2rad(params.fov_half_angle_deg))
    d_c = float(link_range(bit_rate_bps, max_pointing_error_rad, params, ber, psi_c))
    return ConnectivityCone(d_c, psi_c, d_c * np.sin(psi_c), d_c * np.cos(psi_c))


def cone_coordinates(p_tx: np.ndarray, p_rx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Height h of Tx over Rx and distance r from the cone axis, m, (4.25); shape (...)."""
    delta = np.asarray(p_tx, float) - np.asarray(p_rx, float)
    h = delta[..., 2]
    r = np.hypot(delta[..., 0], delta[..., 1])
    return h, r


def in_cone(cone: ConnectivityCone, h: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Algorithm 4.3: inside iff h <= h_C and r <= rho = (h / h_C) r_C, (4.26)."""
    h, r = np.asarray(h, float), np.asarray(r, float)
    rho = h / cone.height_m * cone.radius_m
    return (h <= cone.height_m) & (r <= rho)


def closest_point(cone: ConnectivityCone, p_tx: np.ndarray, p_rx: np.ndarray) -> np.ndarray:
    """Exact closest point of the solid cone to Tx, m, world ENU, shape (..., 3), (4.33).

    Equals p_Tx inside the cone, the drop onto the base (4.29) above it, and otherwise
    the projection onto the slant surface or the base rim.
    """
    p_tx, p_rx = np.asarray(p_tx, float), np.asarray(p_rx, float)
    h, r = cone_coordinates(p_tx, p_rx)
    r_c, h_c = cone.radius_m, cone.height_m
    # slant edge (0, 0) -> (r_c, h_c) in the meridian half-plane
    t = np.clip((r * r_c + h * h_c) / (r_c * r_c + h_c * h_c), 0.0, 1.0)
    slant_r, slant_h = t * r_c, t * h_c
    # base disk edge (0, h_c) -> (r_c, h_c)
    top_r, top_h = np.minimum(r, r_c), np.full_like(h, h_c)
    use_top = np.hypot(r - top_r, h - top_h) < np.hypot(r - slant_r, h - slant_h)
    near_r = np.where(use_top, top_r, slant_r)
    near_h = np.where(use_top, top_h, slant_h)
    delta = p_tx - p_rx
    radial = np.zeros_like(delta)
    on_axis = r > 1e-12  # on the axis near_r = 0, so any horizontal direction will do
    safe_r = np.where(on_axis, r, 1.0)
    radial[..., 0] = np.where(on_axis, delta[..., 0] / safe_r, 1.0)
    radial[..., 1] = np.where(on_axis, delta[..., 1] / safe_r, 0.0)
    outside = p_rx + near_r[..., None] * radial + near_h[..., None] * np.asarray(E3)
    return np.where(in_cone(cone, h, r)[..., None], p_tx, outside)


def distance_to_cone(cone: ConnectivityCone, p_tx: np.ndarray, p_rx: np.ndarray) -> np.ndarray:
    """Euclidean distance from Tx to the solid cone, m (0 inside)."""
    return np.linalg.norm(np.asarray(p_tx, float) - closest_point(cone, p_tx, p_rx), axis=-1)


def reference_point(cone: ConnectivityCone, p_tx: np.ndarray, p_rx: np.ndarray) -> np.ndarray:
    """p_ref of (4.34): the axis point p_Rx + h e_3 (4.27) inside, the closest point outside."""
    p_tx, p_rx = np.asarray(p_tx, float), np.asarray(p_rx, float)
    h, r = cone_coordinates(p_tx, p_rx)
    axis_point = p_rx + h[..., None] * np.asarray(E3)
    return np.where(in_cone(cone, h, r)[..., None], axis_point, closest_point(cone, p_tx, p_rx))
