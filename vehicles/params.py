"""Vehicle parameters as data: frozen dataclasses loaded from TOML.

The TOML files in ``vehicles/params/`` name the dissertation table or section beside every
value (Table 4.4, Sec. 2.6.2, Sec. 2.6.3).  Overrides use :func:`dataclasses.replace`; a
scenario's ``physics`` table is checked against :class:`QuadrotorOverrides` or
:class:`RoverOverrides` first (types, finite numbers, physical bounds), and every start
position against the workspace (:func:`check_position`; bounds and reasons in
docs/vehicles.md, "Bounds").
"""

from __future__ import annotations

import dataclasses
import functools
import importlib.resources
import math
import tomllib
from pathlib import Path

import numpy as np

from bridge.params import ParamError, param

_PACKAGE = "vehicles"
WORKSPACE_HALF_WIDTH_M = 10_000.0  # |x|, |y| of a start position, m (docs/vehicles.md, "Bounds")
WORKSPACE_CEILING_M = 10_000.0  # z of a start position, m
MAX_MASS_KG = 1000.0  # a vehicle's or a load's mass: a tonne, above any multirotor and its payload


def _read_toml(path: str | Path | None, default_name: str) -> dict:
    if path is None:
        return _packaged_toml(default_name)
    with open(path, "rb") as handle:
        return tomllib.load(handle)


@functools.cache
def _packaged_toml(name: str) -> dict:
    """A packaged parameter file, parsed once per process: scenario parameter classes build
    vehicle parameters many times (missions that plan with them do so during the run). The
    tables are shared, so the loaders only read them."""
    return tomllib.loads(importlib.resources.files(_PACKAGE).joinpath("params", name).read_text())


@dataclasses.dataclass(frozen=True, eq=False)
class QuadrotorParams:
    """Quadrotor rigid body, rotors and onboard attitude loop (AscTec Hummingbird).

    Attributes
    ----------
    mass_kg : float
        m_q, kg (Table 4.4).
    inertia_kg_m2 : numpy.ndarray
        J, body frame, kg m^2, shape (3, 3) (Table 4.4).
    arm_length_m : float
        Rotor axis to centre of mass, m.
    max_payload_kg : float
        Maximum payload, kg (Sec. 2.6.2).
    gravity_m_s2 : float
        g, m/s^2.
    configuration : str
        ``"plus"`` (Hummingbird) or ``"x"``; rotor order in docs/vehicles.md.
    max_thrust_n : float
        Per-rotor thrust saturation f_max, N.
    rotor_time_constant_s : float
        First-order rotor lag time constant, s.
    thrust_coefficient_n_per_rpm2 : float
        k_F, thrust = k_F w^2 with w in rpm (used only to report rotor speeds).
    drag_to_thrust_m : float
        k_M / k_F, yaw moment per newton of rotor thrust, m.
    k_r, k_omega : numpy.ndarray
        Attitude gains of (2.40), N m/rad and N m s/rad, shape (3,).
    max_tilt_rad : float
        Roll / pitch command limit, rad.
    max_yaw_rate_rad_s : float
        Yaw-rate command limit, rad/s.
    attitude_rate_hz, physics_rate_hz : int
        Attitude loop and physics integration rates, Hz.
    ground_height_m : float
        Height of the ground plane z, m, ENU.
    """

    mass_kg: float
    inertia_kg_m2: np.ndarray
    arm_length_m: float
    max_payload_kg: float
    gravity_m_s2: float
    configuration: str
    max_thrust_n: float
    rotor_time_constant_s: float
    thrust_coefficient_n_per_rpm2: float
    drag_to_thrust_m: float
    k_r: np.ndarray
    k_omega: np.ndarray
    max_tilt_rad: float
    max_yaw_rate_rad_s: float
    attitude_rate_hz: int
    physics_rate_hz: int
    ground_height_m: float

    @property
    def weight_n(self) -> float:
        """Weight m_q g, N."""
        return self.mass_kg * self.gravity_m_s2

    @property
    def max_total_thrust_n(self) -> float:
        """Sum of the four rotor saturations, N."""
        return 4.0 * self.max_thrust_n


@dataclasses.dataclass(frozen=True)
class LoadParams:
    """Cable-suspended point load (Sec. 2.1-2.3; Experiment 1 values, Sec. 2.6.2-2.6.3).

    Attributes
    ----------
    mass_kg : float
        m_l, kg.
    cable_length_m : float
        l, m (massless, unstretchable cable).
    radius_m : float
        Ball radius, m: the load centre rests at ground height + radius.
    elasticity : float
        k_e of (2.13), 0 = perfectly inelastic.
    tension_epsilon_n : float
        epsilon of guard (2.17), N.
    """

    mass_kg: float
    cable_length_m: float
    radius_m: float
    elasticity: float
    tension_epsilon_n: float


@dataclasses.dataclass(frozen=True)
class RoverParams:
    """Ground rover (OctoRoACH-sized) with unicycle dynamics (3.3).

    Attributes
    ----------
    length_m, width_m, height_m : float
        Platform footprint g_i (Sec. 3.1.1), m.
    mass_kg : float
        Mass, kg (what a quadrotor lifting the rover as its load carries).
    max_speed_m_s, min_speed_m_s : float
        Bounds on v_{s_i}, m/s.
    max_acceleration_m_s2 : float
        Bound on |a_i|, m/s^2.
    max_turn_rate_rad_s : float
        Bound on |omega_i|, rad/s.
    fov_half_angle_rad : float
        Half angle of the forward sensor sector v_i, rad.
    fov_range_m : float
        Sensor range (d_o_sens of Sec. 3.1.1), m.
    physics_rate_hz : int
        Integration rate, Hz.
    """

    length_m: float
    width_m: float
    height_m: float
    mass_kg: float
    max_speed_m_s: float
    min_speed_m_s: float
    max_acceleration_m_s2: float
    max_turn_rate_rad_s: float
    fov_half_angle_rad: float
    fov_range_m: float
    physics_rate_hz: int


def load_quadrotor_params(path: str | Path | None = None) -> QuadrotorParams:
    """Read quadrotor parameters (default: packaged ``hummingbird.toml``)."""
    data = _read_toml(path, "hummingbird.toml")
    body, rotor = data["body"], data["rotor"]
    att, sim = data["attitude_control"], data["simulation"]
    if rotor["configuration"] not in ("plus", "x"):
        raise ValueError(f"rotor.configuration must be 'plus' or 'x', got {rotor['configuration']!r}")
    params = QuadrotorParams(
        mass_kg=float(body["mass_kg"]),
        inertia_kg_m2=np.diag(np.asarray(body["inertia_diag_kg_m2"], dtype=float)),
        arm_length_m=float(body["arm_length_m"]),
        max_payload_kg=float(body["max_payload_kg"]),
        gravity_m_s2=float(body["gravity_m_s2"]),
        configuration=str(rotor["configuration"]),
        max_thrust_n=float(rotor["max_thrust_n"]),
        rotor_time_constant_s=float(rotor["time_constant_s"]),
        thrust_coefficient_n_per_rpm2=float(rotor["thrust_coefficient_n_per_rpm2"]),
        drag_to_thrust_m=float(rotor["drag_to_thrust_m"]),
        k_r=np.asarray(att["k_r"], dtype=float),
        k_omega=np.asarray(att["k_omega"], dtype=float),
        max_tilt_rad=float(att["max_tilt_rad"]),
        max_yaw_rate_rad_s=float(att["max_yaw_rate_rad_s"]),
        attitude_rate_hz=int(att["rate_hz"]),
        physics_rate_hz=int(sim["physics_rate_hz"]),
        ground_height_m=float(sim["ground_height_m"]),
    )
    if params.physics_rate_hz % params.attitude_rate_hz:
        raise ValueError("attitude rate must divide the physics rate")
    return params


def load_load_params(path: str | Path | None = None) -> LoadParams:
    """Read load parameters (default: packaged ``load_experiment1.toml``)."""
    data = _read_toml(path, "load_experiment1.toml")
    return LoadParams(**{f.name: float(data[f.name]) for f in dataclasses.fields(LoadParams)})


def load_rover_params(path: str | Path | None = None) -> RoverParams:
    """Read rover parameters (default: packaged ``octoroach.toml``)."""
    data = _read_toml(path, "octoroach.toml")
    values = {f.name: data[f.name] for f in dataclasses.fields(RoverParams)}
    values["physics_rate_hz"] = int(values["physics_rate_hz"])
    return RoverParams(**{k: (v if k == "physics_rate_hz" else float(v)) for k, v in values.items()})


def substeps(dt_s: float, rate_hz: int) -> int:
    """Number of integration substeps of 1/rate_hz in a bus step dt_s; refuse a mismatch."""
    n = round(dt_s * rate_hz)
    if n < 1 or abs(n - dt_s * rate_hz) > 1e-6:
        raise ValueError(f"bus step {dt_s} s is not a multiple of 1/{rate_hz} s")
    return n


def check_position(where: str, position, ground_m: float = 0.0) -> None:
    """Refuse a start position (m, ENU) below the ground or outside the workspace.

    Raises
    ------
    ParamError
        Naming ``where``: |x| or |y| above :data:`WORKSPACE_HALF_WIDTH_M`, z below
        ``ground_m`` or above :data:`WORKSPACE_CEILING_M`.
    """
    x, y, z = (float(v) for v in position)
    if max(abs(x), abs(y)) > WORKSPACE_HALF_WIDTH_M:
        raise ParamError(where, f"x and y must lie within {WORKSPACE_HALF_WIDTH_M:g} m of the origin "
                                f"(the workspace), got [{x:g}, {y:g}, {z:g}]")
    if z < ground_m:
        raise ParamError(where, f"z = {z:g} m is below the ground (z = {ground_m:g} m)")
    if z > WORKSPACE_CEILING_M:
        raise ParamError(where, f"z must be at most {WORKSPACE_CEILING_M:g} m (the workspace), got {z:g}")


_VECTOR = tuple[float, float, float]


@dataclasses.dataclass(frozen=True)
class QuadrotorOverrides:
    """What a scenario's ``physics`` table may change in :class:`QuadrotorParams`, and within
    which bounds (None: the packaged value). Masses up to a tonne, rates up to 1 MHz: wide
    enough for any multirotor, narrow enough to refuse a typo or a unit mix-up."""

    mass_kg: float | None = param(None, unit="kg", gt=0, le=MAX_MASS_KG, symbol="m_q")
    inertia_kg_m2: tuple[_VECTOR, _VECTOR, _VECTOR] | None = param(
        None, unit="kg m^2", ge=-1000, le=1000, symbol="J", doc="3 x 3, symmetric positive definite")
    arm_length_m: float | None = param(None, unit="m", gt=0, le=10)
    max_payload_kg: float | None = param(None, unit="kg", ge=0, le=MAX_MASS_KG)
    gravity_m_s2: float | None = param(None, unit="m/s^2", gt=0, le=100, symbol="g")
    configuration: str | None = param(None, choices=("plus", "x"))
    max_thrust_n: float | None = param(None, unit="N", gt=0, le=1e5, symbol="f_max")
    rotor_time_constant_s: float | None = param(None, unit="s", ge=0, le=10)
    thrust_coefficient_n_per_rpm2: float | None = param(None, unit="N/rpm^2", gt=0, le=1, symbol="k_F")
    drag_to_thrust_m: float | None = param(None, unit="m", ge=0, le=10)
    k_r: _VECTOR | None = param(None, unit="N m/rad", ge=0, le=1e4, symbol="k_R (2.40)")
    k_omega: _VECTOR | None = param(None, unit="N m s/rad", ge=0, le=1e4, symbol="k_Omega (2.40)")
    max_tilt_rad: float | None = param(None, unit="rad", gt=0, lt=math.pi / 2)
    max_yaw_rate_rad_s: float | None = param(None, unit="rad/s", gt=0, le=100)
    attitude_rate_hz: int | None = param(None, unit="Hz", ge=1, le=1_000_000)
    physics_rate_hz: int | None = param(None, unit="Hz", ge=1, le=1_000_000)
    ground_height_m: float | None = param(None, unit="m", ge=0, le=WORKSPACE_CEILING_M)

    def __post_init__(self) -> None:
        if self.inertia_kg_m2 is not None:
            j = np.asarray(self.inertia_kg_m2)
            if not np.allclose(j, j.T) or np.linalg.eigvalsh(j).min() <= 0:
                raise ParamError("inertia_kg_m2", "must be symmetric positive definite")


@dataclasses.dataclass(frozen=True)
class RoverOverrides:
    """What a scenario's ``physics`` table may change in :class:`RoverParams`, and within
    which bounds (None: the packaged value)."""

    length_m: float | None = param(None, unit="m", gt=0, le=100)
    width_m: float | None = param(None, unit="m", gt=0, le=100)
    height_m: float | None = param(None, unit="m", gt=0, le=100)
    mass_kg: float | None = param(None, unit="kg", gt=0, le=MAX_MASS_KG)
    max_speed_m_s: float | None = param(None, unit="m/s", ge=0, le=1000)
    min_speed_m_s: float | None = param(None, unit="m/s", ge=0, le=1000)
    max_acceleration_m_s2: float | None = param(None, unit="m/s^2", gt=0, le=1000)
    max_turn_rate_rad_s: float | None = param(None, unit="rad/s", gt=0, le=1000)
    fov_half_angle_rad: float | None = param(None, unit="rad", gt=0, le=math.pi)
    fov_range_m: float | None = param(None, unit="m", ge=0, le=WORKSPACE_HALF_WIDTH_M)
    physics_rate_hz: int | None = param(None, unit="Hz", ge=1, le=1_000_000)
    mass_kg: float | None = param(None, unit="kg", gt=0, le=MAX_MASS_KG)
