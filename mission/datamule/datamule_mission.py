"""The data mule's mission process, Sec. 4.3: find the sensor by radio, hover in optical range, upload.

Observes its own pose on ``mocap/<mule>`` (velocity from differentiated mocap), the RSS of
its four arm antennas from the sensor in its radio's table ``net/rss/<mule>`` (4.35), and
the optical strength of the sensor's transmitter at its detector,
``net/optical/<sensor>/<mule>`` (4.37): the channel service computes both; the mission only
averages them ((4.43), (4.47)) and estimates the direction (4.44)-(4.46)
(:mod:`mission.datamule.search`). Flies through MAVLink
(:mod:`mission.datamule.mule_flight`): takeoff to the start height, settle, then the
controller (4.39)-(4.42) with v = mu, or v = 0 (hover) while O > tau_OW.

Upload: while hovering and until the data is in, it asks the sensor for the first chunk it
is missing (a small optical payload on ``net/tx/<mule>``, again after ``request_retry_s``
without progress); the chunks arrive on ``net/rx/<mule>`` at the optical link's bit rate.

Delivering to the base (with ``base`` set): once the upload is complete the mule flies
home, delivers the data to the base over RF and lands (:mod:`mission.datamule.homecoming`).

Hand-off: with ``start_after`` the mule sends nothing to its vehicle (which stays disarmed
on the ground) until that phase event arrives (:mod:`mission.kit.handoff`); if the awaited
phase fails instead, the mule's phase fails with it and its vehicle never leaves the ground. It
announces its own ``mule`` phase on ``mission/<participant>/phase``: ``started`` when it
begins, ``done`` {``bytes_uploaded``, ``bytes_delivered``, ``t_delivered_s``} when the
upload is complete (without ``base``) or when the base has acknowledged every chunk (with
``base``: the data is home, the mule lands after it; a team's planner counts a member that
disarms before its phase said ``done`` as lost), ``failed`` {``reason``} when the vehicle
refused a command, the mule touched the ground while searching, ``search_timeout_s``
passed without the upload, or the phase it waits for failed ("<participant> failed: ...").

The sensor's true position (``state/<sensor>``) is read only for the proximity indices
(4.48) of the summary, never by the controller. The mule knows the sensor only by its radio
node's name (``sensor``: a static node or a rover) and the base by its node's name.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bridge.geometry import rotation_from_quaternion
from bridge.inbox import Inbox
from bridge.params import ParamError, param
from bridge.participant import ParticipantContext, StepInfo
from bridge.schemas.keys import optical_key, rx_key, tx_key
from bridge.schemas.keys import state as state_key
from bridge.schemas.net import Medium, OpticalReport, PayloadRx, PayloadTx
from bridge.schemas.team import phase_key
from bridge.schemas.state import BodyState
from bridge.timeseries import TimeSeriesWriter
from mission.datamule.datamule_sensor import CHUNK, encode_request
from mission.datamule.homecoming import Homecoming, HomecomingConfig
from mission.datamule.mule_control import MuleGains
from mission.datamule.mule_flight import FlightConfig, MuleFlight, Phase
from mission.datamule.mule_summary import MuleRecord, summarise
from mission.datamule.records import MuleStepRecord
from mission.datamule.placement import draw_placement
from mission.datamule.search import DirectionSearch, SearchConfig, antenna_layout, dbw_to_dbm
from mission.kit.bodies import BodyTracker, RssTracker
from mission.kit.handoff import HandOff, StartAfter, publish_phase
from vehicles.params import load_quadrotor_params



@dataclass(frozen=True)
class Params:
    """Scenario parameters of the data mule (Sec. 4.3.4, Table 4.4 defaults)."""

    mule: str = param(ref="body", doc="the quadrotor (its mocap/<mule> stream and radio)")
    system_id: int = param(ref="system_id", doc="its MAVLink system id")
    sensor: str = param(ref="body", doc="the sensor node (RF and optical source)")
    placement: str = param("fixed", choices=("fixed", "sweep"),
                           doc="fixed: climb to height_m above the pad; sweep: the seed's draw "
                           "(mission.datamule.placement)")
    height_m: float = param(5.0, unit="m", gt=0, doc="start height of the search with placement = fixed")
    pad: tuple[float, float, float] = param((0.0, 0.0, 0.0), unit="m", doc="the pad of the sweep draw")
    eta: float = param(0.9, gt=0, le=1, symbol="eta (4.43), (4.47)", doc="forgetting factor, Sec. 4.3.4")
    samples_per_period: int = param(100, ge=1, symbol="N", doc="samples per period T (one per bus step)")
    period_s: float = param(1.0, unit="s", gt=0, symbol="T", doc="mu (4.46) is recomputed this often")
    tau_ow_dbm: float = param(-25.0, unit="dBm", symbol="tau_OW", doc="hover above this average optical strength")
    optical_floor_dbm: float = param(-100.0, unit="dBm", doc="strength averaged for a sample without light")
    k_a: float = param(0.85, unit="m/s", gt=0, symbol="k_a (4.39)", doc="Table 4.4")
    k_v: float = param(0.01, unit="1/s", ge=0, symbol="k_v (4.42)", doc="Table 4.4")
    k_r: float = param(0.25, unit="N m/rad", gt=0, symbol="K_R (4.41)", doc="Table 4.4 (times I)")
    k_omega: float = param(0.17, unit="N m s/rad", gt=0, symbol="K_Omega (4.41)",
                           doc="Table 4.4 (times I); the vehicle's rate-loop gain must equal it")
    climb_rate_m_s: float = param(2.0, unit="m/s", gt=0, doc="mean climb rate of the takeoff (min 3 s)")
    settle_s: float = param(3.0, unit="s", ge=0, doc="hold at the start before the search")
    hte_tau_s: float = param(3.0, unit="s", gt=0, doc="forgetting time of the hover-thrust estimate")
    hover_height_hold: bool = param(True, doc="hold the height where a hover began instead of (4.42)'s "
                                    "k_v a_z (mission.datamule.mule_flight)")
    min_height_m: float | None = param(1.0, unit="m", gt=0, doc="ground-clearance floor above the pad "
                                       "while searching (not in the text; \"none\": no floor, as printed)")
    max_height_m: float | None = param(None, unit="m", gt=0, doc="ceiling above the pad while searching "
                                       "(not in the text; none: no ceiling; mission.datamule.mule_flight)")
    request_retry_s: float = param(2.0, unit="s", gt=0, doc="ask again after this long without a new chunk")
    plots: bool = param(True, doc="write the Figs. 4.15-4.16 PNGs at the end")
    max_total_thrust_n: float | None = param(None, unit="N", gt=0, symbol="4 f_max",
                                             doc="thrust of normalized command 1 (default: the vehicle's)")
    start_after: StartAfter | None = param(None, doc="take off only after this phase event (none: at once)")
    search_timeout_s: float | None = param(None, unit="s", gt=0,
                                           doc="fail (and land) if the upload is not complete this long into the search")
    base: str | None = param(None, ref="body", doc="the base station node to deliver the data to (none: no delivery)")
    base_standoff_m: float = param(0.5, unit="m", ge=0, doc="the delivery point this far beside the base, towards the mule")
    deliver_height_m: float = param(1.0, unit="m", gt=0, doc="height of the delivery point above the base")
    return_speed_m_s: float = param(0.5, unit="m/s", gt=0, doc="mean speed of the minimum-jerk path home (>= 3 s)")
    deliver_chunk_bytes: int = param(10_000, unit="B", ge=64, doc="size of each RF chunk to the base")
    deliver_retry_s: float = param(2.0, unit="s", gt=0, doc="hand the unacknowledged chunks again after this long without an ack")


class DataMule:
    """The mule's mission process (see the module docstring)."""

    def __init__(self, context: ParticipantContext) -> None:
        p = self.p = context.params
        self.context = context
        step_us = context.step_us
        if round(p.period_s * 1e6) != p.samples_per_period * step_us:
            raise ParamError("samples_per_period", f"N = {p.samples_per_period} samples of the bus step "
                             f"({step_us} us) must span T = {p.period_s} s")
        if p.max_height_m is not None and p.min_height_m is not None and p.max_height_m <= p.min_height_m:
            raise ParamError("max_height_m", f"the ceiling must be above the floor min_height_m = {p.min_height_m} m")
        if p.placement == "sweep":
            self.placement = draw_placement(context.seed, p.pad)
            height = float(self.placement.start[2])
        else:
            self.placement, height = None, p.height_m
        vehicle = load_quadrotor_params()
        thrust = p.max_total_thrust_n or vehicle.max_total_thrust_n
        gains = MuleGains(p.k_a, p.k_v, p.k_r, p.k_omega)
        self.flight = MuleFlight(p.system_id, FlightConfig(
            height, max(3.0, height / p.climb_rate_m_s), p.settle_s, thrust, vehicle.mass_kg, gains,
            hte_tau_s=p.hte_tau_s, hover_height_hold=p.hover_height_hold,
            min_height_m=p.min_height_m, max_height_m=p.max_height_m, step_s=step_us * 1e-6,
            gravity=vehicle.gravity_m_s2))
        self.search = DirectionSearch(SearchConfig(p.eta, p.samples_per_period, p.optical_floor_dbm, p.tau_ow_dbm),
                                      antenna_layout())
        self.bodies = BodyTracker((p.mule,))
        self.rss = RssTracker(p.mule)
        self.optical_key = optical_key(p.sensor, p.mule)
        self.sensor_key = state_key(p.sensor)
        self.tx, self.rx = tx_key(p.mule), rx_key(p.mule)
        self.handoff = HandOff(p.start_after)
        self.phase_key = phase_key(context.name)
        self.home = None if p.base is None else Homecoming(HomecomingConfig(
            p.base, p.base_standoff_m, p.deliver_height_m, p.return_speed_m_s, p.deliver_chunk_bytes,
            p.deliver_retry_s))
        self.publishes = (self.flight.in_key, self.tx, self.phase_key)
        self.subscribes = {**self.bodies.subscribes, **self.rss.subscribes, self.flight.out_key: None,
                           self.optical_key: OpticalReport.decode, self.sensor_key: BodyState.decode,
                           self.rx: PayloadRx.decode, **self.handoff.subscribes,
                           **({} if self.home is None else self.home.subscribes)}
        self.events: list[dict] = []
        self.ended = False
        self.record = MuleRecord()
        self.sensor_position: np.ndarray | None = None
        self.chunks: dict[int, int] = {}
        self.chunk_count: int | None = None
        self.expected_bytes: int | None = None
        self.last_request_us: int | None = None
        self.last_progress_us = 0
        self.message_id = 0
        self.series = TimeSeriesWriter(Path(context.out_dir) / f"{context.name}.csv", MuleStepRecord)

    # -- observations -------------------------------------------------------------------

    def _rf_sample(self) -> np.ndarray:
        report = self.rss.report
        if report is None or self.p.sensor not in report.neighbours:
            return np.full(4, -np.inf)
        return np.asarray(report.rss_per_antenna[report.neighbours.index(self.p.sensor)], float)

    def _receive(self, info: StepInfo, inbox: Inbox) -> None:
        for rx in inbox.values(self.rx):
            if self.home is not None and rx.medium == Medium.RF:
                self.home.receive(rx, info.t_us)
                continue
            if rx.src != self.p.sensor or len(rx.payload) != CHUNK.size:
                continue
            index, count, total = CHUNK.unpack(rx.payload)
            self.chunk_count, self.expected_bytes = count, total
            if index not in self.chunks:
                self.chunks[index] = rx.size_bytes
                self.last_progress_us = info.t_us
                self.record.chunk(rx.delivered_t_us, rx.size_bytes, len(self.chunks) == count)

    def _request(self, info: StepInfo) -> None:
        """Ask for the first missing chunk while hovering (module docstring)."""
        if self.chunk_count is not None and len(self.chunks) >= self.chunk_count:
            return
        retry_us = round(self.p.request_retry_s * 1e6)
        since = info.t_us - max(self.last_request_us or -retry_us, self.last_progress_us)
        if self.last_request_us is not None and since < retry_us:
            return
        first = next(i for i in range(len(self.chunks) + 1) if i not in self.chunks)
        tx = PayloadTx(self.message_id, self.p.sensor, Medium.OPTICAL, encode_request(first))
        self.context.publish(self.tx, tx.encode())
        self.message_id += 1
        self.last_request_us = info.t_us
        self.record.request(info.t_us, first)

    # -- step ---------------------------------------------------------------------------

    @property
    def upload_complete(self) -> bool:
        return self.chunk_count is not None and len(self.chunks) >= self.chunk_count

    def _phase(self, event: str, t_us: int, **detail) -> None:
        """Announce the mule phase's ``event`` (module docstring); ``done``/``failed`` end it."""
        message = publish_phase(self.context, "mule", event, t_us, **detail)
        self.events.append({"event": message.event, "t_s": message.t_s, **message.detail})
        self.ended = event != "started"

    def _check_outcome(self, info: StepInfo) -> None:
        """The phase's done / failed events (module docstring)."""
        p, flight, rec = self.p, self.flight, self.record
        if self.ended:
            return
        if flight.refused:
            self._phase("failed", info.t_us, reason=f"the vehicle refused {flight.refused[0]}")
        elif rec.on_ground_us is not None:
            self._phase("failed", info.t_us, reason="touched the ground while searching")
        elif p.base is None and self.upload_complete:
            self._phase("done", info.t_us, bytes_uploaded=rec.bytes_delivered, bytes_delivered=0,
                        t_delivered_s=None)
        elif self.home is not None and self.home.delivered:
            delivery = self.home.delivery
            self._phase("done", info.t_us, bytes_uploaded=rec.bytes_delivered,
                        bytes_delivered=delivery.bytes_acked, t_delivered_s=delivery.delivered_us / 1e6)
        elif (p.search_timeout_s is not None and flight.phase == Phase.SEARCH and flight.search_since_us is not None
              and info.t_us - flight.search_since_us >= round(p.search_timeout_s * 1e6)):
            flight.land()
            self._phase("failed", info.t_us, reason=f"upload not complete {p.search_timeout_s} s into the search "
                        f"({rec.bytes_delivered} bytes on board)")

    def step(self, info: StepInfo, inbox: Inbox) -> None:
        p = self.p
        flight = self.flight
        if not self.handoff.started and not self.handoff.update(info.t_us, inbox):
            flight.link.receive(inbox.payload(flight.out_key), info.t_us)   # telemetry only: nothing sent
            if self.handoff.failure and not self.ended:
                self._phase("failed", info.t_us, reason=self.handoff.failure)
            return
        if not self.events:
            self._phase("started", info.t_us, sensor=p.sensor, base=p.base)
        self.bodies.update(inbox)
        self.rss.update(inbox)
        sensor = inbox.latest(self.sensor_key)
        if sensor is not None:
            self.sensor_position = np.asarray(sensor.position, float)
        self._receive(info, inbox)
        me = self.bodies.get(p.mule)
        if me is not None and flight.pad is None and self.placement is not None:
            if np.hypot(*(me.position[:2] - self.placement.start[:2])) > 0.1:
                raise ParamError("pad", f"the mule stands at {me.position[:2].round(3).tolist()}, "
                                 f"not at the pad {list(p.pad[:2])} the sweep draw starts above")
        direction = None
        searching = flight.phase == Phase.SEARCH
        rf = self._rf_sample()
        optical = inbox.latest(self.optical_key)
        strength = dbw_to_dbm(optical.strength_db) if optical is not None else -math.inf
        if searching:
            self.search.add_rf(rf)
            self.search.add_optical(strength)
            self.search.tick(rotation_from_quaternion(me.attitude_q))
            direction = self.search.desired_direction()
            if self.search.optical_above_threshold:
                self._request(info)
        if me is not None and self.home is not None:
            on_board = self.record.bytes_delivered if self.upload_complete else None
            for tx in self.home.step(info.t_us, inbox, flight, me, self.rss.report, on_board, self.message_id):
                self.context.publish(self.tx, tx.encode())
                self.message_id += 1
        frames = flight.step(info.t_us, inbox.payload(flight.out_key), me, direction,
                             searching and self.search.optical_above_threshold)
        if frames:
            self.context.publish(flight.in_key, frames)
        self._check_outcome(info)
        if me is None:
            return
        if searching and self.sensor_position is not None:
            self.record.sample(info.t_us, flight.search_since_us, me.position, self.sensor_position,
                               strength, self.search.o, self.search.optical_above_threshold)
        self._log(info, me, rf, strength, searching)

    def _log(self, info: StepInfo, me, rf: np.ndarray, strength: float, searching: bool) -> None:
        s, rec = self.search, self.record
        q = s.q + 30.0 if (searching and s.q is not None) else np.full(4, np.nan)  # dBW -> dBm
        since = self.flight.search_since_us
        # MuleStepRecord fields
        row = (info.t_us / 1e6, np.nan if since is None else (info.t_us - since) / 1e6, int(self.flight.phase),
               *me.position.tolist(), *me.velocity.tolist(), *(rf + 30.0).tolist(), *q.tolist(),
               strength, np.nan if not searching or s.o is None else s.o, *s.mu.tolist(),
               int(searching and s.optical_above_threshold), rec.last_eps[0], rec.last_eps[1],
               self.flight.hte.k, rec.bytes_delivered)
        self.context.defer(functools.partial(self.series.write, row))

    def finish(self, info: StepInfo, inbox: Inbox) -> dict:
        self.series.close()
        summary = summarise(self.record, self.p, self.flight, self.expected_bytes, self.chunk_count)
        if self.p.start_after is not None or self.p.base is not None:
            summary["started_s"] = None if self.handoff.started_us is None else self.handoff.started_us / 1e6
            summary["phase_events"] = self.events
        if self.handoff.failure:
            summary["failure_reason"] = f"never took off: {self.handoff.failure}"
        if self.home is not None:
            summary["delivery"] = delivery = self.home.summary(self.flight)
            if summary["failure_reason"] is None and not (delivery["complete"] and delivery["landed"]):
                summary["failure_reason"] = (
                    "never left for the base (its position unknown)" if delivery["return_started_s"] is None
                    else f"delivery incomplete: {delivery['bytes_acknowledged']} of {delivery['bytes_to_deliver']} "
                         f"bytes acknowledged by the base" if not delivery["complete"]
                    else "delivered but not landed by the end of the run")
        if self.p.plots:
            from mission.datamule.mule_plots import write_figures  # matplotlib only when plotting
            write_figures(Path(self.context.out_dir), self.context.name, self.sensor_position,
                          self.context.plot_format)
        return summary

    def close(self) -> None:
        self.series.close()


def create(context: ParticipantContext) -> DataMule:
    return DataMule(context)
