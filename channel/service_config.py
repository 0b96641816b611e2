"""Parameters of the channel service: declared once (:class:`Params`), resolved once.

Scenario entry (every key but ``nodes`` optional)::

    [[participants]]
    name = "channel"
    module = "channel.service"
    [participants.params]
    nodes = ["a", "relay", "b"]      # bodies carrying a radio, in index order
    rf = "rf_table_3_1"              # preset name or TOML path (Table 3.1)
    rf_overrides = { shadowing_sigma_db = 0.0 }
    antenna = "antenna_fig_3_4"      # Fig. 3.4
    omni = []                        # quadrotors given one omni antenna instead of four
    vicinity = { relay = inf }       # delta_{n_i} (3.15) per node, m (default: the preset's)
    shadowing = "iid"                # iid | temporal | spatial | frozen, (3.18)
    shadowing_tau_s = 1.0            # temporal correlation time, s
    shadowing_decorrelation_m = 1.0  # spatial decorrelation distance, m
    rf_rate_bps = 250e3              # ZigBee / IEEE 802.15.4 top rate, Section 4.2.5
    rf_loss_probability = 0.0        # loss of unreliable RF payloads per hop
    queue_limit_bytes = 64e6         # per node and medium
    ttl_steps = 500                  # steps a payload may wait without a route
    [participants.params.optical]
    preset = "optical_table_4_1"     # Table 4.1
    min_bit_rate_bps = 10e6          # B_min, Section 4.2.5: a link exists at or above it
    max_bit_rate_bps = inf           # transceiver cap on the (4.9) rate
    max_pointing_error_deg = 25.0    # phi_max of the connectivity cone, Section 4.2.5
    mtu_bytes = 1500                 # packet size for the loss of unreliable payloads
    nodes = { quad = "gimbal", sensor = "up" }   # gimbal | down | up | auto

The SDK parses the table into :class:`Params` before step 0 (every key, type, range and
node name checked, presets loaded); the service resolves it into a :class:`ServiceConfig`
(presets loaded into :mod:`channel.params` dataclasses, node indices).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from bridge.params import ParamError, nearest, param
from channel.params import AntennaParams, OpticalParams, RfParams, load

SHADOWING_MODES = ("iid", "temporal", "spatial", "frozen")
OPTICAL_MODES = ("gimbal", "down", "up", "auto")


def _field_names(cls: type) -> tuple[str, ...]:
    return tuple(f.name for f in dataclasses.fields(cls))


def _load(cls: type, preset: str, key: str, overrides: dict[str, Any], overrides_key: str) -> Any:
    """The preset ``preset`` with ``overrides``; a mistake is a ParamError naming the key."""
    try:
        return load(cls, preset, overrides, overrides_key)
    except OSError as exc:
        raise ParamError(key, str(exc)) from None
    except ParamError as exc:
        if exc.path.startswith(f"{overrides_key}."):
            raise
        inside = exc.path.removeprefix(f"{preset}.")  # a value in the preset file
        raise ParamError(key, f"{preset}: {inside}: {exc.reason}") from None


@dataclass(frozen=True)
class OpticalTable:
    """``[participants.params.optical]``: the optical transceivers of the run, (4.1)-(4.11)."""

    preset: str = param("optical_table_4_1", doc="optical preset name or TOML path",
                        symbol="Table 4.1 / 4.3")
    overrides: dict = param(default_factory=dict, keys=_field_names(OpticalParams),
                            doc="values replacing the preset's (OpticalParams fields)")
    min_bit_rate_bps: float = param(10e6, unit="bit/s", gt=0, symbol="B_min, Section 4.2.5",
                                    doc="a link carries payloads when (4.9) reaches it")
    max_bit_rate_bps: float = param(math.inf, unit="bit/s", gt=0, allow_inf=True,
                                    doc="transceiver cap on the (4.9) rate")
    max_pointing_error_deg: float = param(25.0, unit="deg", ge=0, lt=90,
                                          symbol="phi_max (4.10)-(4.11)",
                                          doc="pointing error of the connectivity cone")
    mtu_bytes: int = param(1500, unit="B", ge=1,
                           doc="packet size of the packet error rate of unreliable payloads")
    strength_noise_sigma_db: float = param(0.0, unit="dB", ge=0, symbol="sigma of zeta (4.37)",
                                           doc="std of the Gaussian background term added to the "
                                           "reported signal strength, iid per pair and step")
    nodes: dict = param(default_factory=dict,
                        doc="transceiver mode per optical node: " + " | ".join(OPTICAL_MODES))

    def __post_init__(self) -> None:
        for node, mode in self.nodes.items():
            if mode not in OPTICAL_MODES:
                hint = nearest(mode, OPTICAL_MODES) if isinstance(mode, str) else ""
                raise ParamError(f"nodes.{node}", f"must be one of {', '.join(OPTICAL_MODES)}, "
                                 f"got {mode!r}{hint}")
        if self.min_bit_rate_bps > self.max_bit_rate_bps:
            raise ParamError("min_bit_rate_bps", f"{self.min_bit_rate_bps:g} exceeds "
                             f"max_bit_rate_bps ({self.max_bit_rate_bps:g})")
        _load(OpticalParams, self.preset, "preset", self.overrides, "overrides")


@dataclass(frozen=True)
class Params:
    """``[participants.params]`` of the channel service (see the module docstring)."""

    nodes: tuple[str, ...] = param(ref="body", doc="bodies carrying a radio, in index order")
    rf: str = param("rf_table_3_1", doc="RF preset (rf_table_3_1, rf_table_4_3) or TOML path",
                    symbol="Table 3.1 / Tables 4.3-4.4")
    rf_overrides: dict = param(default_factory=dict, keys=_field_names(RfParams),
                               doc="values replacing the preset's (RfParams fields)")
    antenna: str = param("antenna_fig_3_4", doc="arm-antenna preset or TOML path", symbol="Fig. 3.4")
    antenna_overrides: dict = param(default_factory=dict, keys=_field_names(AntennaParams),
                                    doc="values replacing the preset's (AntennaParams fields)")
    omni: tuple[str, ...] = param((), doc="quadrotor nodes given one omni antenna instead of four")
    vicinity: dict = param(default_factory=dict, unit="m", symbol="delta_{n_i} (3.15)",
                           doc="vicinity range per node, replacing the RF preset's vicinity_m")
    shadowing: str = param("iid", choices=SHADOWING_MODES, symbol="chi (3.18)",
                           doc="step-to-step correlation of the shadowing")
    shadowing_tau_s: float = param(1.0, unit="s", ge=0, symbol="tau",
                                   doc="temporal correlation time, rho = exp(-dt / tau)")
    shadowing_decorrelation_m: float = param(1.0, unit="m", gt=0, symbol="d_corr",
                                             doc="spatial decorrelation distance (Gudmundson)")
    rf_rate_bps: float = param(250e3, unit="bit/s", gt=0, symbol="Section 4.2.5",
                               doc="payload rate of an RF link (IEEE 802.15.4 top rate)")
    rf_loss_probability: float = param(0.0, ge=0, le=1, doc="loss of unreliable RF payloads per hop")
    queue_limit_bytes: float = param(64e6, unit="B", gt=0, doc="payload queue per node and medium")
    ttl_steps: int = param(500, ge=0, doc="steps a payload may wait without a route")
    optical: OpticalTable | None = param(None, doc="optical transceivers (none: RF only)")

    def __post_init__(self) -> None:
        if not self.nodes:
            raise ParamError("nodes", "must list the radio-carrying bodies")
        for i, name in enumerate(self.nodes):
            if name in self.nodes[:i]:
                raise ParamError(f"nodes[{i}]", f"{name!r} is listed twice")
        names = [(f"omni[{i}]", n) for i, n in enumerate(self.omni)]
        names += [(f"optical.nodes.{n}", n) for n in (self.optical.nodes if self.optical else ())]
        names += [(f"vicinity.{n}", n) for n in self.vicinity]
        for node, value in self.vicinity.items():
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0:
                raise ParamError(f"vicinity.{node}", f"must be a number > 0 (m), got {value!r}")
        for key, name in names:
            if name not in self.nodes:
                raise ParamError(key, f"{name!r} is not one of nodes{nearest(name, self.nodes)}")
        _load(RfParams, self.rf, "rf", self.rf_overrides, "rf_overrides")
        _load(AntennaParams, self.antenna, "antenna", self.antenna_overrides, "antenna_overrides")


@dataclass(frozen=True)
class OpticalConfig:
    """Optical transceivers of the run, (4.1)-(4.11).

    Attributes
    ----------
    params : link parameters (Table 4.1 or 4.3).
    modes : transceiver mode per optical node: ``"gimbal"`` (pointed by the mission's
        ``mission/<node>/gimbal``), ``"down"``/``"up"`` (body-fixed, (4.37)) or ``"auto"``
        (down on a quadrotor, up on a ground node).
    min_bit_rate_bps : B_min, bit/s: the link carries payloads when (4.9) reaches it.
    max_bit_rate_bps : cap of the payload rate, bit/s.
    max_pointing_error_deg : phi_max of the connectivity cone (4.10)-(4.11), deg.
    mtu_bytes : packet size of the packet error rate of unreliable payloads, bytes.
    strength_noise_sigma_db : sigma of zeta in (4.37), dB: noise on the reported signal
        strength only (the SNR (4.8) and the bit rate (4.9) have their own noise model).
    """

    params: OpticalParams
    modes: dict[str, str]
    min_bit_rate_bps: float = 10e6
    max_bit_rate_bps: float = math.inf
    max_pointing_error_deg: float = 25.0
    mtu_bytes: int = 1500
    strength_noise_sigma_db: float = 0.0


@dataclass(frozen=True)
class ServiceConfig:
    """The channel service's parameters resolved: presets loaded, nodes indexed."""

    nodes: tuple[str, ...]
    rf: RfParams
    antenna: AntennaParams
    omni: frozenset[str] = frozenset()
    shadowing: str = "iid"
    shadowing_tau_s: float = 1.0
    shadowing_decorrelation_m: float = 1.0
    rf_rate_bps: float = 250e3
    rf_loss_probability: float = 0.0
    queue_limit_bytes: float = 64e6
    ttl_steps: int = 500
    optical: OpticalConfig | None = None
    index: dict[str, int] = field(default_factory=dict)
    vicinity_m: np.ndarray | None = None
    """delta_{n_i} of (3.15) per node, m, shape (N,); None: the preset's for every node."""

    @classmethod
    def from_params(cls, params: Params) -> ServiceConfig:
        """Resolve the parsed (and so already validated) :class:`Params`."""
        oc = params.optical
        optical = None if oc is None else OpticalConfig(
            params=load(OpticalParams, oc.preset, oc.overrides),
            modes=dict(oc.nodes),
            min_bit_rate_bps=oc.min_bit_rate_bps,
            max_bit_rate_bps=oc.max_bit_rate_bps,
            max_pointing_error_deg=oc.max_pointing_error_deg,
            mtu_bytes=oc.mtu_bytes,
            strength_noise_sigma_db=oc.strength_noise_sigma_db,
        )
        rf = load(RfParams, params.rf, params.rf_overrides)
        return cls(
            nodes=params.nodes,
            rf=rf,
            antenna=load(AntennaParams, params.antenna, params.antenna_overrides),
            omni=frozenset(params.omni),
            shadowing=params.shadowing,
            shadowing_tau_s=params.shadowing_tau_s,
            shadowing_decorrelation_m=params.shadowing_decorrelation_m,
            rf_rate_bps=params.rf_rate_bps,
            rf_loss_probability=params.rf_loss_probability,
            queue_limit_bytes=params.queue_limit_bytes,
            ttl_steps=params.ttl_steps,
            optical=optical,
            index={n: i for i, n in enumerate(params.nodes)},
            vicinity_m=None if not params.vicinity else np.array(
                [float(params.vicinity.get(n, rf.vicinity_m)) for n in params.nodes]),
        )
