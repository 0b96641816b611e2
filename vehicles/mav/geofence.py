"""Geofence geometry of a FENCE plan, as PX4's navigator checks it (pure functions).

A position is inside the fence when it is inside at least one inclusion area (if the plan
has any) and outside every exclusion area, polygons and circles alike (PX4
``Geofence::checkPolygons``), and within GF_MAX_HOR_DIST of home horizontally and
GF_MAX_VER_DIST above home (each disabled at 0). Plans come from
:mod:`vehicles.mav.mission_protocol`: NAV_FENCE_POLYGON_VERTEX_INCLUSION/EXCLUSION items
(param1 = vertex count, consecutive items form one polygon) and
NAV_FENCE_CIRCLE_INCLUSION/EXCLUSION items (param1 = radius, m). All in ENU metres about
home; polygons have no altitude limits (as in PX4).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from vehicles.mav.config import HomeConfig
from vehicles.mav.mission_protocol import MissionItem
from vehicles.mav.telemetry import enu_from_geodetic

_POLYGON_IN = mavlink.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION
_POLYGON_OUT = mavlink.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION
_CIRCLE_IN = mavlink.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION
_CIRCLE_OUT = mavlink.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION
MIN_VERTICES = 3


@dataclasses.dataclass(frozen=True)
class Polygon:
    """Fence polygon: vertices, m, ENU x and y, shape (n, 2); inclusion or exclusion."""

    vertices_m: np.ndarray
    inclusion: bool


@dataclasses.dataclass(frozen=True)
class Circle:
    """Fence circle: centre, m, ENU x and y, shape (2,); radius, m; inclusion or exclusion."""

    centre_m: np.ndarray
    radius_m: float
    inclusion: bool


@dataclasses.dataclass(frozen=True)
class Fence:
    """The areas of one FENCE plan (empty: no area limits)."""

    polygons: tuple[Polygon, ...] = ()
    circles: tuple[Circle, ...] = ()

    @property
    def empty(self) -> bool:
        """No polygon and no circle."""
        return not self.polygons and not self.circles


def inside_polygon(point_xy: np.ndarray, vertices_m: np.ndarray) -> bool:
    """Whether ``point_xy`` is inside the polygon (even-odd ray casting along +x).

    A point exactly on an edge counts as inside or outside depending on the edge's
    direction, as in PX4's ``insidePolygon``; the fence reacts within a step either way.
    """
    x, y = float(point_xy[0]), float(point_xy[1])
    xs, ys = vertices_m[:, 0], vertices_m[:, 1]
    xj, yj = np.roll(xs, 1), np.roll(ys, 1)
    crosses = (ys > y) != (yj > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        x_cross = (xj - xs) * (y - ys) / (yj - ys) + xs
    return bool(np.count_nonzero(crosses & (x < x_cross)) % 2)


def inside_circle(point_xy: np.ndarray, centre_m: np.ndarray, radius_m: float) -> bool:
    """Whether ``point_xy`` is strictly within ``radius_m`` of ``centre_m``."""
    return math.dist(point_xy[:2], centre_m[:2]) < radius_m


def distance_to_polygon_edge(point_xy: np.ndarray, vertices_m: np.ndarray) -> float:
    """Shortest distance (m) from ``point_xy`` to the polygon's boundary."""
    a = vertices_m
    b = np.roll(vertices_m, -1, axis=0)
    ab = b - a
    t = np.clip(np.einsum("ij,ij->i", np.asarray(point_xy[:2]) - a, ab) / np.einsum("ij,ij->i", ab, ab), 0.0, 1.0)
    closest = a + t[:, None] * ab
    return float(np.min(np.linalg.norm(closest - np.asarray(point_xy[:2]), axis=1)))


def inside_areas(fence: Fence, point_xy: np.ndarray) -> bool:
    """PX4's rule: inside some inclusion area (when there is one), outside all exclusions."""
    had_inclusion = inside_inclusion = False
    for area_inside, inclusion in (
            [(inside_polygon(point_xy, p.vertices_m), p.inclusion) for p in fence.polygons]
            + [(inside_circle(point_xy, c.centre_m, c.radius_m), c.inclusion) for c in fence.circles]):
        if inclusion:
            had_inclusion = True
            inside_inclusion = inside_inclusion or area_inside
        elif area_inside:
            return False
    return inside_inclusion or not had_inclusion


def breach_reason(fence: Fence, position_m: np.ndarray, max_hor_m: float, max_ver_m: float) -> str | None:
    """Why ``position_m`` (m, ENU about home, shape (3,)) breaks the fence, or None.

    Parameters
    ----------
    max_hor_m, max_ver_m : float
        GF_MAX_HOR_DIST (from home) and GF_MAX_VER_DIST (above home), m; 0 disables.
    """
    if max_hor_m > 0.0 and math.hypot(position_m[0], position_m[1]) > max_hor_m:
        return "max distance from home"
    if max_ver_m > 0.0 and position_m[2] > max_ver_m:
        return "max altitude"
    if not fence.empty and not inside_areas(fence, position_m[:2]):
        return "fence area"
    return None


def clearance(fence: Fence, position_m: np.ndarray, max_hor_m: float, max_ver_m: float) -> float:
    """Distance (m) from ``position_m`` to the nearest fence boundary (inf without any)."""
    gaps = [distance_to_polygon_edge(position_m, p.vertices_m) for p in fence.polygons]
    gaps += [abs(math.dist(position_m[:2], c.centre_m) - c.radius_m) for c in fence.circles]
    if max_hor_m > 0.0:
        gaps.append(abs(max_hor_m - math.hypot(position_m[0], position_m[1])))
    if max_ver_m > 0.0:
        gaps.append(abs(max_ver_m - position_m[2]))
    return min(gaps, default=math.inf)


def braking_point(position_m: np.ndarray, velocity_mps: np.ndarray, accel_mps2: float) -> np.ndarray:
    """Where the vehicle stops braking at ``accel_mps2`` (MPC_ACC_HOR) horizontally:
    ``r + v |v| / (2 a)`` (PX4 GF_PREDICT's test point, without the jerk phase), m, ENU."""
    v = np.array([velocity_mps[0], velocity_mps[1], 0.0])
    return np.asarray(position_m, dtype=float) + v * math.hypot(v[0], v[1]) / (2.0 * accel_mps2)


def last_inside(fence: Fence, start_m: np.ndarray, end_m: np.ndarray, max_hor_m: float, max_ver_m: float,
                tolerance_m: float = 0.01) -> np.ndarray:
    """The point of segment start-end farthest from ``start_m`` before it first leaves the
    fence (bisection to ``tolerance_m``); ``start_m`` must be inside."""
    lo, hi = 0.0, 1.0
    length = float(np.linalg.norm(np.asarray(end_m) - start_m))
    while (hi - lo) * length > tolerance_m:
        mid = 0.5 * (lo + hi)
        if breach_reason(fence, start_m + mid * (end_m - start_m), max_hor_m, max_ver_m) is None:
            lo = mid
        else:
            hi = mid
    return start_m + lo * (end_m - start_m)


def fence_from_items(items: Sequence[MissionItem], home: HomeConfig) -> Fence:
    """The Fence of a stored FENCE plan; a polygon cut short or with < 3 vertices is dropped."""
    polygons, circles = [], []
    i = 0
    while i < len(items):
        item = items[i]
        xy = _xy(item, home)
        if item.command in (_CIRCLE_IN, _CIRCLE_OUT):
            if math.isfinite(item.param1) and item.param1 > 0.0:
                circles.append(Circle(xy, float(item.param1), item.command == _CIRCLE_IN))
            i += 1
        elif item.command in (_POLYGON_IN, _POLYGON_OUT):
            count = int(item.param1) if math.isfinite(item.param1) else 0
            group = items[i:i + max(count, 1)]
            if count >= MIN_VERTICES and len(group) == count and all(g.command == item.command for g in group):
                polygons.append(Polygon(np.array([_xy(g, home) for g in group]), item.command == _POLYGON_IN))
            i += max(count, 1)
        else:  # NAV_FENCE_RETURN_POINT: not used by a multicopter
            i += 1
    return Fence(tuple(polygons), tuple(circles))


def _xy(item: MissionItem, home: HomeConfig) -> np.ndarray:
    return enu_from_geodetic(item.x * 1e-7, item.y * 1e-7, home.alt_m, home)[:2]


def points_from_items(items: Sequence[MissionItem], home: HomeConfig) -> list[np.ndarray]:
    """ENU points (m, shape (3,)) of a RALLY plan's items (z above home)."""
    points = []
    for item in items:
        xy = _xy(item, home)
        up = item.z if item.relative_alt else item.z - home.alt_m
        points.append(np.array([xy[0], xy[1], up if math.isfinite(up) else 0.0]))
    return points
