"""The battery of each vehicle of a participant: charge drained by the power drawn, and faults.

Opt-in per participant (its ``battery`` table); without one no battery is modelled and the
telemetry reports none (SYS_STATUS "unknown"), as before. A modelled pack is a LiPo of
``cells`` in series (by default the vehicle's PX4 BAT1_N_CELLS) with ``capacity_ah``; its
state of charge ``q`` (PX4's "remaining", a fraction in [0, 1]) falls by the current drawn,

    dq/dt = -I / (3600 C),                                   C in Ah, I in A,

and its terminal voltage is the open-circuit voltage, linear in ``q`` between PX4's
BAT1_V_EMPTY and BAT1_V_CHARGED per cell, less the internal-resistance drop:

    V = n (v_empty + q (v_full - v_empty)) - n r I.

The current is what the electrical power P needs at that voltage, P = V I, solved for I
(the smaller root of n r I^2 - V_oc I + P = 0), plus ``idle_current_a`` while armed
(avionics; a rover's drive). A quadrotor's P is the rotors' induced power from momentum
theory at its collective thrust T, shared by four equal rotors of diameter D,

    P = T^(3/2) / sqrt(2 rho A) / eta,        A = 4 pi D^2 / 4,

eta lumping the rotors' figure of merit and the motor and ESC efficiency. A rover draws
only ``idle_current_a`` (0 by default: its battery stays full unless a fault cuts it).

A fault (the participant's ``faults`` list) cuts a vehicle's charge to ``battery_remaining``
at bus time ``at_s``: the state reported for the first step boundary at or after ``at_s``
has the cut charge. Faults act on bus time only, so a run stays deterministic.

Not modelled: the voltage knee of a nearly empty pack, temperature, and brown-out (an empty
pack still drives the rotors; the autopilot's battery failsafe lands the vehicle first).
Values and sources: docs/vehicles.md, "Battery and faults".
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import numpy as np

from bridge.params import ParamError, param

ROTORS = 4


@dataclasses.dataclass(frozen=True)
class BatteryParams:
    """A vehicle's battery (a participant's ``battery`` table); defaults: the Hummingbird's pack."""

    cells: int | None = param(None, ge=1, le=16, doc="cells in series (default: the vehicle's BAT1_N_CELLS)")
    capacity_ah: float = param(2.1, unit="Ah", gt=0, le=100, doc="charge of a full pack")
    full_cell_v: float = param(4.05, unit="V", gt=0, le=5,
                               doc="open-circuit cell voltage when full (PX4 BAT1_V_CHARGED)")
    empty_cell_v: float = param(3.5, unit="V", gt=0, le=5,
                                doc="open-circuit cell voltage when empty (PX4 BAT1_V_EMPTY)")
    cell_resistance_ohm: float = param(0.005, unit="ohm", ge=0, le=1,
                                       doc="internal resistance per cell (PX4 BAT1_R_INTERNAL)")
    remaining: float = param(1.0, ge=0, le=1, doc="state of charge at the start")
    idle_current_a: float = param(0.0, unit="A", ge=0, le=100, doc="drawn while armed besides the rotors")
    rotor_diameter_m: float = param(0.2032, unit="m", gt=0, le=2, doc="propeller diameter (Hummingbird: 8 in)")
    efficiency: float = param(0.30, gt=0, le=1, doc="rotor figure of merit x motor and ESC efficiency")
    air_density_kg_m3: float = param(1.204, unit="kg/m^3", gt=0, le=2, doc="air density (ISA, 20 C)")

    def __post_init__(self) -> None:
        if self.empty_cell_v >= self.full_cell_v:
            raise ParamError("empty_cell_v", f"{self.empty_cell_v:g} V must be below full_cell_v "
                             f"({self.full_cell_v:g} V)")


@dataclasses.dataclass(frozen=True)
class BatteryFault:
    """One entry of a participant's ``faults``: cut ``vehicle``'s charge at bus time ``at_s``."""

    vehicle: str = param(ref="body", doc="the vehicle (one of this participant's bodies)")
    at_s: float = param(unit="s", ge=0, le=1e7, doc="bus time of the cut")
    battery_remaining: float = param(ge=0, le=1, doc="state of charge after the cut")


def rotor_power_w(params: BatteryParams, thrust_n: np.ndarray) -> np.ndarray:
    """Electrical power, W, shape (N,), the rotors draw at collective thrust ``thrust_n`` (N,
    shape (N,)): momentum-theory induced power of four equal rotors over the efficiency."""
    area = ROTORS * math.pi * params.rotor_diameter_m ** 2 / 4.0
    thrust = np.maximum(np.asarray(thrust_n, dtype=float), 0.0)
    return thrust ** 1.5 / math.sqrt(2.0 * params.air_density_kg_m3 * area) / params.efficiency


class BatteryPacks:
    """The packs of one participant's vehicles, stepped as one batch.

    Parameters
    ----------
    params : BatteryParams
        Every vehicle's pack (the same table for the batch).
    cells : int
        Cells in series where ``params.cells`` is None (the vehicles' BAT1_N_CELLS).
    names : sequence of str
        The participant's bodies, in batch order.
    faults : sequence of BatteryFault
        Cuts; each must name one of ``names``.

    Attributes
    ----------
    remaining : ndarray
        State of charge q, fraction, shape (N,).
    current_a : ndarray
        Current of the last step, A, shape (N,).
    applied : list of list
        Per vehicle, the faults applied so far as (bus time s, remaining).
    """

    def __init__(self, params: BatteryParams, cells: int, names: Sequence[str],
                 faults: Sequence[BatteryFault]) -> None:
        self.params = params if params.cells is not None else dataclasses.replace(params, cells=int(cells))
        index = {name: i for i, name in enumerate(names)}
        for i, fault in enumerate(faults):
            if fault.vehicle not in index:
                raise ParamError(f"faults[{i}].vehicle", f"{fault.vehicle!r} is not one of this participant's "
                                 f"vehicles {list(names)}")
        self._pending = sorted((round(f.at_s * 1e6), index[f.vehicle], f.battery_remaining) for f in faults)
        self.remaining = np.full(len(names), params.remaining)
        self.current_a = np.zeros(len(names))
        self.applied: list[list[tuple[float, float]]] = [[] for _ in names]

    def open_circuit_v(self) -> np.ndarray:
        """V_oc, V, shape (N,)."""
        p = self.params
        return p.cells * (p.empty_cell_v + self.remaining * (p.full_cell_v - p.empty_cell_v))

    def voltage_v(self) -> np.ndarray:
        """Terminal voltage at the last step's current, V, shape (N,)."""
        return self.open_circuit_v() - self.params.cells * self.params.cell_resistance_ohm * self.current_a

    def step(self, t_next_us: int, dt_s: float, power_w: np.ndarray | None, armed: np.ndarray) -> None:
        """Drain one bus step of ``dt_s`` ending at ``t_next_us``, then apply the faults due by then.

        ``power_w``: the electrical power each vehicle's rotors draw, W, shape (N,) (None: no
        rotors); ``armed``: bool, shape (N,); a disarmed vehicle draws nothing.
        """
        p = self.params
        v_oc = self.open_circuit_v()
        current = np.where(armed, p.idle_current_a, 0.0)
        if power_w is not None:
            power = np.where(armed, power_w, 0.0)
            resistance = p.cells * p.cell_resistance_ohm
            if resistance > 0.0:  # P = (V_oc - R I) I, the root on the battery's working side
                discriminant = np.maximum(v_oc ** 2 - 4.0 * resistance * power, 0.0)
                current = current + (v_oc - np.sqrt(discriminant)) / (2.0 * resistance)
            else:
                current = current + power / v_oc
        self.current_a = current
        self.remaining = np.maximum(self.remaining - current * dt_s / (3600.0 * p.capacity_ah), 0.0)
        while self._pending and self._pending[0][0] <= t_next_us:
            _, i, value = self._pending.pop(0)
            self.remaining[i] = min(self.remaining[i], value)
            self.applied[i].append((t_next_us / 1e6, value))

    def readings(self) -> dict[str, np.ndarray]:
        """The battery fields of the vehicles' ``VehicleSnapshot`` (voltage V, current A,
        remaining fraction), (N,) each (``VehicleSnapshot.batch``)."""
        return {"battery_voltage_v": self.voltage_v(), "battery_current_a": self.current_a,
                "battery_remaining": self.remaining}

    def reading(self, i: int) -> dict[str, float]:
        """Vehicle ``i``'s battery fields of its ``VehicleSnapshot``."""
        return {name: float(values[i]) for name, values in self.readings().items()}

    def summary(self, i: int) -> dict:
        """Vehicle ``i``'s battery for summary.json."""
        return {"remaining": round(float(self.remaining[i]), 6),
                "faults": [{"t_s": round(t, 6), "remaining": r} for t, r in self.applied[i]]}
