"""Channel parameters as data: frozen dataclasses loaded from the TOML presets.

Each preset in ``channel/presets/`` names the dissertation table beside every value:
``rf_table_3_1`` and ``rf_table_4_3`` (Tables 3.1, 4.3/4.4), ``optical_table_4_1`` and
``optical_table_4_3`` (Tables 4.1, 4.3) and ``antenna_fig_3_4`` (Fig. 3.4).
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any, TypeVar

SPEED_OF_LIGHT_M_PER_S = 299_792_458.0
ELECTRON_CHARGE_C = 1.602176634e-19

T = TypeVar("T")


@dataclass(frozen=True)
class RfParams:
    """Log-distance RF link, (3.16)-(3.18) and (4.35)-(4.36).

    Attributes
    ----------
    tx_power_dbw : transmitted power p_TX, dBW (dB re 1 W; the dissertation's "dB").
    frequency_hz : carrier frequency f, Hz.
    path_loss_exponent : alpha of (3.16), kappa of (4.35), dimensionless.
    reference_distance_m : close-in distance d_o, m.
    shadowing_sigma_db : standard deviation of chi in (3.18), dB.
    rss_threshold_db : link threshold v of (3.22), dBW.
    vicinity_m : vicinity range delta of (3.15), m (``inf`` for everyone).
    omni_gain_db : gain of an omnidirectional antenna, dBi (0 means G = 1).
    """

    tx_power_dbw: float
    frequency_hz: float
    path_loss_exponent: float
    reference_distance_m: float
    shadowing_sigma_db: float
    rss_threshold_db: float
    vicinity_m: float = math.inf
    omni_gain_db: float = 0.0

    @property
    def wavelength_m(self) -> float:
        """Wavelength lambda = c / f, m."""
        return SPEED_OF_LIGHT_M_PER_S / self.frequency_hz


@dataclass(frozen=True)
class AntennaParams:
    """Four directional arm antennas of a quadrotor, Fig. 3.4.

    Attributes
    ----------
    arm_length_m : distance of each antenna from the body origin, m.
    arm_azimuths_deg : azimuth of each arm in the body x-y plane, deg, length 4.
    main_lobe_deg : half-power beamwidth of the main lobe, deg.
    max_attenuation_db : floor of the pattern (side and back lobes), dB below peak.
    """

    arm_length_m: float
    arm_azimuths_deg: tuple[float, ...]
    main_lobe_deg: float
    max_attenuation_db: float


@dataclass(frozen=True)
class OpticalParams:
    """IM/DD line-of-sight optical link, (4.1)-(4.10).

    Attributes
    ----------
    tx_power_w : average transmitted optical power P, W.
    half_power_angle_deg : source half-angle at half power Phi_1/2, deg.
    area_m2 : detector active area A, m^2.
    fov_half_angle_deg : receiver half-angle field of view Psi_c, deg.
    refractive_index : concentrator internal refractive index n.
    responsivity_a_per_w : photodiode responsivity R, A/W.
    ambient_irradiance_w_per_nm_m2 : ambient spectral irradiance p_n, W/(nm m^2).
    filter_bandwidth_nm : optical filter bandwidth Delta lambda, nm.
    filter_transmission : filter peak transmission T_0.
    ber : target bit-error rate for (4.9)-(4.10).
    """

    tx_power_w: float
    half_power_angle_deg: float
    area_m2: float
    fov_half_angle_deg: float
    refractive_index: float
    responsivity_a_per_w: float
    ambient_irradiance_w_per_nm_m2: float
    filter_bandwidth_nm: float
    filter_transmission: float
    ber: float = 1e-4


def _read_preset(name_or_path: str | Path) -> dict[str, Any]:
    path = Path(name_or_path)
    if path.suffix == ".toml" and path.exists():
        with path.open("rb") as stream:
            return tomllib.load(stream)
    name = str(name_or_path).removesuffix(".toml")
    resource = resources.files("channel.presets").joinpath(f"{name}.toml")
    if not resource.is_file():
        raise FileNotFoundError(f"no channel preset named {name!r} (and no such file)")
    return tomllib.loads(resource.read_text(encoding="utf-8"))


def _build(cls: type[T], data: dict[str, Any], source: str) -> T:
    fields = {f.name for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    unknown = set(data) - fields
    if unknown:
        raise ValueError(f"{source}: unknown {cls.__name__} keys {sorted(unknown)}")
    values = {k: tuple(v) if isinstance(v, list) else v for k, v in data.items()}
    return cls(**values)


def load_rf(name_or_path: str | Path = "rf_table_3_1", **overrides: Any) -> RfParams:
    """Load :class:`RfParams` from a preset name or TOML file, then apply overrides."""
    return _build(RfParams, {**_read_preset(name_or_path), **overrides}, str(name_or_path))


def load_antenna(name_or_path: str | Path = "antenna_fig_3_4", **overrides: Any) -> AntennaParams:
    """Load :class:`AntennaParams` from a preset name or TOML file, then apply overrides."""
    return _build(AntennaParams, {**_read_preset(name_or_path), **overrides}, str(name_or_path))


def load_optical(name_or_path: str | Path = "optical_table_4_1", **overrides: Any) -> OpticalParams:
    """Load :class:`OpticalParams` from a preset name or TOML file, then apply overrides."""
    return _build(OpticalParams, {**_read_preset(name_or_path), **overrides}, str(name_or_path))
