"""Optical tracking and pointing participant of Sec. 4.2: Algorithm 4.5 flown through MAVLink.

Each step:

1. sense (4.14)-(4.16): turn rate, horizontal range and bearing of the receiver, from the
   receiver's and the transmitter's ground truth (``state/<rx>``, ``state/<tx>``) with noise
   from this participant's generator (:mod:`mission.datamule.measurements`);
2. estimate: the SIR particle filter (Alg. 4.1-4.2, N = 2000), predicted with the previous
   sample's z_omega over the step and weighted with the new range and bearing;
3. control: Algorithm 4.5 on the estimate (:func:`mission.datamule.tracking.tracking_command`)
   gives the acceleration u (4.22) and the gimbal pan/tilt (4.28); u is flown as roll,
   pitch and thrust by dynamic inversion (2.50) over SET_ATTITUDE_TARGET
   (the kit's :class:`mission.kit.link.OffboardLink`), pan/tilt is reported on ``mission/<tx>/gimbal``;
4. observe the link: the channel service's ``net/optical/<tx>/<rx>`` (downlink) and
   ``net/optical/<rx>/<tx>`` (uplink) reports give the bit rate (4.9) achieved with the
   true geometry and the reported gimbal, and the in-cone flag (Alg. 4.3 on the truth).

With ``start = "sweep"`` the experiment is preceded by a staging flight from the pad to
the seed's start of Fig. 4.11 (:mod:`mission.datamule.staging`); the receiver waits for
``mission/<name>/start`` and every time in the outputs counts from that start.

The transmitter's own pose and velocity come from ``mocap/<tx>`` (velocity by the 6-tap
FIR differentiator), as in the lab. Outputs: ``<name>.csv`` (estimate, truth,
measurements, command per step), ``<name>_optical.csv`` (the channel's reports), the
summary (t_s, bit rates after t_s, filter errors, pointing error) and Figs. 4.7-4.10.
"""

from __future__ import annotations

import logging
import math
from pathlib import Path

import numpy as np

from bridge.geometry import heading_from_quaternion, rotation_from_quaternion, wrap_pi
from bridge.inbox import Inbox
from bridge.participant import ParticipantContext, StepInfo
from bridge.schemas import net
from bridge.schemas.keys import gimbal_key, start_key
from bridge.schemas.keys import state as state_key
from bridge.schemas.state import BodyState
from bridge.timeseries import TimeSeriesWriter
from channel.cone import connectivity_cone
from channel.params import OpticalParams, load
from mission.datamule.measurements import Sigmas, measure
from mission.datamule.particle_filter import FilterConfig, ParticleFilter, initial_particles
from mission.datamule.staging import Staging, sweep_start
from mission.datamule.tracking_params import Params
from mission.datamule.records import OpticalStepRecord, TrackingStepRecord
from mission.datamule.tracking_summary import summarise
from mission.datamule.tracking import InversionConfig, TrackingGains, acceleration_to_attitude, tracking_command
from mission.kit.bodies import BodyTracker
from mission.kit.link import OffboardLink
from vehicles.params import load_quadrotor_params

__all__ = ["TrackingMission", "Params", "create"]  # Params: what the SDK parses the params into

log = logging.getLogger(__name__)



class TrackingMission:
    """The tracking and pointing participant (module docstring)."""

    def __init__(self, context: ParticipantContext) -> None:
        p = self.p = context.params
        self.context = context
        dt = context.step_us * 1e-6
        self.filter_config = FilterConfig(p.particles, p.threshold_fraction * p.particles, p.sigma_r_m,
                                          p.sigma_b_rad, p.sigma_omega_rad_s, p.speed_m_s, dt)
        self.sigmas = Sigmas(p.sigma_r_m, p.sigma_b_rad, p.sigma_omega_rad_s)
        self.cone = connectivity_cone(load(OpticalParams, p.optical_preset, {}), p.min_bit_rate_bps,
                                      math.radians(p.max_pointing_error_deg))
        self.gains = TrackingGains(np.asarray(p.k_p, float), np.asarray(p.k_v, float))
        quad = load_quadrotor_params()
        self.inversion = InversionConfig(quad.mass_kg, p.max_total_thrust_n or quad.max_total_thrust_n,
                                         math.radians(p.max_tilt_deg), p.drag_compensation_n_s_per_m,
                                         p.form_drag_compensation_kg_per_m, gravity=quad.gravity_m_s2)
        self.hover = quad.mass_kg * quad.gravity_m_s2 / self.inversion.max_total_thrust_n
        self.link = OffboardLink(p.system_id, context)
        self.mav = self.link.mav
        self.offboard_since_us: int | None = None
        self.own = BodyTracker((p.tx,))
        self.rx_key, self.tx_key = state_key(p.rx), state_key(p.tx)
        self.down_key, self.up_key = net.optical_key(p.tx, p.rx), net.optical_key(p.rx, p.tx)
        self.gimbal_key = gimbal_key(p.tx)
        self.start_key = start_key(context.name)
        self.publishes = (*self.link.publishes, self.gimbal_key) + ((self.start_key,) if p.start == "sweep" else ())
        self.t0_us: int | None = 0 if p.start == "here" else None
        self.staging: Staging | None = None
        self.start_info: dict | None = None
        self.start_rng = context.rng("start")
        self.subscribes = {**self.own.subscribes, **self.link.subscribes,
                           self.rx_key: BodyState.decode, self.tx_key: BodyState.decode,
                           self.down_key: net.OpticalReport.decode, self.up_key: net.OpticalReport.decode}
        self.measure_rng = context.rng("measurements")
        self.filter_rng = context.rng("filter")
        self.pf: ParticleFilter | None = None
        self.last_z_omega = 0.0
        self.last_meas_us = -1
        self.errors: list[tuple[float, float, float, float]] = []
        self.optical: list[tuple] = []
        self.pending_down: dict[int, net.OpticalReport] = {}
        self.phi_est: list[float] = []
        out = Path(context.out_dir)
        self.series = TimeSeriesWriter(out / f"{context.name}.csv", TrackingStepRecord)
        self.optical_series = TimeSeriesWriter(out / f"{context.name}_optical.csv", OpticalStepRecord)
        self.first_in_cone_est_us: int | None = None

    # -- estimation ----------------------------------------------------------------------

    def _sense(self, rx: BodyState, tx: BodyState, p_tx_known: np.ndarray):
        """One measurement and filter update; the measurement and the estimate."""
        m = measure(rx, tx, self.sigmas, self.measure_rng)
        z = (m.z_r, m.z_b)
        if self.pf is None:
            sigma = (math.inf if self.p.prior_heading_deg is None
                     else math.radians(self.p.prior_heading_sigma_deg))
            mean = math.radians(self.p.prior_heading_deg or 0.0)
            self.pf = ParticleFilter(self.filter_config, initial_particles(
                self.filter_config, z, p_tx_known, mean, sigma, self.filter_rng))
            resampled = False
        else:
            c = self.filter_config
            resampled = self.pf.update(self.last_z_omega, z, p_tx_known, self.filter_rng.standard_normal(c.n),
                                       float(self.filter_rng.random()))
        self.last_z_omega = m.z_omega
        return m, self.pf.estimate(), resampled

    # -- step ----------------------------------------------------------------------------

    def step(self, info: StepInfo, inbox: Inbox) -> None:
        p = self.p
        self.own.update(inbox)
        self._take_optical(inbox)
        self.link.receive_from(inbox, info.t_us)
        me = self.own.get(p.tx)
        rx, tx = inbox.latest(self.rx_key, None), inbox.latest(self.tx_key, None)
        offboard = self.offboard_since_us is not None
        if not offboard:
            self.mav.attitude_setpoint(info.t_us, 0.0, 0.0, None, 0.0, self.hover)
            if me is not None and self.link.advance():
                self.offboard_since_us = info.t_us
        if self.t0_us is None:
            self._stage(info, me, rx, offboard)
            self._send()
            return
        if (rx is None or tx is None or me is None or rx.t_us == self.last_meas_us or rx.t_us < self.t0_us
                or (p.start == "sweep" and rx.t_us > self.t0_us + round(p.experiment_s * 1e6))):
            self._send()
            return
        self.last_meas_us = rx.t_us
        # own position at the measurement time from the (one sample old) mocap and its velocity
        p_known = me.position + me.velocity * ((rx.t_us - me.t_us) * 1e-6)
        m, est, resampled = self._sense(rx, tx, p_known)
        truth = (float(rx.position[0]), float(rx.position[1]), heading_from_quaternion(rx.attitude_q))
        t_rel = (rx.t_us - self.t0_us) / 1e6
        self.errors.append((t_rel, est[0] - truth[0], est[1] - truth[1], float(wrap_pi(est[2] - truth[2]))))
        point_at = rx.position if p.use_true_receiver else None
        cmd = tracking_command(me.position, me.velocity, est, p.speed_m_s, self.cone, self.gains,
                               point_at, p.point_outside_cone, p.approach_margin_m,
                               p.max_approach_speed_m_s)
        if cmd.in_cone and self.first_in_cone_est_us is None:
            self.first_in_cone_est_us = rx.t_us
        self.context.publish(self.gimbal_key, net.GimbalReport(info.t_us, cmd.pan, cmd.tilt).encode())
        if offboard:
            rotation = rotation_from_quaternion(me.attitude_q)
            roll, pitch, yaw_rate, thrust = acceleration_to_attitude(cmd.u, me.velocity, rotation, me.heading,
                                                                     self.inversion)
            self.mav.attitude_setpoint(info.t_us, roll, pitch, None, yaw_rate, thrust)
        # TrackingStepRecord fields
        self.series.write((rx.t_us / 1e6, t_rel, *truth, *(float(v) for v in est),
                           m.z_omega, m.z_r, m.z_b, m.r, m.b, *(float(v) for v in tx.position), *(float(v) for v in cmd.p_ref),
                           *(float(v) for v in cmd.u), cmd.in_cone, cmd.pan, cmd.tilt, offboard, resampled))
        self._send()

    def _stage(self, info: StepInfo, me, rx: BodyState | None, offboard: bool) -> None:
        """start = sweep: fly to the seed's start; once still there, start the receiver."""
        if me is None or rx is None:
            return
        if self.staging is None:
            k, d, target = sweep_start(self.context.seed, rx.position, self.cone.slant_height_m, self.start_rng)
            self.staging = Staging(target)
            self.start_info = {"k": k, "d_o_m": round(d, 4), "position_m": [round(float(v), 4) for v in target]}
        u = self.staging.command(info.t_us, me.position, me.velocity)
        if offboard:
            rotation = rotation_from_quaternion(me.attitude_q)
            roll, pitch, yaw_rate, thrust = acceleration_to_attitude(u, me.velocity, rotation, me.heading,
                                                                     self.inversion)
            self.mav.attitude_setpoint(info.t_us, roll, pitch, None, yaw_rate, thrust)
        if self.staging.done_us is not None:
            self.t0_us = info.t_us + info.dt_us   # the receiver moves from the next step's time on
            self.start_info["started_s"] = self.t0_us / 1e6
            self.context.publish(self.start_key, str(self.t0_us).encode())

    def _send(self) -> None:
        self.link.send()

    def _take_optical(self, inbox: Inbox) -> None:
        """Pair each step's downlink report with its uplink report (same t_us)."""
        for down in inbox.values(self.down_key):
            self.pending_down[down.t_us] = down
        for up in inbox.values(self.up_key):
            down = self.pending_down.pop(up.t_us, None)
            if down is None or self.t0_us is None or up.t_us < self.t0_us:
                continue
            if self.p.start == "sweep" and up.t_us > self.t0_us + round(self.p.experiment_s * 1e6):
                continue
            # OpticalStepRecord fields
            row = (down.t_us / 1e6, (down.t_us - self.t0_us) / 1e6, down.distance_m, down.phi_rad, down.psi_rad,
                   down.bit_rate_bps, up.bit_rate_bps, down.in_cone, down.link)
            self.optical.append(row)
            self.optical_series.write(row)

    # -- end -----------------------------------------------------------------------------

    def finish(self, info: StepInfo, inbox: Inbox) -> dict:
        p = self.p
        summary = summarise(p, self.cone, self.optical, self.errors, self.pf, {
            "offboard_since_s": None if self.offboard_since_us is None else self.offboard_since_us / 1e6,
            "start": self.start_info if p.start == "sweep" else "here",
            "first_in_estimated_cone_s": (None if self.first_in_cone_est_us is None
                                          else self.first_in_cone_est_us / 1e6),
            "start_s": self.t0_us / 1e6 if self.t0_us is not None else None,
            "refused_commands": self.link.refused,
        })
        t_s = summary["t_s"]
        self.series.close()
        self.optical_series.close()
        if p.plots and len(self.optical):
            try:
                from mission.datamule.plots import write_tracking_plots  # matplotlib only when plotting
                paths = write_tracking_plots(Path(self.context.out_dir), self.context.name, self.cone,
                                             t_s, p.min_bit_rate_bps, p.max_pointing_error_deg,
                                             self.context.plot_format)
                summary["plots"] = [path.name for path in paths]
            except Exception:  # a figure must not lose the run's summary
                log.exception("tracking plots failed")
        return summary

    def close(self) -> None:
        self.series.close()
        self.optical_series.close()


def create(context: ParticipantContext) -> TrackingMission:
    return TrackingMission(context)
