"""Lift-mission parameters loaded from TOML into frozen dataclasses.

The bundled ``lift.toml`` names the dissertation table or section of every
value (Table 4.4, Sec. 2.6.2-2.6.3) and marks the values the text leaves open.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mission.kit.inversion import InversionLimits
from mission.lift.cascade import CascadeGains
from mission.lift.estimator import BgfParams
from mission.lift.geometric import GeometricGains
from mission.lift.modes import GuardParams
from mission.lift.trajectory import LiftTrajectory, lift_trajectory


@dataclass(frozen=True)
class Experiment:
    """One scenario of Sec. 2.5.2 / 2.6.3.

    Attributes
    ----------
    name, description : str
    r_l0, r_q0 : ndarray
        Initial load and quadrotor positions, m, ENU, shape (3,).
    height : float
        h, m.
    durations : tuple of float
        Segment durations, s (two: via point; one: direct).
    rest : float
        Hold at r_pull, s.
    switching : bool
        Mode-dependent tension (2.47) if True, T = m_l g if False.
    event_triggered : bool
        Start the last segment when (2.16) holds (Sec. 2.5.2).
    use_estimator : bool
        Use the BGF mass estimate instead of the nominal load mass.
    load_mass_known : bool
        The mission knows m_l (Experiments 1-3). When False it uses
        m_hat - m_q (estimator on) or 0 (estimator off: "mass taken as m_q",
        Fig. 2.11), and the Pull -> Raise guard is the state-based one.
    integral_action : bool
        Add the K_i term of :class:`CascadeGains` to (2.51) (docs/lift.md, decision 9).
    controller : str
        ``"cascade"``: (2.46)-(2.51) through attitude + thrust setpoints (Sec. 2.6);
        ``"geometric"``: (2.32)-(2.40) through body-rate + thrust setpoints (Sec. 2.5,
        :mod:`mission.lift.geometric_flight`).
    pull_ramp_n_per_s : float
        Geometric controller with a held r_pull (event-triggered): in Pull the thrust
        grows by this many N/s over the hover thrust until the load lifts, the
        "thrust is increased" of Sec. 2.3 (needs no m_l). 0: the mass of (2.34).
    """

    name: str
    description: str
    r_l0: NDArray[np.float64]
    r_q0: NDArray[np.float64]
    height: float
    durations: tuple[float, ...]
    rest: float
    switching: bool
    event_triggered: bool
    use_estimator: bool
    load_mass_known: bool = True
    integral_action: bool = False
    controller: str = "cascade"
    pull_ramp_n_per_s: float = 0.0

    def __post_init__(self) -> None:
        if self.controller not in ("cascade", "geometric"):
            raise ValueError(f"experiment {self.name}: controller must be 'cascade' or 'geometric', "
                             f"not {self.controller!r}")


@dataclass(frozen=True)
class LiftParams:
    """Everything the lift mission needs.

    Attributes
    ----------
    quad_mass : float
        m_q, kg (Table 4.4).
    inertia : ndarray
        J, kg m^2, shape (3, 3) (Table 4.4).
    gravity : float
        g, m/s^2.
    load_mass, cable_length : float
        m_l, kg, and l, m (Sec. 2.6.2).
    cascade : CascadeGains
    geometric : GeometricGains
    estimator : BgfParams
    guards : GuardParams
    experiments : dict
        Name -> Experiment.
    pull_margin : float
        Event-triggered schedule: in Pull, T = (1 + pull_margin) m_l g.
    """

    quad_mass: float
    inertia: NDArray[np.float64]
    gravity: float
    load_mass: float
    cable_length: float
    cascade: CascadeGains
    geometric: GeometricGains
    estimator: BgfParams
    guards: GuardParams
    experiments: dict[str, Experiment]
    pull_margin: float = 0.1

    def trajectory(self, experiment: str, t0: float = 0.0) -> LiftTrajectory:
        """Reference trajectory of an experiment, (2.23)-(2.31)."""
        e = self.experiments[experiment]
        return lift_trajectory(e.r_q0, e.r_l0, self.cable_length, e.height, e.durations, e.rest, t0)


def _vec(x: Any) -> NDArray[np.float64]:
    return np.asarray(x, dtype=float)


def parse_params(data: dict[str, Any]) -> LiftParams:
    """Build :class:`LiftParams` from a parsed TOML mapping."""
    v, ld, c, g, est, gd = (data[k] for k in ("vehicle", "load", "cascade", "geometric", "estimator", "guards"))
    experiments = {
        name: Experiment(
            name=name,
            description=e.get("description", ""),
            r_l0=_vec(e["r_l0"]),
            r_q0=_vec(e["r_q0"]),
            height=float(e["height"]),
            durations=tuple(float(d) for d in e["durations"]),
            rest=float(e.get("rest", 0.0)),
            switching=bool(e.get("switching", True)),
            event_triggered=bool(e.get("event_triggered", False)),
            use_estimator=bool(e.get("use_estimator", False)),
            load_mass_known=bool(e.get("load_mass_known", True)),
            integral_action=bool(e.get("integral_action", False)),
            controller=str(e.get("controller", "cascade")),
            pull_ramp_n_per_s=float(e.get("pull_ramp_n_per_s", 0.0)),
        )
        for name, e in data.get("experiments", {}).items()
    }
    return LiftParams(
        quad_mass=float(v["quad_mass"]),
        inertia=np.diag(_vec(v["inertia_diag"])),
        gravity=float(v["gravity"]),
        load_mass=float(ld["mass"]),
        cable_length=float(ld["cable_length"]),
        cascade=CascadeGains(
            k_p=_vec(c["k_p"]), k_v=_vec(c["k_v"]), k_yaw=float(c["k_yaw"]),
            limits=InversionLimits(max_tilt=float(c["max_tilt"]), min_vertical_force=float(c["min_vertical_force"])),
            k_i=_vec(c.get("k_i", [0.0, 0.0, 0.0])), integral_limit=float(c.get("integral_limit", CascadeGains.integral_limit)),
        ),
        geometric=GeometricGains(k_p=_vec(g["k_p"]), k_v=_vec(g["k_v"]), k_r=_vec(g["k_r"]), k_omega=_vec(g["k_omega"])),
        estimator=BgfParams(
            gamma_0=float(est["gamma_0"]), k_0=float(est["k_0"]), p_0=_vec(est["p_0"]),
            mass_bounds=(float(est["mass_bounds"][0]), float(est["mass_bounds"][1])),
            structure=str(est.get("structure", "full")),
        ),
        guards=GuardParams(
            cable_length=float(ld["cable_length"]), load_mass=float(ld["mass"]), quad_mass=float(v["quad_mass"]),
            gravity=float(v["gravity"]), tension_epsilon=float(gd["tension_epsilon"]),
            ground_epsilon=float(gd["ground_epsilon"]), length_tolerance=float(gd["length_tolerance"]),
            slack_margin=float(gd["slack_margin"]),
        ),
        experiments=experiments,
        pull_margin=float(data.get("schedule", {}).get("pull_margin", 0.1)),
    )


def load_params(path: str | Path | None = None) -> LiftParams:
    """Load lift parameters from ``path`` or from the bundled ``lift.toml``."""
    if path is None:
        text = resources.files("mission.lift").joinpath("lift.toml").read_text(encoding="utf-8")
    else:
        text = Path(path).read_text(encoding="utf-8")
    return parse_params(tomllib.loads(text))
