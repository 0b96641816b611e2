"""Optical transceiver axes and the link geometry of every optical pair.

A transmitter is pointed by a pan-tilt gimbal (its mission reports pan and tilt, the
pointing error phi follows from geometry, Fig. 4.1(a), (4.28)) or fixed looking down on
a quadrotor / up on a ground node (Section 4.3.1, (4.37)). Each optical node has one
transceiver whose emitter and detector share the same axis, so the same matrices give
the downlink (aerial -> ground) and the uplink (ground -> aerial).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bridge.geometry import heading_of_vector
from channel.optical import bit_rate, received_power, signal_strength_db
from channel.params import OpticalParams


def gimbal_axis(pan_rad: np.ndarray, tilt_rad: np.ndarray,
                rotations: np.ndarray | None = None) -> np.ndarray:
    """Beam axis of a pan-tilt gimbal, unit vector, shape (..., 3).

    Pan is the azimuth from +x about +z, tilt the depression below the horizontal, as in
    (4.28): ``[cos t cos p, cos t sin p, -sin t]``. Pan = tilt = 0 looks along +x.
    Without ``rotations`` the angles are world-frame (a stabilised gimbal, as the
    dissertation assumes); with body-to-world ``rotations`` (..., 3, 3) they are body-frame.
    """
    pan, tilt = np.asarray(pan_rad, float), np.asarray(tilt_rad, float)
    axis = np.stack([np.cos(tilt) * np.cos(pan), np.cos(tilt) * np.sin(pan), -np.sin(tilt)], -1)
    if rotations is None:
        return axis
    return np.einsum("...ij,...j->...i", rotations, axis)


def pan_tilt_towards(p_tx: np.ndarray, p_rx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World-frame pan and tilt that point the beam at the receiver, rad, (4.28)."""
    delta = np.asarray(p_rx, float) - np.asarray(p_tx, float)
    pan = heading_of_vector(delta)
    tilt = np.arcsin(np.clip(-delta[..., 2] / np.linalg.norm(delta, axis=-1), -1.0, 1.0))
    return pan, tilt


def fixed_axis(rotations: np.ndarray, looking: str) -> np.ndarray:
    """Axis of a body-fixed transceiver looking ``"down"`` (-z body) or ``"up"`` (+z body)."""
    sign = {"down": -1.0, "up": 1.0}[looking]
    return sign * np.asarray(rotations)[..., :, 2]


def _angle(axis: np.ndarray, direction: np.ndarray) -> np.ndarray:
    cos = np.einsum("...c,...c->...", axis, direction)
    return np.arccos(np.clip(cos, -1.0, 1.0))


def link_angles(p_tx: np.ndarray, axis_tx: np.ndarray, p_rx: np.ndarray,
                axis_rx: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Distance d, pointing error phi and incidence angle psi of a link, Fig. 4.1(b).

    All inputs broadcast over leading axes, (..., 3), m and unit vectors, world ENU.
    Returns d (m), phi and psi (rad).
    """
    delta = np.asarray(p_rx, float) - np.asarray(p_tx, float)
    d = np.linalg.norm(delta, axis=-1)
    u = delta / np.maximum(d, 1e-12)[..., None]
    return d, _angle(axis_tx, u), _angle(axis_rx, -u)


@dataclass(frozen=True)
class OpticalLinks:
    """Optical measurements of every directed pair, ``[tx, rx]``, shape (N, N) each.

    Attributes
    ----------
    distance : m.
    phi : transmitter pointing error, rad.
    psi : receiver angle of incidence, rad.
    power_w : received optical power, W, (4.4); 0 outside the FOV and on the diagonal.
    strength_db : optical signal strength, dBW, (4.37) (``-inf`` where no light).
    bit_rate : bit rate at the target BER, bit/s, (4.9).
    """

    distance: np.ndarray
    phi: np.ndarray
    psi: np.ndarray
    power_w: np.ndarray
    strength_db: np.ndarray
    bit_rate: np.ndarray


def optical_links(positions: np.ndarray, axes: np.ndarray, params: OpticalParams,
                  active: np.ndarray | None = None, ber: float | None = None,
                  zeta_db: np.ndarray | float = 0.0) -> OpticalLinks:
    """Optical link budget of every pair of transceivers, (4.1)-(4.9), (4.37).

    Parameters
    ----------
    positions : transceiver positions, m, world ENU, shape (N, 3).
    axes : transceiver axes (gimbal or fixed), unit vectors, shape (N, 3).
    params : optical parameters, e.g. ``load_optical("optical_table_4_1")``.
    active : transmitters whose beam is on (bool, (N,)); an off beam sends nothing.
    zeta_db : background term of (4.37), dB, scalar or (N, N) (e.g. drawn from the rng).
    """
    d, phi, psi = link_angles(positions[:, None, :], axes[:, None, :],
                              positions[None, :, :], axes[None, :, :])
    power = received_power(np.maximum(d, 1e-9), phi, psi, params)
    np.fill_diagonal(power, 0.0)
    if active is not None:
        power = power * np.asarray(active, bool)[:, None]
    return OpticalLinks(d, phi, psi, power, signal_strength_db(power, zeta_db),
                        bit_rate(power, params, ber))
