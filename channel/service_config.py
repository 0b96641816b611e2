"""Parameters of the channel service, as data: parsed once from the scenario params.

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
    shadowing = "iid"                # iid | temporal | spatial | frozen, (3.18)
    shadowing_tau_s = 1.0            # temporal correlation time, s
    shadowing_decorrelation_m = 1.0  # spatial decorrelation distance, m
    rf_rate_bps = 250e3              # ZigBee / IEEE 802.15.4 top rate, Section 4.2.5
    rf_loss_probability = 0.0        # loss of unreliable RF payloads per hop
    queue_limit_bytes = 64e6         # per node and medium
    ttl_steps = 500                  # steps a payload may wait without a route (omit: forever)
    [participants.params.optical]
    preset = "optical_table_4_1"     # Table 4.1
    min_bit_rate_bps = 10e6          # B_min, Section 4.2.5: a link exists at or above it
    max_bit_rate_bps = inf           # transceiver cap on the (4.9) rate
    max_pointing_error_deg = 25.0    # phi_max of the connectivity cone, Section 4.2.5
    mtu_bytes = 1500                 # packet size for the loss of unreliable payloads
    nodes = { quad = "gimbal", sensor = "up" }   # gimbal | down | up | auto
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from channel.params import AntennaParams, OpticalParams, RfParams, load_antenna, load_optical, load_rf

SHADOWING_MODES = ("iid", "temporal", "spatial", "frozen")
OPTICAL_MODES = ("gimbal", "down", "up", "auto")
_TOP = {"nodes", "rf", "rf_overrides", "antenna", "antenna_overrides", "omni", "shadowing",
        "shadowing_tau_s", "shadowing_decorrelation_m", "rf_rate_bps", "rf_loss_probability",
        "queue_limit_bytes", "ttl_steps", "optical"}
_OPTICAL = {"preset", "overrides", "min_bit_rate_bps", "max_bit_rate_bps",
            "max_pointing_error_deg", "mtu_bytes", "nodes"}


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
    """

    params: OpticalParams
    modes: dict[str, str]
    min_bit_rate_bps: float = 10e6
    max_bit_rate_bps: float = math.inf
    max_pointing_error_deg: float = 25.0
    mtu_bytes: int = 1500


@dataclass(frozen=True)
class ServiceConfig:
    """Validated channel-service parameters (see the module docstring for the keys)."""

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
    ttl_steps: int | None = 500
    optical: OpticalConfig | None = None
    index: dict[str, int] = field(default_factory=dict)

    @classmethod
    def from_params(cls, params: dict[str, Any]) -> ServiceConfig:
        """Build from scenario params; every mistake raises ValueError naming the key."""
        unknown = set(params) - _TOP
        if unknown:
            raise ValueError(f"channel service: unknown params {sorted(unknown)} (allowed: {sorted(_TOP)})")
        nodes = tuple(str(n) for n in params.get("nodes", ()))
        if not nodes:
            raise ValueError("channel service: params.nodes must list the radio-carrying bodies")
        if len(set(nodes)) != len(nodes):
            raise ValueError("channel service: params.nodes has duplicates")
        omni = frozenset(params.get("omni", ()))
        if not omni <= set(nodes):
            raise ValueError(f"channel service: omni names {sorted(omni - set(nodes))} are not nodes")
        shadowing = params.get("shadowing", "iid")
        if shadowing not in SHADOWING_MODES:
            raise ValueError(f"channel service: shadowing must be one of {SHADOWING_MODES}")
        ttl = params.get("ttl_steps", 500)
        rf_rate = float(params.get("rf_rate_bps", 250e3))
        loss = float(params.get("rf_loss_probability", 0.0))
        if rf_rate <= 0.0 or not 0.0 <= loss <= 1.0:
            raise ValueError("channel service: rf_rate_bps must be > 0 and rf_loss_probability in [0, 1]")
        return cls(
            nodes=nodes,
            rf=load_rf(params.get("rf", "rf_table_3_1"), **params.get("rf_overrides", {})),
            antenna=load_antenna(params.get("antenna", "antenna_fig_3_4"),
                                 **params.get("antenna_overrides", {})),
            omni=omni,
            shadowing=shadowing,
            shadowing_tau_s=float(params.get("shadowing_tau_s", 1.0)),
            shadowing_decorrelation_m=float(params.get("shadowing_decorrelation_m", 1.0)),
            rf_rate_bps=rf_rate,
            rf_loss_probability=loss,
            queue_limit_bytes=float(params.get("queue_limit_bytes", 64e6)),
            ttl_steps=None if ttl is None else int(ttl),
            optical=_optical(params.get("optical"), nodes),
            index={n: i for i, n in enumerate(nodes)},
        )


def _optical(table: dict[str, Any] | None, nodes: tuple[str, ...]) -> OpticalConfig | None:
    if table is None:
        return None
    unknown = set(table) - _OPTICAL
    if unknown:
        raise ValueError(f"channel service: unknown optical params {sorted(unknown)}")
    modes = {str(k): str(v) for k, v in table.get("nodes", {}).items()}
    bad_nodes = set(modes) - set(nodes)
    if bad_nodes:
        raise ValueError(f"channel service: optical nodes {sorted(bad_nodes)} are not in params.nodes")
    bad_modes = {m for m in modes.values() if m not in OPTICAL_MODES}
    if bad_modes:
        raise ValueError(f"channel service: optical modes {sorted(bad_modes)}; use {OPTICAL_MODES}")
    b_min = float(table.get("min_bit_rate_bps", 10e6))
    b_max = float(table.get("max_bit_rate_bps", math.inf))
    if not 0.0 < b_min <= b_max:
        raise ValueError("channel service: need 0 < min_bit_rate_bps <= max_bit_rate_bps")
    return OpticalConfig(
        params=load_optical(table.get("preset", "optical_table_4_1"), **table.get("overrides", {})),
        modes=modes,
        min_bit_rate_bps=b_min,
        max_bit_rate_bps=b_max,
        max_pointing_error_deg=float(table.get("max_pointing_error_deg", 25.0)),
        mtu_bytes=int(table.get("mtu_bytes", 1500)),
    )
