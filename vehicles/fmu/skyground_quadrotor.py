"""pythonfmu slave: the AscTec Hummingbird quadrotor with its cable-suspended load as an FMU.

Wraps :func:`vehicles.quadrotor.step` (the project's physics, not a copy) for one vehicle.
Parameters are the scalar fields of :class:`vehicles.params.QuadrotorParams` (arrays
flattened: ``inertia_kg_m2_0`` ... ``_8``, ``k_r_0`` ... ``_2``), the load's
:class:`vehicles.params.LoadParams` fields as ``load_<field>`` with ``has_load``, and the
start pose. Inputs are the FCU setpoint (roll, pitch, yaw rate, thrust, armed, optional
body rates) and external forces held over the step (drag, wind); outputs the body and load
state. One ``doStep`` of h seconds runs the physics at ``physics_rate_hz`` internally (h a
multiple of 1 / physics_rate_hz). Needs a Python with skyground installed (docs/fmi.md).
"""

from __future__ import annotations

import numpy as np
from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real

from bridge.geometry import euler_zxy_from_rotation
from vehicles import quadrotor
from vehicles.attitude_control import AttitudeCommand
from vehicles.fmu.flat import flat_params, with_flat
from vehicles.load import initial_load_state
from vehicles.params import load_load_params, load_quadrotor_params

INPUTS_REAL = ("roll_rad", "pitch_rad", "yaw_rate_rad_s", "thrust_n",
               "body_rate_x_rad_s", "body_rate_y_rad_s", "body_rate_z_rad_s",
               "force_x_n", "force_y_n", "force_z_n", "load_force_x_n", "load_force_y_n", "load_force_z_n")
INPUTS_BOOL = ("armed", "rate_mode", "external_force")
START = ("x0_m", "y0_m", "z0_m", "yaw0_rad", "load_x0_m", "load_y0_m", "load_z0_m")


class SkygroundQuadrotor(Fmi2Slave):
    author = "skyground"
    description = "AscTec Hummingbird quadrotor (2.3) with cable-suspended load (Sec. 2.3), vehicles.quadrotor.step"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._quad_defaults = load_quadrotor_params()
        self._load_defaults = load_load_params()
        self.values: dict[str, float | int | bool] = {}
        self.state = None
        self.quad_params = self.load_params = None
        params = flat_params(self._quad_defaults)
        params.update(flat_params(self._load_defaults, prefix="load_"))
        for name, value in params.items():
            kind = Integer if isinstance(value, int) else Real
            self._declare(kind, name, value, Fmi2Causality.parameter, Fmi2Variability.fixed)
        self._declare(Boolean, "has_load", True, Fmi2Causality.parameter, Fmi2Variability.fixed)
        for name in START:
            start = 0.038 if name == "load_z0_m" else 0.0
            self._declare(Real, name, start, Fmi2Causality.parameter, Fmi2Variability.fixed)
        for name in INPUTS_REAL:
            self._declare(Real, name, 0.0, Fmi2Causality.input, Fmi2Variability.continuous)
        for name in INPUTS_BOOL:
            self._declare(Boolean, name, False, Fmi2Causality.input, Fmi2Variability.discrete)
        for name, getter in self._outputs().items():
            kind = Boolean if name == "on_ground" else Integer if name == "load_mode" else Real
            variability = Fmi2Variability.continuous if kind is Real else Fmi2Variability.discrete
            self.register_variable(kind(name, causality=Fmi2Causality.output, variability=variability,
                                        getter=getter))

    def _declare(self, kind, name, start, causality, variability) -> None:
        self.values[name] = start

        def setter(value, name=name):
            self.values[name] = value

        self.register_variable(kind(name, start=start, causality=causality, variability=variability,
                                    getter=lambda name=name: self.values[name], setter=setter))

    def _outputs(self) -> dict:
        def body(field, i):
            return lambda: float(getattr(self.state, field)[0, i]) if self.state is not None else 0.0

        def load(field, i=None):
            def get():
                ld = None if self.state is None else self.state.load
                if ld is None:
                    return 0.0
                value = getattr(ld, field)[0]
                return float(value if i is None else value[i])
            return get

        def rotation(i, j):
            return lambda: float(self.state.rotation[0, i, j]) if self.state is not None else float(i == j)

        def euler(k):
            return lambda: float(euler_zxy_from_rotation(self.state.rotation)[k][0]) if self.state is not None else 0.0

        out = {}
        for field, names in (("position", ("x_m", "y_m", "z_m")), ("velocity", ("vx_m_s", "vy_m_s", "vz_m_s")),
                             ("angular_rate", ("p_rad_s", "q_rad_s", "r_rad_s")),
                             ("acceleration", ("ax_m_s2", "ay_m_s2", "az_m_s2")),
                             ("rotor_thrust", ("f1_n", "f2_n", "f3_n", "f4_n"))):
            out.update({name: body(field, i) for i, name in enumerate(names)})
        out.update({f"r{i + 1}{j + 1}": rotation(i, j) for i in range(3) for j in range(3)})
        out.update(attitude_roll_rad=euler(0), attitude_pitch_rad=euler(1), attitude_yaw_rad=euler(2))
        out["yaw_setpoint_rad"] = lambda: float(self.state.yaw_setpoint_rad[0]) if self.state is not None else 0.0
        out["on_ground"] = lambda: bool(self.state.on_ground[0]) if self.state is not None else True
        for field, names in (("position", ("load_x_m", "load_y_m", "load_z_m")),
                             ("velocity", ("load_vx_m_s", "load_vy_m_s", "load_vz_m_s"))):
            out.update({name: load(field, i) for i, name in enumerate(names)})
        out["load_mode"] = lambda: -1 if self.state is None or self.state.load is None else int(self.state.load.mode[0])
        out["tension_n"] = load("tension_n")
        out["load_impulse_n_s"] = load("impulse_n_s")
        return out

    def exit_initialization_mode(self):
        v = self.values
        self.quad_params = with_flat(self._quad_defaults, v)
        position = np.array([[v["x0_m"], v["y0_m"], v["z0_m"]]], dtype=float)
        load_state = None
        self.load_params = None
        if v["has_load"]:
            self.load_params = with_flat(self._load_defaults, v, prefix="load_")
            load_position = np.array([[v["load_x0_m"], v["load_y0_m"], v["load_z0_m"]]], dtype=float)
            load_state = initial_load_state(self.load_params, position, load_position,
                                            self.quad_params.ground_height_m)
        self.state = quadrotor.initial_state(self.quad_params, position, yaw=v["yaw0_rad"], load=load_state)

    def do_step(self, current_time: float, step_size: float) -> bool:
        v = self.values
        rates = None
        if v["rate_mode"]:
            rates = np.array([[v["body_rate_x_rad_s"], v["body_rate_y_rad_s"], v["body_rate_z_rad_s"]]])
        command = AttitudeCommand(
            roll_rad=np.array([v["roll_rad"]]), pitch_rad=np.array([v["pitch_rad"]]),
            yaw_rate_rad_s=np.array([v["yaw_rate_rad_s"]]), thrust_n=np.array([v["thrust_n"]]),
            armed=np.array([bool(v["armed"])]), body_rate_rad_s=rates)
        external = None
        if v["external_force"]:
            load_n = None
            if self.load_params is not None:
                load_n = np.array([[v["load_force_x_n"], v["load_force_y_n"], v["load_force_z_n"]]])
            external = quadrotor.ExternalForce(np.array([[v["force_x_n"], v["force_y_n"], v["force_z_n"]]]), load_n)
        self.state = quadrotor.step(self.quad_params, self.state, command, step_size,
                                    load_params=self.load_params, external=external)
        return True
