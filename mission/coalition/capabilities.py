"""Each vehicle's capability vector w^{a_i} (5.7), derived from its own models, with sources.

Nothing here is declared by hand: every amount is computed from the parameters the run
itself uses, the vehicle participants' (``physics_params()``, the packaged TOML with the
participant's ``physics`` overrides applied) and the channel service's (its RF preset with
``rf_overrides``, its antenna preset, ``omni``, ``vicinity`` and ``optical`` nodes), and
carries a one-line ``source`` naming the formula and where each number comes from.

=========  ==============  ===================================================================
resource   unit            amount
=========  ==============  ===================================================================
flight     thrust/weight   4 f_max / (m_q g): a quadrotor's thrust-to-weight ratio
lift       kg              4 f_max HOVER_FRACTION / g - m_q: the largest load it hovers with
                           at no more than :data:`HOVER_FRACTION` of its total thrust (0 if
                           its own weight already needs more)
radio      m               the distance at which the median RSS (3.20) of its RF link to an
                           omnidirectional node (base station, sensor) falls to the
                           threshold v (3.22): the two-segment path loss (3.16) inverted,
                           with its own antenna's peak gain; capped by its vicinity range
                           delta (3.15) where the channel gates links by it; 0 when it is not
                           one of the channel's nodes
optical    transceiver     1 when the channel's ``optical.nodes`` lists it (Ch. 4)
ground     m/s             a rover's top speed ``max_speed_m_s`` (unicycle (3.3))
sensing    m               a rover's sensor range ``fov_range_m`` (d_o_sens, Sec. 3.1.1)
=========  ==============  ===================================================================

A resource a vehicle lacks is left out (amount 0). The median RSS ignores the shadowing
chi (3.18): a link at exactly that range holds half the time.

:func:`capabilities` is a pure function of the scenario's participant tables
(``{name: {"module", "params"}}``, as :func:`bridge.scenario.share_scenario` hands them to
the planner, or :func:`tables_of` a loaded scenario).
"""

from __future__ import annotations

import importlib
import math
from collections.abc import Mapping
from dataclasses import dataclass

from bridge.params import parse_params, params_class
from channel.params import AntennaParams, RfParams
from channel.rf import reference_path_loss_db
from channel.service_config import ServiceConfig
from vehicles.batch import body_names

HOVER_FRACTION = 0.5
"""Largest share of total thrust a vehicle may need to hover: the limit vehicles/params/
hummingbird.toml sizes f_max by (the 200 g payload of Sec. 2.6.2 hovers at 50 %)."""

QUADROTOR, ROVER, FIXED = "vehicles.quadrotor_participant", "vehicles.rover_participant", "vehicles.fixed_participant"
CHANNEL, STAFFED = "channel.service", "mission.coalition.staffed"
VEHICLE_KINDS = {QUADROTOR: "quadrotor", ROVER: "rover", FIXED: "fixed"}
UNITS = {"flight": "thrust/weight", "lift": "kg", "radio": "m", "optical": "transceiver",
         "ground": "m/s", "sensing": "m"}
_PACKAGED = {QUADROTOR: "vehicles/params/hummingbird.toml", ROVER: "vehicles/params/octoroach.toml"}


class CapabilityError(ValueError):
    """A scenario whose models do not give what a capability needs; one line."""


@dataclass(frozen=True)
class Capability:
    """One entry of w^{a_i} (5.7): an amount, its unit and where it comes from."""

    amount: float
    unit: str
    source: str

    def to_json(self) -> dict:
        return {"amount": self.amount, "unit": self.unit, "source": self.source}


@dataclass(frozen=True)
class Body:
    """A body of the scenario the planner may count on.

    Attributes
    ----------
    name : str
        Body name (``relays-0``).
    kind : str
        ``quadrotor``, ``rover`` or ``fixed``.
    participant : str
        The participant that simulates it.
    system_id : int or None
        Its MAVLink system id (None for a fixed node, which has no autopilot).
    mass : Capability or None
        Its mass, kg, for a rover (what a lifter carries); None otherwise.
    """

    name: str
    kind: str
    participant: str
    system_id: int | None
    mass: Capability | None = None


def tables_of(scenario) -> dict[str, dict]:
    """``{name: {"module", "params"}}`` of a loaded :class:`bridge.scenario.Scenario`."""
    return {p.name: {"module": p.module, "params": dict(p.params)} for p in scenario.participants}


def _parsed(module: str, params: Mapping):
    return parse_params(params_class(importlib.import_module(module)), params)


def _unwrapped(table: Mapping) -> tuple[str, dict]:
    """The module and params of a participant, looking through a ``staffed`` wrapper."""
    module, params = str(table.get("module", "")), dict(table.get("params", {}))
    if module == STAFFED:
        return str(params.get("module", "")), dict(params.get("params", {}))
    return module, params


def _where(participant: str, module: str, physics: Mapping, field: str) -> str:
    if field in physics:
        return f"participant {participant!r} physics.{field}"
    return f"{_PACKAGED[module]} {field}"


def bodies(tables: Mapping[str, Mapping]) -> dict[str, Body]:
    """Every quadrotor, rover and fixed node of the scenario, by body name (scenario order)."""
    out: dict[str, Body] = {}
    for participant, table in tables.items():
        module, params = _unwrapped(table)
        kind = VEHICLE_KINDS.get(module)
        if kind is None:
            continue
        parsed = _parsed(module, params)
        for i, name in enumerate(body_names(participant, parsed.count)):
            mass = None
            if kind == "rover":
                rover = parsed.physics_params()
                if getattr(rover, "mass_kg", None) is None:
                    raise CapabilityError(f"rover {name!r}: its model has no mass_kg "
                                          f"({_PACKAGED[ROVER]}): a lifter cannot be sized for it")
                mass = Capability(float(rover.mass_kg), "kg", _where(participant, module, parsed.physics, "mass_kg"))
            system_id = parsed.system_id + i if kind != "fixed" else None
            out[name] = Body(name, kind, participant, system_id, mass)
    return out


def _quadrotor(participant: str, parsed) -> dict[str, Capability]:
    q = parsed.physics_params()
    where = {f: _where(participant, QUADROTOR, parsed.physics, f) for f in ("max_thrust_n", "mass_kg", "gravity_m_s2")}
    thrust, weight = q.max_total_thrust_n, q.mass_kg * q.gravity_m_s2
    numbers = (f"f_max = {q.max_thrust_n:g} N ({where['max_thrust_n']}), m_q = {q.mass_kg:g} kg "
               f"({where['mass_kg']}), g = {q.gravity_m_s2:g} m/s^2 ({where['gravity_m_s2']})")
    lift = max(0.0, thrust * HOVER_FRACTION / q.gravity_m_s2 - q.mass_kg)
    return {
        "flight": Capability(thrust / weight, UNITS["flight"], f"4 f_max / (m_q g); {numbers}"),
        "lift": Capability(lift, UNITS["lift"], f"4 f_max {HOVER_FRACTION:g} / g - m_q (hover at <= "
                           f"{HOVER_FRACTION:.0%} thrust); {numbers}"),
    }


def _rover(participant: str, parsed) -> dict[str, Capability]:
    r = parsed.physics_params()
    return {
        "ground": Capability(float(r.max_speed_m_s), UNITS["ground"],
                             f"max_speed_m_s ({_where(participant, ROVER, parsed.physics, 'max_speed_m_s')})"),
        "sensing": Capability(float(r.fov_range_m), UNITS["sensing"],
                              f"fov_range_m ({_where(participant, ROVER, parsed.physics, 'fov_range_m')})"),
    }


def median_range_m(rf: RfParams, g_tx_db: float, g_rx_db: float) -> float:
    """Distance, m, at which P_TX + G_Tx + G_Rx - PL(d) = v: (3.16)/(4.35) inverted.

    Free space (slope 20 dB/decade) up to d_o, 10 alpha dB/decade beyond, as
    :func:`channel.rf.path_loss_db` (whose loss reaches 0 dB at lambda / (4 pi), no nearer).
    """
    budget = rf.tx_power_dbw + g_tx_db + g_rx_db - rf.rss_threshold_db
    if budget < 0:  # below v even without path loss (it is never negative): no range at all
        return 0.0
    excess = budget - float(reference_path_loss_db(rf))
    slope = 20.0 if excess <= 0 else 10.0 * rf.path_loss_exponent
    return rf.reference_distance_m * 10.0 ** (excess / slope)


def _radio(channel: str, config: ServiceConfig, rf_name: str, antenna: AntennaParams, body: Body) -> Capability:
    rf = config.rf
    directional = body.kind == "quadrotor" and body.name not in config.omni
    g_tx = antenna.peak_gain_dbi if directional else rf.omni_gain_db
    rng = median_range_m(rf, g_tx, rf.omni_gain_db)
    source = (f"(3.16) inverted at v = {rf.rss_threshold_db:g} dBW: p_TX = {rf.tx_power_dbw:.4g} dBW, "
              f"f = {rf.frequency_hz:g} Hz, alpha = {rf.path_loss_exponent:g}, d_o = {rf.reference_distance_m:g} m "
              f"(channel {channel!r}, rf = {rf_name!r} with its rf_overrides), G_Tx = {g_tx:.4g} dBi "
              + ("(four arm antennas, peak)" if directional else "(omni)")
              + f", G_Rx = {rf.omni_gain_db:g} dBi (an omni node)")
    if rf.vicinity_gates_links:
        i = config.index[body.name]
        vicinity = float(config.vicinity_m[i]) if config.vicinity_m is not None else rf.vicinity_m
        if vicinity < rng:
            source += f"; {rng:.4g} m capped by its vicinity delta = {vicinity:g} m (3.15), links gated by it"
            rng = vicinity
    return Capability(rng, UNITS["radio"], source)


def _channels(tables: Mapping[str, Mapping]) -> list[tuple[str, object]]:
    out = []
    for participant, table in tables.items():
        module, params = _unwrapped(table)
        if module == CHANNEL:
            out.append((participant, _parsed(module, params)))
    return out


def capabilities(tables: Mapping[str, Mapping]) -> dict[str, dict[str, Capability]]:
    """Body name -> resource -> :class:`Capability` for every quadrotor, rover and fixed node
    of the scenario's participant ``tables`` (module docstring)."""
    found = bodies(tables)
    out: dict[str, dict[str, Capability]] = {name: {} for name in found}
    for participant, table in tables.items():
        module, params = _unwrapped(table)
        if module in (QUADROTOR, ROVER):
            parsed = _parsed(module, params)
            derive = _quadrotor if module == QUADROTOR else _rover
            vector = derive(participant, parsed)
            for name in body_names(participant, parsed.count):
                out[name].update(vector)
    channels = _channels(tables)
    if len(channels) > 1:
        raise CapabilityError(f"{len(channels)} channel services ({', '.join(c for c, _ in channels)}): "
                              "a body's radio would have two models")
    for channel, parsed in channels:
        config = ServiceConfig.from_params(parsed)
        optical = config.optical
        for name, body in found.items():
            if name in config.index:
                out[name]["radio"] = _radio(channel, config, parsed.rf, config.antenna, body)
            if optical is not None and name in optical.modes:
                out[name]["optical"] = Capability(1.0, UNITS["optical"],
                                                  f"channel {channel!r} optical.nodes.{name} = "
                                                  f"{optical.modes[name]!r} (preset {parsed.optical.preset!r})")
    for vector in out.values():
        for resource, c in list(vector.items()):
            if not math.isfinite(c.amount):
                raise CapabilityError(f"capability {resource} is not finite: {c.source}")
            if not c.amount > 0:  # a resource it lacks is left out
                del vector[resource]
    return out
