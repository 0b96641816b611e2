"""The lift client flying the geometric controller through body-rate setpoints (Sec. 2.5).

:class:`GeometricLiftClient` is :class:`mission.lift.client.LiftClient` with another
maneuver: preflight and the takeoff climb to r_q0 are the cascade's (attitude + thrust
setpoints), and from the maneuver's start the mission sends SET_ATTITUDE_TARGET body-rate
setpoints (PX4's offboard rate mode, :meth:`vehicles.mav.client.VehicleClient.rate_setpoint`)
from :func:`mission.lift.geometric_flight.geometric_step`. The log rows are the cascade's:
their roll and pitch are those of R_des (2.36), their yaw rate the commanded body yaw rate.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from bridge.geometry import euler_zxy_from_rotation
from bridge.schemas.mocap import MocapSample
from mission.lift.cascade import AttitudeCommand
from mission.lift.client import LiftClient, Phase
from mission.lift.geometric_flight import GeometricMemory, geometric_memory, geometric_step
from mission.lift.record import LiftRecord, lift_record


class GeometricLiftClient(LiftClient):
    """Lift mission client with the geometric controller (see the module docstring)."""

    geometric: GeometricMemory | None = None

    def _fly(self, t_us: int, state: MocapSample, force: NDArray[np.float64] | None) -> LiftRecord:
        if self.phase == Phase.TAKEOFF and t_us < self.t_lift0_us:
            return super()._fly(t_us, state, force)
        obs = self._observation(t_us, state, force)
        if self.phase == Phase.TAKEOFF:
            self.phase = Phase.LIFT
            self.geometric = geometric_memory(self.params, self.experiment, z_l0=float(obs.r_l[2]))
        self.geometric, out = geometric_step(self.geometric, obs, self.params, self.experiment)
        cmd = out.command
        self._last_thrust = cmd.thrust
        thrust = min(max(cmd.thrust / self.config.max_total_thrust_n, 0.0), 1.0)
        self.mav.rate_setpoint(t_us, *(float(w) for w in cmd.body_rate), thrust)
        roll, pitch, _ = euler_zxy_from_rotation(cmd.rotation_des)
        logged = AttitudeCommand(roll, pitch, float(cmd.body_rate[2]), cmd.thrust, cmd.rotation_des)
        return lift_record(t_us / 1e6, obs.t, self.phase, self.geometric.mode, obs.r_q, obs.v_q, obs.r_l,
                           out.reference.position, out.reference.velocity, out.mass_estimate,
                           out.mass_used - self.params.quad_mass, out.estimator_active, logged, obs.a_q)
