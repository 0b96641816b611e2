"""What every vehicle participant declares in its scenario table: how many, named how,
with which MAVLink ids, starting where, with which physics overrides (bridge.params)."""

from __future__ import annotations

import dataclasses
import math
import typing
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from bridge.params import ParamError, param, parse_params
from bridge.participant import ParticipantContext
from vehicles.battery import BatteryFault, BatteryPacks, BatteryParams
from vehicles.mav.config import load_endpoint_config
from vehicles.params import check_position, substeps
from vehicles.realism import MODEL_NAMES, PROFILES, RealismParams, resolve
from bridge.timeseries import TimeSeriesWriter


@dataclasses.dataclass(frozen=True)
class Batch:
    """Identity of the vehicles one participant simulates.

    Attributes
    ----------
    names : list of str
        ``<name>`` for one vehicle, ``<name>-<i>`` for several.
    system_ids : list of int
        MAVLink system ids, counting up from the ``system_id`` parameter.
    positions : ndarray
        Start positions, m, ENU, shape (N, 3).
    yaw_rad : float
        Start heading, rad, ENU.
    """

    names: list[str]
    system_ids: list[int]
    positions: np.ndarray
    yaw_rad: float

    @property
    def count(self) -> int:
        return len(self.names)


MAVLINK_KEYS = ("streams", "home", "params", "signing", "epoch_us", "component_id")
MAX_BODIES = 1000  # bodies of one participant: each is a process's worth of state and a CSV


@dataclasses.dataclass(frozen=True)
class HomeTable:
    """``mavlink.home``: the WGS-84 position of the ENU origin (None: px4_defaults.toml's)."""

    lat_deg: float | None = param(None, unit="deg", ge=-90, le=90)
    lon_deg: float | None = param(None, unit="deg", ge=-180, le=180)
    alt_m: float | None = param(None, unit="m", ge=-500, le=10_000, doc="AMSL")


@dataclasses.dataclass(frozen=True)
class MavlinkTable:
    """The numbers of a vehicle's ``mavlink`` table, checked before the endpoint reads them
    (streams, params and signing are the endpoint's own checks)."""

    streams: dict = param(default_factory=dict)
    home: HomeTable = param(default_factory=HomeTable)
    params: dict = param(default_factory=dict)
    signing: dict = param(default_factory=dict)
    epoch_us: int | None = param(None, unit="us", ge=0, le=2**63 - 1, doc="Unix time of sim time 0")
    component_id: int | None = param(None, ge=1, le=255)


def body_names(name: str, count: int) -> list[str]:
    """``<name>`` for one vehicle, ``<name>-<i>`` for several."""
    return [name] if count == 1 else [f"{name}-{i}" for i in range(count)]


@dataclasses.dataclass(frozen=True)
class PlacementParams:
    """Where the bodies of one participant start (shared by every vehicle participant)."""

    count: int = param(1, ge=1, le=MAX_BODIES, doc="number of bodies; named <name> for one, <name>-<i> for several")
    position: tuple[float, float, float] = param(
        (0.0, 0.0, 0.0), unit="m", doc="start of the first body, ENU (z = 0: on the ground); "
        "the others 1 m apart along x")
    positions: tuple[tuple[float, float, float], ...] | None = param(
        None, unit="m", doc="start of every body, ENU (instead of position)")

    def __post_init__(self) -> None:
        if self.positions is not None and len(self.positions) != self.count:
            raise ValueError(f"positions has {len(self.positions)} entries for count = {self.count}")
        ground = self.ground_m()
        if self.positions is not None:
            for i, xyz in enumerate(self.positions):
                check_position(f"positions[{i}]", xyz, ground)
        else:  # the others 1 m apart along x
            check_position("position", self.position, ground)
            check_position("position", np.add(self.position, (self.count - 1, 0.0, 0.0)), ground)

    def ground_m(self) -> float:
        """Height of the ground the bodies start on or above, m (0 unless the physics moves it)."""
        return 0.0

    def start_positions(self) -> np.ndarray:
        """Start positions, m, ENU, shape (count, 3)."""
        if self.positions is not None:
            return np.asarray(self.positions, dtype=float)
        return np.asarray(self.position, float) + np.arange(self.count)[:, None] * np.array([1.0, 0.0, 0.0])


@dataclasses.dataclass(frozen=True)
class VehicleParams(PlacementParams):
    """What every MAVLink vehicle participant takes (quadrotor, rover)."""

    system_id: int = param(1, ge=1, le=255, doc="MAVLink system id of the first vehicle; the others count up")
    yaw_deg: float = param(0.0, unit="deg", ge=-360, le=360, doc="start heading, ENU (0 = east)")
    physics: dict = param(default_factory=dict, doc="overrides of the vehicle's physics parameters")
    mavlink: dict = param(default_factory=dict, keys=MAVLINK_KEYS,
                          doc="endpoint overrides: streams, home, params, signing, epoch_us, component_id")
    timeseries: bool = param(True, doc="write <name>.csv")
    realism: str = param("ideal", choices=tuple(PROFILES),
                         doc="noise and disturbance profile (docs/vehicles.md, Realism models)")
    realism_overrides: dict = param(default_factory=dict, keys=MODEL_NAMES,
                                    doc="single model fields over the profile, e.g. wind.mean_m_s")
    battery: BatteryParams | None = param(None, doc="model each vehicle's battery (vehicles.battery); "
                                          "absent: none, SYS_STATUS reports it unknown")
    faults: tuple[BatteryFault, ...] = param((), doc="battery cuts at bus times (needs battery)")

    physics_table: typing.ClassVar[type | None] = None  # what `physics` may set (vehicles.params)
    vehicle_kind: typing.ClassVar[str] = ""  # its vehicles.mav.profile name

    def __post_init__(self) -> None:
        if self.physics_table is not None:  # types and bounds first: the ground height is one
            parse_params(self.physics_table, self.physics, "physics")
        super().__post_init__()
        if self.system_id + self.count - 1 > 255:
            raise ValueError(f"system ids {self.system_id}..{self.system_id + self.count - 1} exceed 255")
        parse_params(MavlinkTable, self.mavlink, "mavlink")
        if self.vehicle_kind:  # the endpoint's own checks (PX4 parameter names, signing), before step 0
            try:
                load_endpoint_config(self.system_id, self.vehicle_kind, self.mavlink, self.airframe_limits())
            except ParamError as exc:
                raise ParamError(f"mavlink.{exc.path}", exc.reason) from None
            except (ValueError, TypeError, KeyError) as exc:
                raise ParamError("mavlink", str(exc)) from None
        self.realism_params()  # an unknown model or field is refused here, before step 0
        if self.faults and self.battery is None:
            raise ParamError("faults", "a battery fault needs a modelled battery: add a battery table "
                             "(battery = {} for the defaults)")

    def physics_params(self):
        """The vehicle's physics parameters with the scenario's ``physics`` table applied."""
        raise NotImplementedError

    def check_step(self, step_us: int) -> None:
        """Refuse a bus step the physics, the mocap rate or the command latency cannot divide
        (bridge.scenario.check_parameters calls it before step 0)."""
        substeps(step_us * 1e-6, self.physics_params().physics_rate_hz)
        realism = self.realism_params()
        realism.mocap.steps_per_sample(step_us)
        realism.command_latency.line(step_us)

    def airframe_limits(self) -> dict[str, float]:
        """PX4 parameter -> the largest value this vehicle's physics can follow
        (``vehicles.mav.config.load_endpoint_config``); none by default."""
        return {}

    def realism_params(self) -> RealismParams:
        """The realism profile with the overrides applied (vehicles.realism.resolve)."""
        return resolve(self.realism, self.realism_overrides)

    def provides(self, name: str) -> dict[str, set]:
        return {"body": set(body_names(name, self.count)),
                "system_id": set(range(self.system_id, self.system_id + self.count))}


def battery_packs(context: ParticipantContext, names: Sequence[str], cells: float) -> BatteryPacks | None:
    """The participant's battery packs (vehicles.battery) of ``cells`` in series unless its
    table says (the vehicles' BAT1_N_CELLS), or None when it models none."""
    p = context.params
    return None if p.battery is None else BatteryPacks(p.battery, int(cells), names, p.faults)


def read_batch(context: ParticipantContext) -> Batch:
    """The :class:`Batch` of a participant's declared :class:`VehicleParams`."""
    p = context.params
    return Batch(body_names(context.name, p.count), list(range(p.system_id, p.system_id + p.count)),
                 p.start_positions(), math.radians(p.yaw_deg))


def with_overrides(params, overrides: dict | None):
    """Physics parameters with the scenario's ``physics`` table applied.

    A TOML list given for an array field (``k_omega = [0.17, 0.17, 0.17]``) becomes an
    ndarray of that field's dtype, as the field is documented.
    """
    if not overrides:
        return params
    arrays = {name: np.asarray(value, dtype=getattr(params, name).dtype) for name, value in overrides.items()
              if isinstance(getattr(params, name, None), np.ndarray)}
    return dataclasses.replace(params, **{**overrides, **arrays})


def open_series(context: ParticipantContext, names: Sequence[str], record: type):
    """One CSV time series of ``record`` (vehicles.records) per vehicle, or None when ``timeseries = false``."""
    if not context.params.timeseries:
        return None
    out = Path(context.out_dir)
    return [TimeSeriesWriter(out / f"{name}.csv", record) for name in names]
