"""Driving a simulation from Python: open a scenario, step it, read, publish, talk MAVLink.

>>> import skyground
>>> with skyground.open("lift", seed=0, out="runs/lift-api") as sim:   # doctest: +SKIP
...     sim.run_until(5.0)
...     altitude_m = sim.state("quad1").position[2]
...     quad = sim.mavlink("quad1")              # vehicles.mav.client.VehicleClient
...     armed = quad.armed
>>> sim.summary()["steps"]                                               # doctest: +SKIP
500

The caller's code is a participant of the run (:mod:`skyground.api_participant`, named
``api``), stepped by the same lockstep rule as every other: between two steps it sees
what every participant gets at the next step, the messages of the step just computed,
and what it publishes or sends over MAVLink then goes out with that next step. The same
scenario, seed and calls give the same values and the same files, run after run.

Two buses, one :class:`Simulation` (their transports: :mod:`skyground.api_transport`):

* ``in_process=True`` (default): every participant in this process
  (:class:`bridge.local_bus.LocalBus`); no process started, no zenoh session opened.
* ``in_process=False``: the real multi-process bus of ``skyground run``: a launcher process
  runs the coordinator and starts every participant as a process; this process joins the
  run as participant ``api`` over a zenoh session and is stepped like any other. The
  coordinator waits for its step as long as the caller takes (only its leaving the bus
  fails the run); the others' silence is detected as in every run.

Lockstep is deterministic, so both buses give the same values step for step.
:meth:`Simulation.close` (also leaving the ``with`` block, an exception in it, Ctrl-C
during a step, the simulation being garbage-collected or the interpreter exiting)
finishes every participant and writes ``summary.json``; no process is left running.
"""

from __future__ import annotations

import math
import weakref
from collections.abc import Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

from bridge.figure_files import DEFAULT_PLOT_FORMAT, PLOT_FORMATS
from bridge.launcher import default_out_dir
from bridge.provenance import _value as toml_value
from bridge.scenario import ParticipantSpec, Scenario, ScenarioError, apply_overrides, check_parameters, load
from bridge.schemas import keys
from bridge.schemas.state import BodyState
from skyground.api_participant import ApiParticipant
from skyground.api_transport import InProcessTransport, ProcessTransport, RunFailed, Transport
from skyground.api_values import KeyDecoders
from vehicles.batch import VehicleParams, body_names
from vehicles.mav.client import VehicleClient

API_MODULE = "skyground.api_participant"
_ABSENT = object()

__all__ = ["RunFailed", "Simulation", "open"]


def open(scenario: str | Path, *, seed: int | None = None,  # skyground.open, as io.open is open
         overrides: Mapping[str, Any] | Sequence[str] | None = None, out: str | Path | None = None,
         in_process: bool = True, name: str = "api", publishes: Sequence[str] = (), record: str = "",
         view: int = 0, plot_format: str = DEFAULT_PLOT_FORMAT) -> Simulation:
    """Open ``scenario`` as a :class:`Simulation` at step 0, its participants started.

    Parameters
    ----------
    scenario : str or Path
        A bundled scenario name (``skyground list``) or a scenario TOML file.
    seed : int, optional
        The scenario seed (default: the scenario's own).
    overrides : mapping or sequence of str, optional
        Scenario fields to change, as ``skyground run --set`` takes them: a mapping
        ``{"quad1.realism": "ideal", "duration_s": 5.0}`` or strings ``"key=value"``.
    out : str or Path, optional
        Output folder, new or empty (default ``runs/<scenario>-<stamp>``).
    in_process : bool
        True: every participant in this process (the in-process bus). False: the real
        multi-process bus, every participant a process and this one joined over zenoh
        (the module docstring).
    name : str
        The API participant's name in the run.
    publishes : sequence of str
        Keys (or key patterns) :meth:`Simulation.publish` may publish on, besides
        ``mav/<sysid>/in``.
    record : str
        ``"mcap"``: also write ``run.mcap`` (as ``skyground run --record mcap``).
    view : int
        A TCP port: serve the run to Foxglove on ``ws://localhost:<view>`` as it is stepped
        (as ``skyground run --view``, without pacing: each step shows when it is computed);
        0: no live view.
    plot_format : str
        File type of the figures the participants write at the end: ``png`` (default),
        ``pdf`` or ``svg``, as ``skyground run --plot-format``.

    Raises
    ------
    bridge.scenario.ScenarioError
        The scenario, an override or the output folder is wrong (one line naming it), or a
        secure scenario (``bus.security``) is asked for on the multi-process bus.
    RunFailed
        A participant failed to start.
    """
    if plot_format not in PLOT_FORMATS:
        raise ScenarioError(f"skyground.open: plot_format={plot_format!r}: choose one of {', '.join(PLOT_FORMATS)}")
    base = load(str(scenario))
    assignments = override_assignments(overrides) + ([] if seed is None else [f"seed={int(seed)}"])
    base = apply_overrides(base, assignments) if assignments else base
    if base.tls_dir and not in_process:
        raise ScenarioError(f"{base.source}: skyground.open: a secure run (bus.security) cannot be driven from "
                            "Python on the multi-process bus: its certificates and access control name the "
                            "scenario's participants only, not the API's; use in_process=True")
    if name in {p.name for p in base.participants}:
        raise ScenarioError(f"{base.source}: skyground.open: name={name!r} is a participant of the scenario "
                            "already; pass another name")
    params = {"publishes": list(publishes)} if publishes else {}
    with_api = replace(base, participants=(*base.participants, ParticipantSpec(name, API_MODULE, params)))
    with_api = apply_overrides(with_api, [])  # every check again, the API's parameters too
    out_dir = Path(out) if out is not None else default_out_dir(base)
    if out_dir.exists() and any(out_dir.iterdir()):
        raise ScenarioError(f"{out_dir}: output folder exists and is not empty")
    return Simulation(with_api, out_dir, name, in_process=in_process, record=record, view=view,
                      plot_format=plot_format)


def override_assignments(overrides: Mapping[str, Any] | Sequence[str] | None) -> list[str]:
    """``overrides`` as ``skyground run --set`` assignments: ``{"duration_s": 5.0}`` gives
    ``["duration_s=5.0"]``; strings ``"key=value"`` pass as they are."""
    if overrides is None:
        return []
    if isinstance(overrides, Mapping):
        return [f"{key}={toml_value(value)}" for key, value in overrides.items()]
    if isinstance(overrides, str):
        return [overrides]
    return list(overrides)


class Simulation:
    """A run being stepped from Python (module docstring); made by :func:`open`.

    A context manager: leaving the ``with`` block closes the run (:meth:`close`).

    Parameters
    ----------
    scenario : Scenario
        The validated scenario with the API participant ``name`` in it (the same on both
        buses, as its ``scenario.toml``).
    out_dir : Path
        Output folder.
    name : str
        The API participant's name.
    in_process : bool
        Which bus (:func:`open`).
    record : str
        ``"mcap"``: also write ``run.mcap``.
    view : int
        Port of the live view (:mod:`bridge.live_view`); 0: none.
    plot_format : str
        File type of the participants' figures (:mod:`bridge.figure_files`).
    """

    def __init__(self, scenario: Scenario, out_dir: Path, name: str, in_process: bool = True,
                 record: str = "", view: int = 0, plot_format: str = DEFAULT_PLOT_FORMAT) -> None:
        self.scenario = scenario
        self.out_dir = Path(out_dir)
        self.name = name
        self.in_process = in_process
        self._decoders = KeyDecoders()
        self._vehicles = _vehicle_ids(scenario)
        bus = InProcessTransport if in_process else ProcessTransport
        self._transport: Transport = bus(scenario, self.out_dir, name, record=record, view=view,
                                              plot_format=plot_format)
        self._api: ApiParticipant = self._transport.api
        # a simulation dropped without close, or open at the interpreter's exit, is closed
        # all the same; the finalizer holds the transport, not the simulation
        self._closing = weakref.finalize(self, self._transport.finish)

    # -- time ------------------------------------------------------------------------------
    @property
    def steps(self) -> int:
        """Steps computed."""
        return self._transport.steps

    @property
    def t_s(self) -> float:
        """Sim time, s: the end of the last step computed (``steps * step_s``)."""
        return self.steps * self.scenario.step_us * 1e-6

    @property
    def ended(self) -> bool:
        """Whether no further step is due (the duration is run, or the run was closed or failed)."""
        return not self._closing.alive or self._transport.ended

    def step(self, n: int = 1) -> int:
        """Compute ``n`` steps (fewer at the end of the scenario's duration); the number computed.

        Raises
        ------
        RunFailed
            A participant failed; the run is closed (:meth:`summary` says why).
        KeyboardInterrupt
            Ctrl-C: the run is closed at a step boundary, then the interrupt goes on.
        """
        done = 0
        while done < n and not self.ended:
            try:
                self._transport.step()
            except KeyboardInterrupt:
                self.close()
                raise
            done += 1
        return done

    def run_until(self, t_s: float) -> int:
        """Step until sim time :attr:`t_s` reaches ``t_s`` (or the duration ends); the steps computed."""
        if not math.isfinite(t_s):
            raise ValueError(f"run_until: t_s must be finite, got {t_s!r}")
        target = math.ceil(round(t_s * 1e6) / self.scenario.step_us)
        return self.step(max(0, target - self.steps))

    def run(self) -> dict:
        """Step to the end of the scenario's duration, close the run; its summary."""
        if self.scenario.steps is None:
            raise ValueError("run: the scenario runs until stopped (duration_s = inf): use run_until or step")
        self.step(self.scenario.steps - self.steps)
        return self.close()

    # -- reading and writing the bus ------------------------------------------------------
    def latest(self, key: str, default: Any = _ABSENT) -> Any:
        """The last payload seen on ``key`` (relative, e.g. ``"net/graph"``), decoded by its
        schema where one is known (:mod:`skyground.api_values`), else its bytes.

        Raises
        ------
        KeyError
            Nothing came on ``key`` yet and no ``default`` was given.
        """
        item = self._api.latest.get(key)
        if item is None:
            if default is not _ABSENT:
                return default
            raise KeyError(f"nothing published on {key!r} up to step {self.steps}")
        return self._decoders.decode(key, item.payload)

    def state(self, body: str) -> BodyState:
        """The latest ground-truth state of ``body`` (``state/<body>``; ENU, see BodyState).

        Raises
        ------
        KeyError
            No state of ``body`` came yet (the bodies seen so far are named).
        """
        key = keys.state(body)
        if key not in self._api.latest:
            seen = sorted(k.split("/", 1)[1] for k in self._api.latest if k.startswith(keys.state(""))) or ["none"]
            raise KeyError(f"no state of {body!r} at step {self.steps} (bodies seen: {', '.join(seen)})")
        return self.latest(key)

    def publish(self, key: str, payload: bytes) -> None:
        """Publish ``payload`` on ``key``; it goes out with the next step and reaches its
        subscribers the step after. ``key`` must be one declared with ``publishes``."""
        self._api.publish(key, payload)

    def mavlink(self, vehicle: str | int) -> VehicleClient:
        """The lockstep MAVLink client of ``vehicle`` (body name or system id).

        It is :class:`vehicles.mav.client.VehicleClient`, the client every mission uses:
        arm, set_mode, takeoff, setpoints, tracked commands and the latest telemetry
        (``heartbeat``, ``local_position``, ``attitude``, ``imu``). Its frames ride
        ``mav/<sysid>/in`` with the next step; the vehicle's replies come in as the steps go.
        """
        if isinstance(vehicle, str):
            if vehicle not in self._vehicles:
                known = ", ".join(sorted(self._vehicles)) or "none"
                raise KeyError(f"no MAVLink vehicle {vehicle!r} in {self.scenario.name} (vehicles: {known})")
            vehicle = self._vehicles[vehicle]
        return self._api.client(int(vehicle))

    # -- the end ---------------------------------------------------------------------------
    def close(self) -> dict:
        """Finish the run at the last step computed (one later on the multi-process bus,
        :mod:`skyground.api_transport`): every participant's summary and files,
        ``summary.json``; no process left, nothing open. Its summary (again on later calls)."""
        self._closing.detach()
        return self._transport.finish()

    def summary(self) -> dict:
        """The run's ``summary.json`` content; closes the run first if it is open."""
        return self.close()

    def __enter__(self) -> Simulation:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()

    def __repr__(self) -> str:
        state = "open" if self._closing.alive else "closed"
        return f"<Simulation {self.scenario.name} step {self.steps} ({self.t_s:g} s), {state}, {self.out_dir}>"


def _vehicle_ids(scenario: Scenario) -> dict[str, int]:
    """Body name -> MAVLink system id of every vehicle of ``scenario``."""
    ids = {}
    for spec_name, params in check_parameters(scenario).items():
        if isinstance(params, VehicleParams):
            ids.update(zip(body_names(spec_name, params.count), range(params.system_id, params.system_id + params.count)))
    return ids
