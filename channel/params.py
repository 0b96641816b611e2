"""Channel parameters as data: frozen dataclasses loaded from the TOML presets.

Each preset in ``channel/presets/`` names the dissertation table beside every value:
``rf_table_3_1`` and ``rf_table_4_3`` (Tables 3.1, 4.3/4.4), ``optical_table_4_1`` and
``optical_table_4_3`` (Tables 4.1, 4.3) and ``antenna_fig_3_4`` (Fig. 3.4). The fields
are declared with :func:`bridge.params.param` (unit, bounds, the dissertation's symbol), so
a preset or an override of the wrong type or out of range is refused by key.
"""

from __future__ import annotations

import functools
import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from bridge.params import nearest, param, parse_params

SPEED_OF_LIGHT_M_PER_S = 299_792_458.0
ELECTRON_CHARGE_C = 1.602176634e-19

T = TypeVar("T")
ANTENNA_NORMALISATIONS = ("peak", "lossless")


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
    vicinity_horizontal : measure the vicinity distance of (3.15) in the x-y plane (the
        circles of Figs. 3.5-3.7) instead of in 3-D.
    vicinity_gates_links : an edge of (3.22) also needs each end in the other's vicinity
        (3.15), not only RSS >= v (the disconnections of Sec. 3.2.5 / Fig. 3.7).
    omni_gain_db : gain of an omnidirectional antenna, dBi (0 means G = 1).
    cutoff_sigmas : k of the sensitivity cutoff (decision 22, :mod:`channel.cutoff`): node
        pairs too far apart to reach v with peak gains and chi = k sigma are not evaluated
        (no link, ``-inf`` RSS); ``inf`` (the default): every pair is evaluated.
    """

    tx_power_dbw: float = param(unit="dBW", symbol="p_TX (3.16), Table 3.1")
    frequency_hz: float = param(unit="Hz", gt=0, symbol="f, Table 3.1")
    path_loss_exponent: float = param(gt=0, symbol="alpha (3.16) / kappa (4.35)")
    reference_distance_m: float = param(unit="m", gt=0, symbol="d_o (3.16)")
    shadowing_sigma_db: float = param(unit="dB", ge=0, symbol="sigma of chi (3.18)")
    rss_threshold_db: float = param(unit="dBW", symbol="v (3.22)")
    vicinity_m: float = param(math.inf, unit="m", gt=0, allow_inf=True, symbol="delta (3.15)")
    vicinity_horizontal: bool = param(False, doc="vicinity distance in the x-y plane, not 3-D")
    vicinity_gates_links: bool = param(False, symbol="(3.15) in (3.22)",
                                       doc="an edge also needs both ends in each other's vicinity")
    omni_gain_db: float = param(0.0, unit="dBi", symbol="G, Section 3.2.1")
    cutoff_sigmas: float = param(math.inf, ge=0, allow_inf=True, symbol="k, decision 22",
                                 doc="evaluate only pairs that can reach v with peak gains and "
                                 "k sigma of shadowing; inf: every pair")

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
    normalisation : ``"peak"``: peak gain 0 dBi (G <= 1, Section 3.2.1; the antenna then
        radiates only the pattern's mean gain, -12.1 dB of its input for Fig. 3.4);
        ``"lossless"``: the pattern scaled so it radiates all its input power (peak gain =
        directivity, :attr:`peak_gain_dbi`).
    """

    arm_length_m: float = param(unit="m", ge=0, symbol="arm, Fig. 3.4 / Table 4.4")
    arm_azimuths_deg: tuple[float, float, float, float] = param(unit="deg", symbol="Fig. 3.4(a)")
    main_lobe_deg: float = param(unit="deg", gt=0, le=180, symbol="main lobe, Fig. 3.4(b)")
    max_attenuation_db: float = param(unit="dB", ge=0, doc="side/back-lobe floor below peak")
    normalisation: str = param("peak", choices=ANTENNA_NORMALISATIONS,
                               doc="peak: peak gain 0 dBi (G <= 1); lossless: peak = directivity")

    @property
    def peak_gain_dbi(self) -> float:
        """Gain at boresight, dBi: 0 (``"peak"``) or the pattern's directivity (``"lossless"``)."""
        if self.normalisation == "peak":
            return 0.0
        return pattern_directivity_db(self.main_lobe_deg, self.max_attenuation_db)


@functools.cache
def pattern_directivity_db(main_lobe_deg: float, max_attenuation_db: float) -> float:
    """Directivity of the arm-antenna pattern, dBi: -10 log10 of its mean gain over the sphere.

    The pattern ``-min(12 (theta / theta_3dB)^2, A_m)`` (peak 0 dB, circularly symmetric
    about boresight) integrated over theta with the sin(theta) weight; 12.15 dBi for the
    45 deg lobe and 20 dB floor of Fig. 3.4 (Kraus's 41253 / theta^2 gives 13.1 dBi).
    """
    theta = np.linspace(0.0, np.pi, 20001)
    attenuation = np.minimum(12.0 * (theta / np.deg2rad(main_lobe_deg)) ** 2, max_attenuation_db)
    mean_gain = np.trapezoid(10.0 ** (-attenuation / 10.0) * np.sin(theta), theta) / 2.0
    return float(-10.0 * np.log10(mean_gain))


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

    tx_power_w: float = param(unit="W", gt=0, symbol="P, Table 4.1")
    half_power_angle_deg: float = param(unit="deg", gt=0, lt=90, symbol="Phi_1/2 (4.1)")
    area_m2: float = param(unit="m^2", gt=0, symbol="A (4.2)")
    fov_half_angle_deg: float = param(unit="deg", gt=0, lt=90, symbol="Psi_c (4.3)")
    refractive_index: float = param(ge=1, symbol="n (4.3)")
    responsivity_a_per_w: float = param(unit="A/W", gt=0, symbol="R (4.5)")
    ambient_irradiance_w_per_nm_m2: float = param(unit="W/(nm m^2)", ge=0, symbol="p_n (4.6)")
    filter_bandwidth_nm: float = param(unit="nm", gt=0, symbol="Delta lambda (4.6)")
    filter_transmission: float = param(gt=0, le=1, symbol="T_0 (4.6)")
    ber: float = param(1e-4, gt=0, lt=0.5, symbol="BER (4.9)-(4.10)")


def preset_names() -> list[str]:
    """Names of the bundled presets (``channel/presets/*.toml``)."""
    folder = resources.files("channel.presets")
    return sorted(p.name.removesuffix(".toml") for p in folder.iterdir() if p.name.endswith(".toml"))


def _read_preset(name_or_path: str | Path) -> dict[str, Any]:
    path = Path(name_or_path)
    if path.suffix == ".toml" and path.exists():
        with path.open("rb") as stream:
            return tomllib.load(stream)
    name = str(name_or_path).removesuffix(".toml")
    resource = resources.files("channel.presets").joinpath(f"{name}.toml")
    if not resource.is_file():
        raise FileNotFoundError(f"no channel preset named {name!r} (and no such file)"
                                + nearest(name, preset_names()))
    return tomllib.loads(resource.read_text(encoding="utf-8"))


def load(cls: type[T], name_or_path: str | Path, overrides: Mapping[str, Any] | None = None,
         where: str = "overrides") -> T:
    """Load ``cls`` from a preset name or TOML file, then apply ``overrides``.

    Raises
    ------
    FileNotFoundError
        No such preset or file (with the nearest preset name).
    bridge.params.ParamError
        A value of the preset (path ``<preset>.<key>``) or of ``overrides`` (path
        ``<where>.<key>``) of the wrong type or out of range, or an unknown key.
    """
    raw = _read_preset(name_or_path)
    params = parse_params(cls, raw, str(name_or_path))
    if overrides:
        params = parse_params(cls, {**raw, **overrides}, where)  # the preset alone parsed
    return params


def load_rf(name_or_path: str | Path = "rf_table_3_1", **overrides: Any) -> RfParams:
    """Load :class:`RfParams` from a preset name or TOML file, then apply overrides."""
    return load(RfParams, name_or_path, overrides)


def load_antenna(name_or_path: str | Path = "antenna_fig_3_4", **overrides: Any) -> AntennaParams:
    """Load :class:`AntennaParams` from a preset name or TOML file, then apply overrides."""
    return load(AntennaParams, name_or_path, overrides)


def load_optical(name_or_path: str | Path = "optical_table_4_1", **overrides: Any) -> OpticalParams:
    """Load :class:`OpticalParams` from a preset name or TOML file, then apply overrides."""
    return load(OpticalParams, name_or_path, overrides)
