"""The world of the relays mission: workspace, base station, convex obstacles, target regions.

Sec. 3.1.1: L convex obstacles o_j and K static targets tau_j in a compact workspace W,
a fixed base station b. Obstacles are convex polygons in the x-y plane extruded to a
height (the relays fly above every one of them); the distance of a point to an obstacle
is the distance to the polygon, not to its centre (0 inside). Targets are discs around
their centre phi_tau (the region a sensor's FOV must meet).

A world is data (a TOML file in ``mission/relays/worlds/`` or any path)::

    workspace = [-2.0, 2.0, -2.0, 2.0, 1.5]     # x_min, x_max, y_min, y_max, z_max, m
    base = [-1.75, 1.75]                         # m
    [[obstacles]]
    name = "o1"
    vertices = [[-1.0, 0.2], [-0.4, 0.2], [-0.4, 0.7], [-1.0, 0.7]]   # m, any order
    height_m = 0.5
    [[targets]]
    name = "tau1"
    centre = [1.2, -1.1]
    radius_m = 0.2
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

WORLDS = Path(__file__).resolve().parent / "worlds"


def _ccw(vertices: ArrayLike) -> NDArray[np.float64]:
    """The vertices of a convex polygon in counter-clockwise order around their mean."""
    v = np.asarray(vertices, dtype=float)
    if v.ndim != 2 or v.shape[1] != 2 or v.shape[0] < 3:
        raise ValueError(f"a polygon needs >= 3 vertices of [x, y], got shape {v.shape}")
    c = v.mean(axis=0)
    order = np.argsort(np.arctan2(v[:, 1] - c[1], v[:, 0] - c[0]))
    v = v[order]
    edges = np.roll(v, -1, axis=0) - v
    nxt = np.roll(edges, -1, axis=0)
    cross = edges[:, 0] * nxt[:, 1] - edges[:, 1] * nxt[:, 0]
    if np.any(cross <= 0.0):
        raise ValueError("obstacle polygon is not strictly convex")
    return v


@dataclass(frozen=True, eq=False)
class ConvexObstacle:
    """A convex polygonal obstacle.

    Attributes
    ----------
    name : str
    vertices : ndarray
        Corners, m, world x-y, counter-clockwise, shape (K, 2).
    height_m : float
        Top of the obstacle above the ground, m.
    """

    name: str
    vertices: NDArray[np.float64]
    height_m: float = 0.5

    @classmethod
    def make(cls, name: str, vertices: ArrayLike, height_m: float = 0.5) -> ConvexObstacle:
        return cls(name, _ccw(vertices), float(height_m))

    @property
    def centre(self) -> NDArray[np.float64]:
        return self.vertices.mean(axis=0)

    def __post_init__(self) -> None:
        # the edges as Python floats: the controllers query a few points per step, where
        # numpy's per-call overhead on 4-6 element arrays dominates
        v = [(float(x), float(y)) for x, y in self.vertices]
        edges = []
        for (ax, ay), (bx, by) in zip(v, v[1:] + v[:1]):
            ex, ey = bx - ax, by - ay
            edges.append((ax, ay, ex, ey, ex * ex + ey * ey))
        object.__setattr__(self, "_edges", tuple(edges))

    def closest_point(self, point: ArrayLike) -> tuple[NDArray[np.float64], float]:
        """The boundary point nearest ``point`` (x-y, m) and the signed distance, m.

        The signed distance is positive outside, negative inside (minus the depth to the
        nearest edge).
        """
        px, py = float(point[0]), float(point[1])
        best, foot, inside = math.inf, (px, py), True
        for ax, ay, ex, ey, ee in self._edges:
            wx, wy = px - ax, py - ay
            t = min(max((wx * ex + wy * ey) / ee, 0.0), 1.0)
            fx, fy = ax + t * ex, ay + t * ey
            d = math.hypot(px - fx, py - fy)
            if d < best:
                best, foot = d, (fx, fy)
            if ex * wy - ey * wx < 0.0:
                inside = False
        return np.array(foot), (-best if inside else best)

    def signed_distances(self, points: ArrayLike) -> NDArray[np.float64]:
        """Signed distance of many points (m, shape (P, 2)) to the polygon, m, shape (P,)."""
        p = np.asarray(points, dtype=float)[..., :2].reshape(-1, 2)
        a = self.vertices
        ab = np.roll(a, -1, axis=0) - a                         # (K, 2)
        w = p[:, None, :] - a[None, :, :]                       # (P, K, 2)
        t = np.clip((w * ab).sum(-1) / (ab * ab).sum(-1), 0.0, 1.0)
        d = np.linalg.norm(w - t[..., None] * ab, axis=-1).min(axis=1)
        inside = (ab[None, :, 0] * w[..., 1] - ab[None, :, 1] * w[..., 0] >= 0.0).all(axis=1)
        return np.where(inside, -d, d)

    def distance(self, point: ArrayLike) -> float:
        """rho_o of (3.10): distance from ``point`` (x-y, m) to the polygon, m (0 inside)."""
        return max(self.closest_point(point)[1], 0.0)

    def away(self, point: ArrayLike) -> NDArray[np.float64]:
        """Unit vector from the polygon's nearest point to ``point`` (the gradient of rho_o).

        Inside the polygon it points out through the nearest edge.
        """
        p = np.asarray(point, dtype=float)[:2]
        foot, signed = self.closest_point(p)
        delta = p - foot
        norm = math.hypot(*delta)
        if norm == 0.0:  # on the boundary: out through the edge, from the centre
            delta, norm = p - self.centre, math.hypot(*(p - self.centre))
        return (delta if signed >= 0.0 else -delta) / norm


@dataclass(frozen=True, eq=False)
class TargetRegion:
    """A static target tau_j: a disc of ``radius_m`` around its centre phi_tau (Sec. 3.1.1)."""

    name: str
    centre: NDArray[np.float64]
    radius_m: float = 0.2


@dataclass(frozen=True, eq=False)
class World:
    """Workspace, base station, obstacles and targets (module docstring).

    Attributes
    ----------
    workspace : tuple of float
        x_min, x_max, y_min, y_max, z_max, m.
    base : ndarray
        Base station b, m, x-y, shape (2,).
    obstacles : tuple of ConvexObstacle
    targets : tuple of TargetRegion
        In the order the sensors visit them (Sec. 3.1.2: tau_1, then tau_2, ...).
    name : str
    """

    workspace: tuple[float, float, float, float, float]
    base: NDArray[np.float64]
    obstacles: tuple[ConvexObstacle, ...]
    targets: tuple[TargetRegion, ...]
    name: str = ""

    def obstacle_distances(self, point: ArrayLike) -> NDArray[np.float64]:
        """Distance from ``point`` to every obstacle, m, shape (L,)."""
        return np.array([o.distance(point) for o in self.obstacles])

    def inside_workspace(self, point: ArrayLike, margin: float = 0.0) -> bool:
        x, y = np.asarray(point, dtype=float)[:2]
        x0, x1, y0, y1, _ = self.workspace
        return x0 + margin <= x <= x1 - margin and y0 + margin <= y <= y1 - margin


def load_world(name_or_path: str) -> World:
    """A world by name (``mission/relays/worlds/<name>.toml``) or by TOML path."""
    path = Path(name_or_path)
    if not path.suffix:
        path = WORLDS / f"{name_or_path}.toml"
    with open(path, "rb") as f:
        data = tomllib.load(f)
    workspace = tuple(float(v) for v in data["workspace"])
    if len(workspace) != 5:
        raise ValueError(f"{path}: workspace must be [x_min, x_max, y_min, y_max, z_max]")
    obstacles = tuple(ConvexObstacle.make(o["name"], o["vertices"], o.get("height_m", 0.5))
                      for o in data.get("obstacles", ()))
    targets = tuple(TargetRegion(t["name"], np.asarray(t["centre"], float), float(t.get("radius_m", 0.2)))
                    for t in data.get("targets", ()))
    return World(workspace, np.asarray(data["base"], float), obstacles, targets, path.stem)


def world_names() -> list[str]:
    """The bundled worlds."""
    return sorted(p.stem for p in WORLDS.glob("*.toml"))
