"""Radio batches, antenna placement and the directional pattern of Fig. 3.4.

Every node is padded to four antennas so that pairs vectorise as (N, 4, N, 4):
a ``"quad4"`` node has four directional antennas at the tips of its arms, boresight
along the arm (Fig. 3.4(a)); an ``"omni"`` node has four copies of one isotropic antenna
at its origin (base station, sensors, ground robots, Section 3.2.1).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bridge.geometry import rotation_from_yaw
from channel.params import AntennaParams

N_ANTENNAS = 4
RADIO_KINDS = ("omni", "quad4")


@dataclass(frozen=True)
class RadioBatch:
    """State of every radio-carrying body at one step.

    Attributes
    ----------
    positions : body origin, m, world ENU, shape (N, 3).
    rotations : body-to-world rotation matrices, shape (N, 3, 3).
    kinds : radio kind per node, ``"omni"`` or ``"quad4"``, length N.
    """

    positions: np.ndarray
    rotations: np.ndarray
    kinds: tuple[str, ...]

    def __post_init__(self) -> None:
        n = len(self.kinds)
        if self.positions.shape != (n, 3) or self.rotations.shape != (n, 3, 3):
            raise ValueError(
                f"RadioBatch: positions {self.positions.shape} and rotations "
                f"{self.rotations.shape} do not match {n} kinds"
            )
        bad = set(self.kinds) - set(RADIO_KINDS)
        if bad:
            raise ValueError(f"RadioBatch: unknown radio kinds {sorted(bad)}")

    @property
    def directional(self) -> np.ndarray:
        """Mask of nodes with directional arm antennas, bool, shape (N,)."""
        return np.array([k == "quad4" for k in self.kinds], dtype=bool)

    @classmethod
    def level(cls, positions: np.ndarray, kinds: tuple[str, ...] | list[str],
              yaw_rad: np.ndarray | None = None) -> RadioBatch:
        """Batch of level bodies (roll = pitch = 0) with optional yaw, rad, shape (N,)."""
        positions = np.asarray(positions, dtype=float).reshape(-1, 3)
        yaw = np.zeros(len(positions)) if yaw_rad is None else np.asarray(yaw_rad, float)
        return cls(positions, rotation_from_yaw(yaw), tuple(kinds))


@dataclass(frozen=True)
class AntennaGeometry:
    """World-frame antenna placement of a batch.

    Attributes
    ----------
    positions : antenna phase centres, m, world ENU, shape (N, 4, 3).
    boresights : unit boresight vectors, world ENU, shape (N, 4, 3)
        (zero for omnidirectional nodes).
    directional : nodes with directional antennas, bool, shape (N,).
    """

    positions: np.ndarray
    boresights: np.ndarray
    directional: np.ndarray


def body_antenna_layout(params: AntennaParams) -> tuple[np.ndarray, np.ndarray]:
    """Arm-tip antenna positions and boresights in the body frame, Fig. 3.4(a).

    Returns
    -------
    positions : m, body frame, shape (4, 3).
    boresights : unit vectors, body frame, shape (4, 3).
    """
    az = np.deg2rad(np.asarray(params.arm_azimuths_deg, dtype=float))
    if az.shape != (N_ANTENNAS,):
        raise ValueError(f"need {N_ANTENNAS} arm azimuths, got {az.shape}")
    bore = np.stack([np.cos(az), np.sin(az), np.zeros_like(az)], axis=-1)
    return params.arm_length_m * bore, bore


def antenna_geometry(radios: RadioBatch, params: AntennaParams) -> AntennaGeometry:
    """Place every antenna of the batch in the world frame from the body attitude."""
    pos_b, bore_b = body_antenna_layout(params)
    directional = radios.directional
    mask = directional[:, None, None]
    # p_k = p + R b_k ; boresight_k = R u_k (body -> world)
    offsets = np.einsum("nij,kj->nki", radios.rotations, pos_b) * mask
    bores = np.einsum("nij,kj->nki", radios.rotations, bore_b) * mask
    return AntennaGeometry(radios.positions[:, None, :] + offsets, bores, directional)


def directional_gain_db(cos_off_boresight: np.ndarray, params: AntennaParams,
                        out: np.ndarray | None = None) -> np.ndarray:
    """Gain of one arm antenna, dBi, peak ``params.peak_gain_dbi`` (0 dB: G <= 1, Section 3.2.1).

    A circularly symmetric parabolic-in-dB main lobe with a floor (the 3GPP
    TR 38.901 element shape): ``-min(12 (theta / theta_3dB)^2, A_m)``, where theta is the
    angle off boresight and theta_3dB the 45 deg main lobe of Fig. 3.4(b), identical in
    the x-y and x-z planes. The one implementation of the pattern: the reference
    (:func:`channel.rf.antenna_pair_rss`) and the per-step kernel
    (:mod:`channel.rf_kernel`, which passes ``out=cos_off_boresight`` to reuse its
    temporary) both call it.

    Parameters
    ----------
    cos_off_boresight : cosine of the angle off boresight, any shape and float dtype.
    params : antenna parameters (main lobe width, floor).
    out : array of the same shape and dtype to write the gain into (may be
        ``cos_off_boresight`` itself); a new array when None.
    """
    theta = np.clip(cos_off_boresight, -1.0, 1.0, out=out)
    np.arccos(theta, out=theta)
    theta *= np.sqrt(12.0) / np.deg2rad(params.main_lobe_deg)
    theta *= theta
    np.minimum(theta, params.max_attenuation_db, out=theta)
    theta *= -1.0
    if params.normalisation != "peak":
        theta += params.peak_gain_dbi
    return theta
