"""Vehicle parameters as data: frozen dataclasses loaded from TOML.

The TOML files in ``vehicles/params/`` name the dissertation table or section beside every
value (Table 4.4, Sec. 2.6.2, Sec. 2.6.3).  Overrides use :func:`dataclasses.replace`.
"""

from __future__ import annotations

import dataclasses
import importlib.resources
import tomllib
from pathlib import Path

import numpy as np

_PACKAGE = "vehicles"


def _read_toml(path: str | Path | None, default_name: str) -> dict:
    if path is None:
        text = importlib.resources.files(_PACKAGE).joinpath("params", default_name).read_text()
        return tomllib.loads(text)
    with open(path, "rb") as handle:
        return tomllib.load(handle)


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
