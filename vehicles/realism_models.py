"""The realism models of one vehicle participant, stepped with its bus steps.

:class:`RealismModels` holds the state of every model of vehicles.noise for a batch of N
vehicles and applies them where a real vehicle meets them:

* the setpoint: command latency (setpoint to FCU), then the thrust-map gain error and the
  battery sag on the collective thrust, and the FCU's roll/pitch estimate error, which
  tilts the attitude it holds (:meth:`RealismModels.command`);
* the air: wind gusts and the drag of the quadrotor and the load, a force held over the
  bus step (:meth:`RealismModels.external_force`);
* the sensors: IMU noise and bias on HIGHRES_IMU (:meth:`RealismModels.imu`) and the
  motion-capture stream the missions observe (:meth:`RealismModels.mocap`).

Each model draws from its own generator (``context.rng("realism/<model>")``), so switching
one model on or off leaves the others' noise unchanged; same seed, same bytes. With the
``ideal`` profile every method returns its input unchanged and draws nothing.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np

from vehicles.attitude_control import AttitudeCommand
from vehicles.noise import imu as imu_model
from vehicles.noise import mocap as mocap_model
from vehicles.noise import thrust as thrust_model
from vehicles.noise import wind as wind_model
from vehicles.noise.delay import DelayLine
from vehicles.noise.drag import drag_force
from vehicles.quadrotor import ExternalForce, QuadrotorState
from vehicles.realism import RealismParams


@dataclasses.dataclass(frozen=True, eq=False)
class MocapOutput:
    """What the motion-capture system delivers at one bus step.

    Attributes
    ----------
    fresh : bool
        Whether a new sample is delivered at this step (False: nothing is sent).
    t_us : int
        When the delivered pose was true, µs.
    position : numpy.ndarray
        m, ENU, shape (N, 3).
    rotation : numpy.ndarray
        Body to world, shape (N, 3, 3).
    load_position : numpy.ndarray or None
        Load markers, m, ENU, shape (N, 3); None without loads.
    """

    fresh: bool
    t_us: int
    position: np.ndarray
    rotation: np.ndarray
    load_position: np.ndarray | None


class RealismModels:
    """Realism model states of N vehicles (see the module docstring).

    Parameters
    ----------
    params : RealismParams
        The resolved profile (vehicles.realism.resolve).
    count : int
        N, vehicles in the batch.
    step_us : int
        Bus step, µs.
    rng : callable
        ``rng(stream)`` returns the participant's generator of that stream
        (``ParticipantContext.rng``).
    """

    def __init__(self, params: RealismParams, count: int, step_us: int,
                 rng: Callable[[str], np.random.Generator]) -> None:
        self.params = params
        self.step_us = step_us
        self.dt_s = step_us * 1e-6
        self._rng = {name: rng(f"realism/{name}")
                     for name in ("mocap", "imu", "thrust", "wind", "attitude_estimate")}
        self.thrust_gains = thrust_model.draw_gains(params.thrust, count, self._rng["thrust"])
        self._imu = imu_model.initial_state(params.imu, count, self._rng["imu"])
        self._wind = wind_model.initial_state(params.wind, count, self._rng["wind"])
        self._commands = params.command_latency.line(step_us)
        self._tilt_error = params.attitude_estimate.initial((count, 2), self._rng["attitude_estimate"])
        self._mocap_every = params.mocap.steps_per_sample(step_us)  # refuses a rate the step can't divide
        self._mocap = mocap_model.initial_state(params.mocap)
        self._load_mocap = mocap_model.initial_state(params.mocap)
        self._mocap_stamps = DelayLine(params.mocap.latency_samples)
        self._mocap_stamp = 0
        self._airy = params.drag.enabled or params.load_drag.enabled

    @property
    def enabled(self) -> bool:
        return self.params.enabled

    def delay(self, command):
        """Any vehicle's setpoint as its controller gets it: ``command_latency`` later."""
        self._commands, command = self._commands.push(command)
        return command

    def command(self, t_us: int, command: AttitudeCommand) -> AttitudeCommand:
        """The setpoint the FCU acts on at ``t_us``: delayed, with the thrust error applied,
        and tilted by the FCU's attitude-estimate error (small-angle: added to roll, pitch)."""
        command = self.delay(command)
        thrust = thrust_model.apply(self.params.thrust, self.thrust_gains, t_us * 1e-6, command.thrust_n)
        if thrust is not command.thrust_n:
            command = dataclasses.replace(command, thrust_n=thrust)
        estimate = self.params.attitude_estimate
        if estimate.enabled:
            error = self._tilt_error.value
            command = dataclasses.replace(command, roll_rad=command.roll_rad + error[:, 0],
                                          pitch_rad=command.pitch_rad + error[:, 1])
            self._tilt_error = estimate.step(self._tilt_error, self.dt_s, self._rng["attitude_estimate"])
        return command

    def wind_velocity(self) -> np.ndarray:
        """Air velocity at every vehicle now, m/s, ENU, shape (N, 3)."""
        return wind_model.velocity(self.params.wind, self._wind)

    def external_force(self, state: QuadrotorState) -> ExternalForce | None:
        """Drag in the current wind on the quadrotors and loads, held over the next bus step.

        Returns None (no force, exactly today's physics) when neither drag model is on;
        the gusts then advance by one bus step.
        """
        if not self._airy:
            return None
        air = self.wind_velocity()
        body = drag_force(self.params.drag, state.velocity, air, state.rotation)
        load = None
        if state.load is not None:
            load = drag_force(self.params.load_drag, state.load.velocity, air)
        self._wind = wind_model.step(self.params.wind, self._wind, self.dt_s, self._rng["wind"])
        return ExternalForce(body, load)

    def imu(self, specific_force: np.ndarray, angular_rate: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Accelerometer and gyro readings of one bus step (the HIGHRES_IMU sample)."""
        self._imu, accel, gyro = imu_model.measure(self.params.imu, self._imu, specific_force,
                                                   angular_rate, self.dt_s, self._rng["imu"])
        return accel, gyro

    def mocap(self, t_us: int, position: np.ndarray, rotation: np.ndarray,
              load_position: np.ndarray | None) -> MocapOutput:
        """The motion-capture output at ``t_us`` (a whole bus step) for the true pose then."""
        tick = t_us // self.step_us
        rng = self._rng["mocap"]
        self._mocap, out_p, out_r, fresh = mocap_model.step(self.params.mocap, self._mocap, tick,
                                                            self.step_us, position, rotation, rng)
        out_l = None
        if load_position is not None:
            self._load_mocap, out_l, _, _ = mocap_model.step(self.params.mocap, self._load_mocap, tick,
                                                             self.step_us, load_position, None, rng)
        if fresh and self.params.mocap.enabled:
            self._mocap_stamps, self._mocap_stamp = self._mocap_stamps.push(t_us)
        elif fresh:
            self._mocap_stamp = t_us
        return MocapOutput(fresh, self._mocap_stamp, out_p, out_r, out_l)
