"""pythonfmu slave: the ground rover (unicycle (3.3)) as an FMU.

Wraps :func:`vehicles.rover.step` (the project's model, not a copy) for one rover.
Parameters: the scalar fields of :class:`vehicles.params.RoverParams` and the start pose;
inputs: acceleration a and turn rate omega of (3.3), held over the step; outputs: position,
heading, speed. Needs a Python with skyground installed (docs/fmi.md).
"""

from __future__ import annotations

import dataclasses

import numpy as np
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real

from vehicles import rover
from vehicles.params import load_rover_params


class SkygroundRover(Fmi2Slave):
    author = "skyground"
    description = "OctoRoACH-sized ground rover, unicycle (3.3), vehicles.rover.step"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._defaults = load_rover_params()
        self.values: dict[str, float | int] = {}
        self.state = None
        self.params = None
        for f in dataclasses.fields(self._defaults):
            value = getattr(self._defaults, f.name)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                continue
            kind = Integer if isinstance(value, int) else Real
            self._declare(kind, f.name, value, Fmi2Causality.parameter, Fmi2Variability.fixed)
        for name in ("x0_m", "y0_m", "z0_m", "heading0_rad", "speed0_m_s"):
            self._declare(Real, name, 0.0, Fmi2Causality.parameter, Fmi2Variability.fixed)
        for name in ("acceleration_m_s2", "turn_rate_rad_s"):
            self._declare(Real, name, 0.0, Fmi2Causality.input, Fmi2Variability.continuous)
        outputs = {
            "x_m": lambda: self._get(lambda s: s.position[0, 0]),
            "y_m": lambda: self._get(lambda s: s.position[0, 1]),
            "z_m": lambda: self._get(lambda s: s.position[0, 2]),
            "heading_rad": lambda: self._get(lambda s: s.heading_rad[0]),
            "speed_m_s": lambda: self._get(lambda s: s.speed_m_s[0]),
        }
        for name, getter in outputs.items():
            self.register_variable(Real(name, causality=Fmi2Causality.output,
                                        variability=Fmi2Variability.continuous, getter=getter))

    def _declare(self, kind, name, start, causality, variability) -> None:
        self.values[name] = start

        def setter(value, name=name):
            self.values[name] = value

        self.register_variable(kind(name, start=start, causality=causality, variability=variability,
                                    getter=lambda name=name: self.values[name], setter=setter))

    def _get(self, pick) -> float:
        return 0.0 if self.state is None else float(pick(self.state))

    def exit_initialization_mode(self):
        v = self.values
        changes = {f.name: v[f.name] for f in dataclasses.fields(self._defaults) if f.name in v}
        self.params = dataclasses.replace(self._defaults, **changes)
        self.state = rover.initial_rover_state(np.array([[v["x0_m"], v["y0_m"], v["z0_m"]]]),
                                               v["heading0_rad"], v["speed0_m_s"])

    def do_step(self, current_time: float, step_size: float) -> bool:
        v = self.values
        command = rover.RoverCommand(np.array([v["acceleration_m_s2"]]), np.array([v["turn_rate_rad_s"]]))
        self.state = rover.step(self.params, self.state, command, step_size)
        return True
