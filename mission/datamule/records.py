"""The data-mule missions' CSV records: ``<mule>.csv``, ``<tracker>.csv``, ``<tracker>_optical.csv``.

Each class is the one declaration of its file's columns (bridge.records).
"""

from __future__ import annotations

from bridge.records import column, record

_BOOL = "1/0"


@record
class MuleStepRecord:
    """``<name>.csv`` of the data mule (mission.datamule.datamule_mission, Sec. 4.3.4): one row per step."""

    t_s: float = column("sim time", unit="s")
    t_search_s: float = column("time since the search started (nan before)", unit="s")
    phase: int = column("mission.datamule.mule_flight.Phase: 0 PREFLIGHT, 1 TAKEOFF, 2 SETTLE, 3 SEARCH, 4 RETURN, 5 DELIVER, 6 LANDING")
    x_m: float = column("mule position x (mocap)", unit="m", frame="ENU")
    y_m: float = column("mule position y (mocap)", unit="m", frame="ENU")
    z_m: float = column("mule position z (mocap)", unit="m", frame="ENU")
    vx_mps: float = column("mule velocity x", unit="m/s", frame="ENU")
    vy_mps: float = column("mule velocity y", unit="m/s", frame="ENU")
    vz_mps: float = column("mule velocity z", unit="m/s", frame="ENU")
    rss1_dbm: float = column("RSS of arm antenna 1 this step", unit="dBm")
    rss2_dbm: float = column("RSS of arm antenna 2 this step", unit="dBm")
    rss3_dbm: float = column("RSS of arm antenna 3 this step", unit="dBm")
    rss4_dbm: float = column("RSS of arm antenna 4 this step", unit="dBm")
    q1_dbm: float = column("average RSS q of antenna 1, (4.43) (nan outside the search)", unit="dBm")
    q2_dbm: float = column("average RSS q of antenna 2, (4.43)", unit="dBm")
    q3_dbm: float = column("average RSS q of antenna 3, (4.43)", unit="dBm")
    q4_dbm: float = column("average RSS q of antenna 4, (4.43)", unit="dBm")
    p_ow_dbm: float = column("optical strength received this step", unit="dBm")
    o_dbm: float = column("average optical strength o, (4.47) (nan outside the search)", unit="dBm")
    mu_x_m: float = column("direction estimate mu x, (4.46)", unit="m", frame="ENU")
    mu_y_m: float = column("direction estimate mu y", unit="m", frame="ENU")
    mu_z_m: float = column("direction estimate mu z", unit="m", frame="ENU")
    hover: int = column("searching with o above tau_OW (hovering)", unit=_BOOL)
    eps_xy: float = column("proximity index Delta_xy / Delta_xy0 of (4.48) (nan before the search)")
    eps_z: float = column("proximity index Delta_z / Delta_z0 of (4.48)")
    k_hat_mps2: float = column("hover-thrust estimate k (thrust per unit mass of normalised command 1)",
                               unit="m/s²")
    delivered_bytes: int = column("payload bytes the sensor's upload delivered so far", unit="B")


@record
class TrackingStepRecord:
    """``<name>.csv`` of the optical tracking (mission.datamule.tracking_mission, Sec. 4.2.5):
    one row per fresh receiver measurement."""

    t_s: float = column("sim time of the measurement", unit="s")
    t_after_start_s: float = column("sim time since the receiver started (summary.json start.started_s; "
                                    "0 with start = \"here\")", unit="s")
    rx_x_m: float = column("receiver position x (truth)", unit="m", frame="ENU")
    rx_y_m: float = column("receiver position y (truth)", unit="m", frame="ENU")
    rx_theta_rad: float = column("receiver heading (truth)", unit="rad", frame="ENU")
    est_x_m: float = column("particle filter estimate x", unit="m", frame="ENU")
    est_y_m: float = column("particle filter estimate y", unit="m", frame="ENU")
    est_theta_rad: float = column("particle filter estimate of the heading", unit="rad", frame="ENU")
    z_omega_radps: float = column("measured turn rate z_omega, (4.14)", unit="rad/s")
    z_r_m: float = column("measured range z_r, (4.15)", unit="m")
    z_b_rad: float = column("measured bearing z_b, (4.16)", unit="rad")
    r_m: float = column("true range", unit="m")
    b_rad: float = column("true bearing", unit="rad")
    tx_x_m: float = column("transmitter (quadrotor) position x", unit="m", frame="ENU")
    tx_y_m: float = column("transmitter position y", unit="m", frame="ENU")
    tx_z_m: float = column("transmitter position z", unit="m", frame="ENU")
    ref_x_m: float = column("tracking reference position x (Alg. 4.5)", unit="m", frame="ENU")
    ref_y_m: float = column("tracking reference position y", unit="m", frame="ENU")
    ref_z_m: float = column("tracking reference position z", unit="m", frame="ENU")
    u_x_mps2: float = column("commanded acceleration x", unit="m/s²", frame="ENU")
    u_y_mps2: float = column("commanded acceleration y", unit="m/s²", frame="ENU")
    u_z_mps2: float = column("commanded acceleration z", unit="m/s²", frame="ENU")
    in_cone_est: bool = column("the estimate is inside the connectivity cone", unit=_BOOL)
    pan_rad: float = column("gimbal pan command, (4.28)", unit="rad")
    tilt_rad: float = column("gimbal tilt command, (4.28)", unit="rad")
    offboard: bool = column("the quadrotor is in offboard control", unit=_BOOL)
    resampled: bool = column("the particle filter resampled this step (Alg. 4.2)", unit=_BOOL)


@record
class OpticalStepRecord:
    """``<name>_optical.csv`` of the optical tracking: the channel's downlink and uplink reports of each step."""

    t_s: float = column("sim time of the reports", unit="s")
    t_after_start_s: float = column("sim time since the receiver started", unit="s")
    distance_m: float = column("transmitter-receiver distance", unit="m")
    phi_rad: float = column("pointing error of the source, phi", unit="rad")
    psi_rad: float = column("incidence angle at the detector, psi", unit="rad")
    down_bps: float = column("downlink bit rate, (4.9)", unit="bit/s")
    up_bps: float = column("uplink bit rate, (4.9)", unit="bit/s")
    in_cone: bool = column("the receiver is inside the connectivity cone", unit=_BOOL)
    down_link: bool = column("the downlink carries payloads (bit rate >= B_min)", unit=_BOOL)
