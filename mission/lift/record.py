"""``lift.csv``: the one declaration of what the lift mission logs at a step.

The client returns a :class:`LiftRecord` per step (:func:`lift_record`), the participant writes
it as a CSV row, and :func:`mission.lift.metrics.lift_series` (metrics, plots) reads its
columns by name: the columns, their units and order are declared here only.
"""

from __future__ import annotations

from collections.abc import Sequence

from bridge.records import column, record

_ENU = "ENU"


@record
class LiftRecord:
    """One step of the lift mission (ENU, SI units; ``t_s`` is sim time)."""

    t_s: float = column("sim time of the step (bus time)", unit="s")
    t_after_start_s: float = column("sim time since the manoeuvre's start (summary.json maneuver_start_s), "
                                    "negative before it", unit="s")
    phase: int = column("mission.lift.client.Phase: 0 PREFLIGHT, 1 TAKEOFF, 2 LIFT; placing: "
                         "3 CARRY, 4 LOWER, 5 RELEASE, 6 CLIMB")
    mode: int = column("mission.lift.modes.LiftMode (q of Sec. 2.3): 0 SETUP, 1 PULL, 2 RAISE")
    x_m: float = column("quadrotor position x as the mission sees it (mocap)", unit="m", frame=_ENU)
    y_m: float = column("quadrotor position y (mocap)", unit="m", frame=_ENU)
    z_m: float = column("quadrotor position z (mocap)", unit="m", frame=_ENU)
    vx_mps: float = column("quadrotor velocity x (mocap)", unit="m/s", frame=_ENU)
    vy_mps: float = column("quadrotor velocity y (mocap)", unit="m/s", frame=_ENU)
    vz_mps: float = column("quadrotor velocity z (mocap)", unit="m/s", frame=_ENU)
    x_ref_m: float = column("reference position x", unit="m", frame=_ENU)
    y_ref_m: float = column("reference position y", unit="m", frame=_ENU)
    z_ref_m: float = column("reference position z", unit="m", frame=_ENU)
    vx_ref_mps: float = column("reference velocity x", unit="m/s", frame=_ENU)
    vy_ref_mps: float = column("reference velocity y", unit="m/s", frame=_ENU)
    vz_ref_mps: float = column("reference velocity z", unit="m/s", frame=_ENU)
    load_x_m: float = column("load position x", unit="m", frame=_ENU)
    load_y_m: float = column("load position y", unit="m", frame=_ENU)
    load_z_m: float = column("load position z", unit="m", frame=_ENU)
    mass_estimate_kg: float = column("the estimator's system mass (nan without an estimator)", unit="kg")
    load_mass_used_kg: float = column("the load mass the controller uses", unit="kg")
    estimator_active: bool = column("the estimator runs", unit="1/0")
    roll_cmd_rad: float = column("roll of the attitude setpoint sent (SET_ATTITUDE_TARGET)", unit="rad")
    pitch_cmd_rad: float = column("pitch of the attitude setpoint sent", unit="rad")
    yaw_rate_cmd_radps: float = column("yaw rate of the attitude setpoint sent", unit="rad/s")
    thrust_cmd_n: float = column("collective thrust of the setpoint sent", unit="N")
    ax_mps2: float = column("quadrotor acceleration used, x", unit="m/s²", frame=_ENU)
    ay_mps2: float = column("quadrotor acceleration used, y", unit="m/s²", frame=_ENU)
    az_mps2: float = column("quadrotor acceleration used, z", unit="m/s²", frame=_ENU)


def _xyz(vector: Sequence[float]) -> tuple[float, float, float]:
    x, y, z = (float(v) for v in vector)
    return x, y, z


def lift_record(t_s: float, t_after_start_s: float, phase: int, mode: int, r_q, v_q, r_l, r_ref, v_ref,
                mass_estimate: float, load_mass_used: float, estimator_active: bool, command, a_q) -> LiftRecord:
    """The record of a step at sim time ``t_s`` (``t_after_start_s`` after the manoeuvre's
    start) from the mission's vectors (shape (3,), ENU) and its attitude ``command``
    (``roll``, ``pitch``, ``yaw_rate``, ``thrust``)."""
    return LiftRecord(
        float(t_s), float(t_after_start_s), int(phase), int(mode),
        *_xyz(r_q), *_xyz(v_q), *_xyz(r_ref), *_xyz(v_ref), *_xyz(r_l),
        float(mass_estimate), float(load_mass_used), bool(estimator_active),
        float(command.roll), float(command.pitch), float(command.yaw_rate), float(command.thrust), *_xyz(a_q),
    )
