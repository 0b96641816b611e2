"""IM/DD line-of-sight optical wireless link, (4.1)-(4.10) and (4.37).

Pure, vectorised functions of the pointing error phi (angle between the source axis
and the line to the receiver) and the angle of incidence psi (angle between the
receiver axis and the line to the transmitter), both in radians, and the distance d, m.
"""

from __future__ import annotations

import numpy as np
from scipy.special import ndtri, ndtr

from channel.params import ELECTRON_CHARGE_C, OpticalParams


def lambert_order(half_power_angle_rad: float | np.ndarray) -> np.ndarray:
    """Lambert mode number m = -ln 2 / ln(cos Phi_1/2), below (4.1)."""
    return -np.log(2.0) / np.log(np.cos(half_power_angle_rad))


def irradiance(distance_m: np.ndarray, phi_rad: np.ndarray, params: OpticalParams) -> np.ndarray:
    """Source irradiance I_s(d, phi) = P (m + 1) / (2 pi d^2) cos^m phi, W/m^2, (4.1).

    Zero behind the source (|phi| >= 90 deg).
    """
    m = lambert_order(np.deg2rad(params.half_power_angle_deg))
    cos_phi = np.maximum(np.cos(phi_rad), 0.0)
    d = np.asarray(distance_m, dtype=float)
    return params.tx_power_w * (m + 1.0) / (2.0 * np.pi * d * d) * cos_phi ** m


def concentrator_gain(psi_rad: np.ndarray, params: OpticalParams) -> np.ndarray:
    """Ideal concentrator gain g(psi) = n^2 / sin^2 Psi_c inside the FOV, else 0, (4.3)."""
    fov = np.deg2rad(params.fov_half_angle_deg)
    gain = params.refractive_index ** 2 / np.sin(fov) ** 2
    return np.where(np.abs(psi_rad) <= fov, gain, 0.0)


def effective_area(psi_rad: np.ndarray, params: OpticalParams) -> np.ndarray:
    """Effective collection area A_eff(psi) = g(psi) A cos psi, m^2, (4.2)."""
    return concentrator_gain(psi_rad, params) * params.area_m2 * np.maximum(np.cos(psi_rad), 0.0)


def received_power(distance_m: np.ndarray, phi_rad: np.ndarray, psi_rad: np.ndarray,
                   params: OpticalParams) -> np.ndarray:
    """Received optical power P_Rx = I_s A_eff, W, (4.4)."""
    return irradiance(distance_m, phi_rad, params) * effective_area(psi_rad, params)


def photocurrent(received_power_w: np.ndarray, params: OpticalParams) -> np.ndarray:
    """Photocurrent I_p = R P_Rx, A, (4.5)."""
    return params.responsivity_a_per_w * np.asarray(received_power_w)


def ambient_power(params: OpticalParams) -> float:
    """Ambient optical power at the receiver P_n = p_n Delta-lambda T_0 A n^2, W, (4.6)."""
    return (params.ambient_irradiance_w_per_nm_m2 * params.filter_bandwidth_nm
            * params.filter_transmission * params.area_m2 * params.refractive_index ** 2)


def noise_variance(bit_rate_bps: np.ndarray, params: OpticalParams) -> np.ndarray:
    """Ambient shot-noise variance sigma^2 = 2 q R P_n B, A^2, (4.7)."""
    return (2.0 * ELECTRON_CHARGE_C * params.responsivity_a_per_w * ambient_power(params)
            * np.asarray(bit_rate_bps))


def snr(received_power_w: np.ndarray, bit_rate_bps: np.ndarray, params: OpticalParams) -> np.ndarray:
    """Electrical SNR = I_p^2 / sigma^2 (linear), (4.8)."""
    ip = photocurrent(received_power_w, params)
    return ip * ip / noise_variance(bit_rate_bps, params)


def ber_ook(snr_linear: np.ndarray) -> np.ndarray:
    """OOK bit-error rate BER = Q(sqrt(SNR)), below (4.8)."""
    return ndtr(-np.sqrt(np.maximum(snr_linear, 0.0)))


def q_inverse(ber: float | np.ndarray) -> np.ndarray:
    """Inverse Q-function Q^-1(BER), e.g. 3.719 for 1e-4."""
    return -ndtri(np.asarray(ber, dtype=float))


def bit_rate(received_power_w: np.ndarray, params: OpticalParams,
             ber: float | None = None) -> np.ndarray:
    """Bit rate reaching the target BER, B = [I_p / Q^-1(BER)]^2 / (2 q R P_n), bit/s, (4.9)."""
    ber = params.ber if ber is None else ber
    ip = photocurrent(received_power_w, params)
    return (ip / q_inverse(ber)) ** 2 / (
        2.0 * ELECTRON_CHARGE_C * params.responsivity_a_per_w * ambient_power(params))


def link_range(bit_rate_bps: float | np.ndarray, phi_rad: float | np.ndarray,
               params: OpticalParams, ber: float | None = None,
               psi_rad: float | np.ndarray | None = None) -> np.ndarray:
    """Range d reaching ``bit_rate_bps`` at the target BER, m, (4.10).

    ``psi_rad`` defaults to the FOV edge Psi_c: the range along the cone's slant,
    which is how Section 4.1.1 gets d = 4.05, 3.67, 2.61 m (phi = 0, 25, 50 deg).
    """
    ber = params.ber if ber is None else ber
    psi = np.deg2rad(params.fov_half_angle_deg) if psi_rad is None else psi_rad
    m = lambert_order(np.deg2rad(params.half_power_angle_deg))
    a_eff = effective_area(psi, params)
    cos_phi = np.maximum(np.cos(phi_rad), 0.0)
    first = (params.responsivity_a_per_w
             / (2.0 * ELECTRON_CHARGE_C * ambient_power(params) * np.asarray(bit_rate_bps))) ** 0.25
    second = (a_eff * params.tx_power_w * (m + 1.0) * cos_phi ** m
              / (2.0 * np.pi * q_inverse(ber))) ** 0.5
    return first * second


def signal_strength_db(received_power_w: np.ndarray, zeta_db: np.ndarray | float = 0.0) -> np.ndarray:
    """Optical signal strength P_OW = 10 log10(I_s A_eff) + zeta, dBW, (4.37).

    ``-inf`` where no light reaches the detector (outside its FOV, behind the source).
    """
    with np.errstate(divide="ignore"):
        return 10.0 * np.log10(np.asarray(received_power_w)) + zeta_db


def packet_error_rate(ber: np.ndarray, packet_bytes: int | np.ndarray) -> np.ndarray:
    """Probability that a packet of ``packet_bytes`` has a bit error, 1 - (1 - BER)^(8 n)."""
    bits = 8.0 * np.asarray(packet_bytes, dtype=float)
    return -np.expm1(bits * np.log1p(-np.minimum(np.asarray(ber, dtype=float), 1.0 - 1e-16)))
