"""Log-normal shadowing chi of (3.18), independent or correlated in time or space.

chi is drawn per antenna pair, shape (N, 4, N, 4), and is reciprocal:
``chi[i, k, j, l] == chi[j, l, i, k]`` so that RSS_{n_i,n_j} = RSS_{n_j,n_i} as Section
3.2.3 assumes. Arm antennas about 2 lambda apart fade roughly independently (Section
4.3.1), so each arm antenna gets its own draw; an omnidirectional node's four padded
antennas share one draw, so it gains nothing from diversity it does not have.
Correlation is a first-order Gauss-Markov process,
``chi' = rho chi + sqrt(1 - rho^2) sigma z``, with rho from time (``exp(-dt / tau)``)
or from the distance moved (Gudmundson, ``exp(-delta / d_corr)``).
"""

from __future__ import annotations

import numpy as np

from channel.antenna import N_ANTENNAS


def _antenna_index(directional: np.ndarray) -> tuple[int, np.ndarray]:
    """Number of distinct antennas and the distinct antenna of each padded slot (N*4,)."""
    per_node = np.where(directional, N_ANTENNAS, 1)
    first = np.concatenate([[0], np.cumsum(per_node)[:-1]])
    k = np.arange(N_ANTENNAS)[None, :] * directional[:, None]
    return int(per_node.sum()), (first[:, None] + k).ravel()


def draw_shadowing(rng: np.random.Generator, directional: np.ndarray,
                   sigma_db: float, per_antenna: bool = True) -> np.ndarray:
    """Independent reciprocal shadowing, dB, float32, shape (N, 4, N, 4), std sigma.

    Parameters
    ----------
    rng : the participant's seeded generator (the only source of randomness).
    directional : nodes with four independent antennas, bool, shape (N,).
    sigma_db : standard deviation sigma of (3.18), dB.
    per_antenna : if False, one draw per node pair shared by all its antennas.
    """
    n = directional.shape[0]
    if per_antenna:
        m, idx = _antenna_index(directional)
        sym = draw_distinct_shadowing(rng, m, sigma_db)
        return sym[np.ix_(idx, idx)].reshape(n, N_ANTENNAS, n, N_ANTENNAS)
    z = rng.standard_normal((n, n), dtype=np.float32)
    sym = (z + z.T) * np.float32(sigma_db / np.sqrt(2.0))
    return np.broadcast_to(sym[:, None, :, None], (n, N_ANTENNAS, n, N_ANTENNAS)).copy()


def temporal_correlation(dt_s: float, tau_s: float) -> float:
    """Step-to-step correlation of a Gauss-Markov shadowing with time constant tau, s."""
    return float(np.exp(-dt_s / tau_s)) if tau_s > 0 else 0.0


def spatial_correlation(displacement_m: np.ndarray, decorrelation_m: float) -> np.ndarray:
    """Gudmundson correlation per node pair, shape (N, 1, N, 1).

    The pair's shadowing decorrelates with the distance both ends moved this step,
    ``exp(-(|dp_i| + |dp_j|) / d_corr)``.

    Parameters
    ----------
    displacement_m : distance each node moved since the last draw, m, shape (N,).
    decorrelation_m : decorrelation distance d_corr, m.
    """
    moved = displacement_m[:, None] + displacement_m[None, :]
    return np.exp(-moved / decorrelation_m)[:, None, :, None]


def evolve_shadowing(previous_db: np.ndarray, rng: np.random.Generator,
                     directional: np.ndarray, sigma_db: float,
                     rho: float | np.ndarray, per_antenna: bool = True) -> np.ndarray:
    """Next correlated shadowing sample, dB, same shape and variance as ``previous_db``.

    ``rho = 0`` gives independent draws, ``rho = 1`` frozen shadowing.
    """
    fresh = draw_shadowing(rng, directional, sigma_db, per_antenna)
    rho = np.asarray(rho, dtype=np.float32)
    fresh *= np.sqrt(np.float32(1.0) - rho * rho)
    fresh += rho * previous_db
    return fresh


def draw_distinct_shadowing(rng: np.random.Generator, n_antennas: int, sigma_db: float) -> np.ndarray:
    """Independent reciprocal shadowing on distinct antennas, dB, float32, (M, M), std sigma.

    The compact form of :func:`draw_shadowing` (same draws from ``rng``, so the same
    values): entry ``[a, b]`` is chi between distinct antennas a and b
    (:class:`channel.rf_kernel.AntennaIndex`), symmetric as (3.18) is reciprocal.
    """
    z = rng.standard_normal((n_antennas, n_antennas), dtype=np.float32)
    return (z + z.T) * np.float32(sigma_db / np.sqrt(2.0))


def evolve_distinct_shadowing(previous_db: np.ndarray, rng: np.random.Generator,
                              sigma_db: float, rho: float | np.ndarray) -> np.ndarray:
    """:func:`evolve_shadowing` on the compact (M, M) form, same draws and values.

    ``rho`` is a scalar or an (M, M) array on distinct antenna pairs.
    """
    fresh = draw_distinct_shadowing(rng, previous_db.shape[0], sigma_db)
    rho = np.asarray(rho, dtype=np.float32)
    fresh *= np.sqrt(np.float32(1.0) - rho * rho)
    fresh += rho * previous_db
    return fresh
