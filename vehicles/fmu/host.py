"""The quadrotor FMU as the physics of the quadrotor participant (``physics_model = "fmu"``).

The participant keeps its one MAVLink face, realism models, telemetry and ``state/`` /
``mocap/`` publishing; only the step of the rigid body and load moves into the FMU: the
FCU setpoint and the external forces (drag, wind) go in as FMI inputs, the full state
comes back as outputs and is the participant's state (no second copy of the physics).
One FMU instance per vehicle of the batch. docs/fmi.md, "The vehicles as FMUs".
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

from bridge.fmu.description import FmuFileError, read_description
from bridge.fmu.instance import FmuInstance
from bridge.params import ParamError
from vehicles import quadrotor
from vehicles.attitude_control import AttitudeCommand
from vehicles.fmu.flat import flat_params
from vehicles.load import LoadState
from vehicles.params import LoadParams, QuadrotorParams

STATE_REALS = (
    "x_m", "y_m", "z_m", "vx_m_s", "vy_m_s", "vz_m_s",
    "r11", "r12", "r13", "r21", "r22", "r23", "r31", "r32", "r33",
    "p_rad_s", "q_rad_s", "r_rad_s", "f1_n", "f2_n", "f3_n", "f4_n", "ax_m_s2", "ay_m_s2", "az_m_s2",
    "yaw_setpoint_rad", "load_x_m", "load_y_m", "load_z_m", "load_vx_m_s", "load_vy_m_s", "load_vz_m_s",
    "tension_n", "load_impulse_n_s",
)
COMMAND_REALS = ("roll_rad", "pitch_rad", "yaw_rate_rad_s", "thrust_n",
                 "body_rate_x_rad_s", "body_rate_y_rad_s", "body_rate_z_rad_s")
FORCE_REALS = ("force_x_n", "force_y_n", "force_z_n", "load_force_x_n", "load_force_y_n", "load_force_z_n")
BOOLEAN_INPUTS = ("armed", "rate_mode", "external_force")


class FmuQuadrotor:
    """A batch of quadrotors whose physics steps inside quadrotor FMUs (see the module docstring).

    Parameters
    ----------
    path : Path or None
        The quadrotor FMU (``skyground fmu build quadrotor``); None builds it now into a
        temporary folder removed by :meth:`close`.
    names : list of str
        Vehicle names (FMI instance names).
    params, load_params :
        The physics parameters, passed to the FMU as its parameters.
    positions : ndarray
        Start positions, m, ENU, shape (N, 3).
    yaw_rad : float
        Start heading, rad.
    load_positions : ndarray or None
        Start of the loads, m, ENU, shape (N, 3).
    """

    def __init__(self, path: Path | None, names: list[str], params: QuadrotorParams,
                 load_params: LoadParams | None, positions: np.ndarray, yaw_rad: float,
                 load_positions: np.ndarray | None) -> None:
        self._build_dir = None
        self.instances: list[FmuInstance] = []
        if path is None:
            from vehicles.fmu.build import build_vehicle

            self._build_dir = tempfile.TemporaryDirectory(prefix="skyground-quadrotor-fmu-")
            path = build_vehicle("quadrotor", Path(self._build_dir.name))
        try:
            description = read_description(path)
        except FmuFileError as exc:
            self.close()
            raise ParamError("fmu", str(exc)) from None
        by_name = {v.name: v for v in description.modelVariables}
        wanted = STATE_REALS + COMMAND_REALS + FORCE_REALS + BOOLEAN_INPUTS + ("on_ground", "load_mode")
        missing = [name for name in wanted if name not in by_name]
        if missing:
            self.close()
            raise ParamError("fmu", f"FMU {Path(path).name!r} is not a skyground quadrotor FMU: "
                                    f"no variable {missing[0]!r}")
        self.refs = {name: by_name[name].valueReference for name in wanted}
        self.has_load = load_params is not None
        common = flat_params(params)
        if self.has_load:
            common.update(flat_params(load_params, prefix="load_"))
        common["has_load"] = self.has_load
        try:
            for i, name in enumerate(names):
                start = dict(common, x0_m=positions[i, 0], y0_m=positions[i, 1], z0_m=positions[i, 2],
                             yaw0_rad=yaw_rad)
                if self.has_load:
                    start.update(load_x0_m=load_positions[i, 0], load_y0_m=load_positions[i, 1],
                                 load_z0_m=load_positions[i, 2])
                self.instances.append(FmuInstance(path, description, name, start))
        except BaseException:
            self.close()
            raise
        self._state_refs = [self.refs[n] for n in STATE_REALS]
        self._input_refs = [self.refs[n] for n in COMMAND_REALS + FORCE_REALS]
        self._bool_refs = [self.refs[n] for n in BOOLEAN_INPUTS]

    def state(self) -> quadrotor.QuadrotorState:
        """The batch state the FMUs hold now."""
        rows, on_ground, modes = [], [], []
        for inst in self.instances:
            rows.append(inst.get_real_refs(self._state_refs))
            on_ground.append(inst.get_boolean_refs([self.refs["on_ground"]])[0])
            modes.append(inst.get_integer_refs([self.refs["load_mode"]])[0])
        out = np.array(rows, dtype=float)
        n = len(self.instances)
        load = None
        if self.has_load:
            load = LoadState(out[:, 26:29].copy(), out[:, 29:32].copy(), np.array(modes, dtype=np.int8),
                             out[:, 32].copy(), out[:, 33].copy())
        return quadrotor.QuadrotorState(out[:, 0:3].copy(), out[:, 3:6].copy(), out[:, 6:15].copy().reshape(n, 3, 3),
                                        out[:, 15:18].copy(), out[:, 18:22].copy(), out[:, 22:25].copy(),
                                        np.array(on_ground, dtype=bool), out[:, 25].copy(), load)

    def step(self, step: int, t_us: int, dt_s: float, command: AttitudeCommand,
             external: quadrotor.ExternalForce | None) -> quadrotor.QuadrotorState:
        """Set the FCU setpoint and external forces, ``fmi2DoStep`` every FMU, return the state."""
        n = len(self.instances)
        rate_rows = command.rate_mode()
        rates = (np.zeros((n, 3)) if rate_rows is None
                 else np.nan_to_num(np.asarray(command.body_rate_rad_s, dtype=float)))
        body = np.zeros((n, 3)) if external is None else np.asarray(external.body_n, dtype=float)
        load = np.zeros((n, 3)) if external is None or external.load_n is None else np.asarray(external.load_n, float)
        armed = np.ones(n, dtype=bool) if command.armed is None else np.asarray(command.armed, dtype=bool)
        columns = np.column_stack((command.roll_rad, command.pitch_rad, command.yaw_rate_rad_s,
                                   command.thrust_n, rates, body, load)).astype(float).tolist()
        for i, inst in enumerate(self.instances):
            inst.step = step
            inst.set_reals(self._input_refs, columns[i], COMMAND_REALS + FORCE_REALS)
            inst.set_booleans(self._bool_refs, [bool(armed[i]), bool(rate_rows is not None and rate_rows[i]),
                                                external is not None])
            inst.do_step(t_us * 1e-6, dt_s)
        return self.state()

    def close(self) -> None:
        for inst in self.instances:
            inst.close()
        self.instances = []
        if self._build_dir is not None:
            self._build_dir.cleanup()
            self._build_dir = None
