"""Scenario parameters of the optical tracking mission (``mission.datamule.tracking_mission``).

Every value names its source (Table 4.2, Sec. 4.2.5) or the decision in docs/datamule.md
that departs from the printed algorithm.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from bridge.params import ParamError, param
from channel.cone import connectivity_cone
from channel.params import OpticalParams, load
from mission.datamule.tracking import inner_cone

SQRT_HALF = math.sqrt(0.5)


@dataclass(frozen=True)
class Params:
    """Scenario parameters of the tracking mission (docs/datamule.md has every choice)."""

    tx: str = param(ref="body", doc="the quadrotor carrying the optical transmitter")
    system_id: int = param(ref="system_id", doc="its MAVLink system id")
    rx: str = param(ref="body", doc="the ground receiver")
    speed_m_s: float = param(12.0, unit="m/s", gt=0, symbol="v (4.12)",
                             doc="the receiver's constant speed the filter and v_ref assume")
    sigma_r_m: float = param(SQRT_HALF, unit="m", gt=0, symbol="sigma_r, Table 4.2", doc="range noise")
    sigma_b_rad: float = param(SQRT_HALF, unit="rad", gt=0, symbol="sigma_b, Table 4.2", doc="bearing noise")
    sigma_omega_rad_s: float = param(SQRT_HALF, unit="rad/s", gt=0, symbol="sigma_omega, Table 4.2",
                                     doc="turn-rate noise")
    particles: int = param(2000, ge=10, symbol="N, Table 4.2", doc="number of particles")
    threshold_fraction: float = param(0.5, gt=0, le=1, symbol="N_th / N, Table 4.2",
                                      doc="resampling threshold as a fraction of N")
    prior_heading_deg: float | None = param(45.0, unit="deg", doc="mean of the prior heading "
                                            "(the receiver's announced start heading); absent: uniform")
    prior_heading_sigma_deg: float = param(20.0, unit="deg", gt=0, doc="std of the prior heading")
    k_p: tuple[float, float, float] = param((30.0, 30.0, 35.0), unit="1/s^2", symbol="K_p, Table 4.2",
                                            doc="position gain (kappa of (4.24))")
    k_v: tuple[float, float, float] = param((8.5, 8.5, 8.5), unit="1/s", symbol="K_v, Table 4.2",
                                            doc="velocity gain (-nu of (4.22))")
    optical_preset: str = param("optical_table_4_1", symbol="Table 4.1",
                                doc="optical parameters the mission estimates its cone from")
    min_bit_rate_bps: float = param(10e6, unit="bit/s", gt=0, symbol="B_min, Sec. 4.2.5",
                                    doc="bit rate the cone guarantees")
    max_pointing_error_deg: float = param(25.0, unit="deg", ge=0, lt=90, symbol="phi_max",
                                          doc="pointing error the cone allows")
    use_true_receiver: bool = param(False, doc="point the gimbal at the true receiver "
                                    "(Alg. 4.5 line 8 as printed) instead of the estimate")
    point_outside_cone: bool = param(True, doc="keep pointing outside the cone "
                                     "(Alg. 4.5 line 12 sets pan = tilt = 0)")
    approach_margin_m: float = param(0.5, unit="m", ge=0, doc="outside the cone aim this far inside "
                                     "its surface, inside stay this far below its top (0: as printed)")
    max_approach_speed_m_s: float = param(4.0, unit="m/s", gt=0, allow_inf=True, doc="bound on the approach speed "
                                          "relative to v_ref the position term asks for (inf: (4.22) unbounded)")
    max_tilt_deg: float = param(44.0, unit="deg", gt=0, lt=89, doc="tilt limit of the inversion "
                                "(below the vehicle's max_tilt_rad and MPC_TILTMAX_AIR, 45 deg)")
    drag_compensation_n_s_per_m: float = param(0.0, unit="N s/m", ge=0,
                                               doc="rotor drag (body x, y) the inversion cancels")
    form_drag_compensation_kg_per_m: float = param(0.0, unit="kg/m", ge=0,
                                                   doc="form drag rho C_d A / 2 the inversion cancels")
    max_total_thrust_n: float | None = param(None, unit="N", gt=0, symbol="4 f_max",
                                             doc="thrust of normalized command 1 (default: the vehicle's)")
    start: str = param("here", choices=("here", "sweep"), doc="here: the experiment starts at t = 0 where "
                       "the vehicles stand; sweep: fly from the pad to the seed's start of Fig. 4.11 first, "
                       "then start the receiver (mission.datamule.staging)")
    experiment_s: float = param(10.0, unit="s", gt=0, doc="length of the experiment after a sweep start "
                                "(start = sweep; Sec. 4.2.5: 10 s)")
    settle_s: float = param(1.0, unit="s", ge=0, doc="the filter errors are also reported from this time on "
                            "(the prior's spread dominates the first samples)")
    plots: bool = param(True, doc="write the PNG figures")

    def __post_init__(self) -> None:
        if self.tx == self.rx:
            raise ParamError("rx", f"must differ from tx ({self.tx!r})")
        try:
            optical = load(OpticalParams, self.optical_preset, {})
        except (OSError, ParamError) as exc:
            raise ParamError("optical_preset", str(exc)) from None
        cone = connectivity_cone(optical, self.min_bit_rate_bps, math.radians(self.max_pointing_error_deg))
        try:
            inner_cone(cone, self.approach_margin_m)
        except ValueError as exc:
            raise ParamError("approach_margin_m", str(exc)) from None
