"""Configuration of a vehicle's MAVLink endpoint, loaded from TOML (px4_defaults.toml)."""

from __future__ import annotations

import dataclasses
import functools
import importlib.resources
import math
import tomllib
from collections.abc import Mapping
from typing import Any

from bridge.params import ParamError, nearest
from bridge.schemas.clock import DEFAULT_EPOCH_US  # sim time 0 of every run unless configured
from vehicles.mav.params_protocol import ParamSpec, specs_from_toml
from vehicles.mav.profile import QUADROTOR, VehicleProfile, vehicle_profile



@dataclasses.dataclass(frozen=True)
class SigningConfig:
    """MAVLink 2 signing.

    Attributes
    ----------
    required : bool
        Refuse unsigned or badly signed frames arriving from source "udp" (except
        HEARTBEAT and RADIO_STATUS); "bus" frames are trusted.
    secret_key : bytes or None
        32-byte shared secret (as MAVProxy's ``signing setup`` passphrase SHA-256).
    link_id : int
        Link id written into outgoing signatures, 0-255.
    sign_outgoing : bool
        Sign the frames this endpoint emits.
    """

    required: bool = False
    secret_key: bytes | None = None
    link_id: int = 0
    sign_outgoing: bool = False

    def __post_init__(self) -> None:
        if (self.required or self.sign_outgoing) and (
                self.secret_key is None or len(self.secret_key) != 32):
            raise ValueError("MAVLink signing needs a 32-byte secret_key")
        if not 0 <= self.link_id <= 255:
            raise ValueError("signing link_id must be in 0..255")


@dataclasses.dataclass(frozen=True)
class HomeConfig:
    """WGS-84 position of the ENU origin: latitude, longitude (deg), altitude AMSL (m)."""

    lat_deg: float
    lon_deg: float
    alt_m: float


@dataclasses.dataclass(frozen=True)
class EndpointConfig:
    """Everything a :class:`vehicles.mav.endpoint.VehicleEndpoint` needs.

    Attributes
    ----------
    system_id, component_id : int
        MAVLink ids of the vehicle (1-255; component 1 = autopilot).
    profile : VehicleProfile
        What kind of vehicle it is (vehicles.mav.profile.PROFILES).
    home : HomeConfig
        Origin of the local frame on the globe.
    stream_rates_hz : Mapping[str, float]
        Message name -> default rate, Hz (0 disables).
    params : tuple of ParamSpec
        Parameter table (index order), MAV_SYS_ID included.
    signing : SigningConfig
        MAVLink 2 signing options.
    epoch_us : int
        Unix time, us, of sim time 0 (tlog stamps, signing timestamps).
    gravity_mps2 : float
        Gravitational acceleration, m/s^2.
    magnetic_field_gauss : tuple of float
        Earth field at home, gauss, world ENU, shape (3,) (HIGHRES_IMU magnetometer).
    """

    system_id: int
    component_id: int = 1
    profile: VehicleProfile = QUADROTOR
    home: HomeConfig = HomeConfig(35.0844, -106.6504, 1619.0)
    stream_rates_hz: Mapping[str, float] = dataclasses.field(default_factory=dict)
    params: tuple[ParamSpec, ...] = ()
    signing: SigningConfig = SigningConfig()
    epoch_us: int = DEFAULT_EPOCH_US
    gravity_mps2: float = 9.81
    magnetic_field_gauss: tuple[float, float, float] = (0.04, 0.23, -0.44)

    def __post_init__(self) -> None:
        if not 1 <= self.system_id <= 255 or not 1 <= self.component_id <= 255:
            raise ValueError("system_id and component_id must be in 1..255")
        for name, rate in self.stream_rates_hz.items():
            if not (math.isfinite(rate) and rate >= 0.0):
                raise ValueError(f"stream rate of {name} must be finite and >= 0")


@functools.cache
def _defaults() -> dict[str, Any]:
    """px4_defaults.toml, parsed once per process (every vehicle's and every scenario
    parameter check's endpoint configuration starts from it); shared, so only read."""
    text = importlib.resources.files("vehicles.mav").joinpath("px4_defaults.toml").read_text()
    return tomllib.loads(text)


def load_endpoint_config(system_id: int, vehicle_kind: str | VehicleProfile = "quadrotor",
                         overrides: Mapping[str, Any] | None = None,
                         airframe_limits: Mapping[str, float] | None = None) -> EndpointConfig:
    """EndpointConfig from px4_defaults.toml, updated by a scenario's TOML table.

    Parameters
    ----------
    system_id : int
        MAVLink system id of the vehicle.
    vehicle_kind : str or VehicleProfile
        A name in vehicles.mav.profile.PROFILES ("quadrotor", "rover"), or the profile.
    overrides : mapping, optional
        Parsed TOML with optional keys ``streams`` (name -> Hz), ``home`` (lat_deg,
        lon_deg, alt_m), ``params`` (name -> value), ``signing`` (required, secret_key_hex,
        link_id, sign_outgoing), ``epoch_us``, ``component_id``.
    airframe_limits : mapping, optional
        Parameter name -> the largest value the simulated airframe can follow (e.g.
        ``MPC_TILTMAX_AIR``: its attitude controller's tilt limit, deg). The parameter's
        range and default are capped there, so a larger value is refused (at start-up, or
        by PARAM_SET with a STATUSTEXT) instead of silently clipped by the physics.

    Returns
    -------
    EndpointConfig
    """
    overrides = dict(overrides or {})
    base = _defaults()
    profile = vehicle_profile(vehicle_kind)
    rates = {**base["streams"], **overrides.get("streams", {})}
    home = HomeConfig(**{**base["home"], **overrides.get("home", {})})
    specs = specs_from_toml(base["params"][profile.name])
    specs.insert(0, ParamSpec("MAV_SYS_ID", "INT32", float(system_id), 1.0, 255.0))
    values = overrides.get("params", {})
    known = [spec.name for spec in specs]
    for name in sorted(set(values) - set(known)):
        raise ParamError(f"params.{name}", f"unknown PX4 parameter{nearest(name, known)}")
    limits = dict(airframe_limits or {})
    specs = [dataclasses.replace(spec, maximum=min(spec.maximum, limits[spec.name]),
                                 default=min(spec.default, limits[spec.name]))
             if spec.name in limits else spec for spec in specs]
    for spec in specs:
        value = values.get(spec.name)
        if value is not None and not spec.minimum <= float(value) <= spec.maximum:
            why = " (the airframe's limit)" if spec.name in limits and spec.maximum == limits[spec.name] else ""
            raise ParamError(f"params.{spec.name}", f"{float(value):g} outside [{spec.minimum:g}, "
                             f"{spec.maximum:g}]{why}")
    specs = [dataclasses.replace(spec, default=float(values.get(spec.name, spec.default)))
             for spec in specs]
    sig = dict(overrides.get("signing", {}))
    key_hex = sig.pop("secret_key_hex", None)
    signing = SigningConfig(secret_key=bytes.fromhex(key_hex) if key_hex else None, **sig)
    return EndpointConfig(
        system_id=system_id, component_id=int(overrides.get("component_id", 1)),
        profile=profile, home=home, stream_rates_hz=rates, params=tuple(specs),
        signing=signing, epoch_us=int(overrides.get("epoch_us", DEFAULT_EPOCH_US)))
