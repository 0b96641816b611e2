"""Realism profiles: every noise and disturbance model's parameters, as named sets.

``ideal`` switches every model off (exactly zero noise, unity thrust gain, no drag, no wind,
no latency: today's behaviour, for the closed-form tests); ``lab`` is an indoor
motion-capture lab like the dissertation's (Sec. 2.6.2). Each value's source is in
docs/vehicles.md, "Realism models". :class:`RealismParams` is declared with
``bridge.params.param``, so a scenario can later select a profile and override single
values as a parameter table.
"""

from __future__ import annotations

import dataclasses
import math
import types

from bridge.params import ParamError, nearest, param, parse_params
from vehicles.noise.delay import CommandLatencyParams
from vehicles.noise.drag import DragParams
from vehicles.noise.gauss_markov import GaussMarkov
from vehicles.noise.imu import ImuNoiseParams
from vehicles.noise.mocap import MocapParams
from vehicles.noise.thrust import ThrustErrorParams
from vehicles.noise.wind import WindParams


@dataclasses.dataclass(frozen=True)
class RealismParams:
    """The parameters of every realism model of one vehicle participant (default: ``ideal``).

    Attributes
    ----------
    mocap : MocapParams
        Motion-capture stream of the quadrotor and the load.
    imu : ImuNoiseParams
        HIGHRES_IMU accelerometer and gyro noise.
    thrust : ThrustErrorParams
        Thrust-map gain error and battery sag.
    drag : DragParams
        Quadrotor drag (rotor drag and frame form drag).
    load_drag : DragParams
        Load drag (a sphere).
    wind : WindParams
        Mean wind and gusts.
    command_latency : CommandLatencyParams
        Setpoint-to-FCU latency.
    attitude_estimate : GaussMarkov
        Error of the FCU's own roll and pitch estimate, rad: the attitude loop holds the
        commanded attitude relative to its estimate, so the true attitude is off by it.
    """

    mocap: MocapParams = param(default_factory=MocapParams, doc="motion-capture stream")
    imu: ImuNoiseParams = param(default_factory=ImuNoiseParams, doc="IMU noise")
    thrust: ThrustErrorParams = param(default_factory=ThrustErrorParams, doc="thrust error")
    drag: DragParams = param(default_factory=DragParams, doc="quadrotor drag")
    load_drag: DragParams = param(default_factory=DragParams, doc="load drag")
    wind: WindParams = param(default_factory=WindParams, doc="wind and gusts")
    command_latency: CommandLatencyParams = param(default_factory=CommandLatencyParams,
                                                  doc="setpoint-to-FCU latency")
    attitude_estimate: GaussMarkov = param(default_factory=GaussMarkov,
                                           doc="FCU roll/pitch estimate error, rad")

    @property
    def enabled(self) -> bool:
        """Whether any model is on (False exactly for ``ideal``)."""
        return any(getattr(self, f.name).enabled for f in dataclasses.fields(self))


_DEG = math.pi / 180.0
_G = 9.80665

_LAB = RealismParams(
    mocap=MocapParams(rate_hz=100, latency_samples=1, position_sigma_m=1.0e-3,
                      attitude_sigma_rad=3.0e-3),
    imu=ImuNoiseParams(accel_noise_density=400e-6 * _G,          # MPU-6000: 400 ug/sqrt(Hz)
                       accel_bias_random_walk=6.0e-3,            # RotorS / PX4 SITL default
                       accel_turn_on_bias_sigma=0.02,
                       gyro_noise_density=0.005 * _DEG,          # MPU-6000: 0.005 deg/s/sqrt(Hz)
                       gyro_bias_random_walk=2.0 * 4.0 / 3600.0 * _DEG,  # RotorS / PX4 SITL
                       gyro_turn_on_bias_sigma=0.1 * _DEG),
    thrust=ThrustErrorParams(gain_sigma=0.03, max_gain_error=0.1, sag_fraction=0.10,
                             flight_time_s=1200.0),
    drag=DragParams(linear_body_n_s_per_m=(0.19, 0.19, 0.0), drag_coefficient=1.0, area_m2=0.01),
    load_drag=DragParams.sphere(0.038),
    wind=WindParams(mean_m_s=(0.0, 0.0, 0.0), gust_sigma_m_s=(0.05, 0.05, 0.02),
                    correlation_time_s=2.0),
    command_latency=CommandLatencyParams(latency_us=10_000),
    attitude_estimate=GaussMarkov(sigma=0.5 * _DEG, tau_s=5.0),
)

PROFILES = types.MappingProxyType({"ideal": RealismParams(), "lab": _LAB})


def profile(name: str) -> RealismParams:
    """The named profile.

    Raises
    ------
    ValueError
        For an unknown name, with the nearest known one.
    """
    try:
        return PROFILES[name]
    except KeyError:
        raise ValueError(f"unknown realism profile {name!r}" + nearest(name, PROFILES)) from None


MODEL_NAMES = tuple(f.name for f in dataclasses.fields(RealismParams))


def resolve(name: str, overrides: dict | None = None) -> RealismParams:
    """The profile ``name`` with the scenario's ``realism_overrides`` applied.

    ``overrides`` maps a model (``mocap``, ``imu``, ``thrust``, ``drag``, ``load_drag``,
    ``wind``, ``command_latency``) to a table of its fields, e.g.
    ``{"wind": {"mean_m_s": [1.0, 0.0, 0.0]}}``; the fields not given keep the profile's.

    Raises
    ------
    ParamError
        Naming ``realism_overrides.<model>.<field>`` for an unknown model or field or a
        value out of range.
    """
    base = profile(name)
    changes = {}
    for model, table in (overrides or {}).items():
        if model not in MODEL_NAMES:
            raise ParamError(f"realism_overrides.{model}", "unknown realism model" + nearest(model, MODEL_NAMES))
        current = getattr(base, model)
        merged = {**dataclasses.asdict(current), **table}
        changes[model] = parse_params(type(current), merged, f"realism_overrides.{model}")
    return dataclasses.replace(base, **changes)
