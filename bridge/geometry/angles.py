"""Planar angles: wrapping to (-pi, pi] and the heading of a vector, ENU.

Headings are ENU radians: 0 faces east (+x) and the angle grows counter-clockwise seen
from above, as the unicycle heading theta_i of (3.3), the bearing of (4.16) and the pan
angle alpha of (4.28). NED headings (0 north, clockwise) are converted in
:mod:`bridge.geometry.frames` only.

Both functions take one angle or vector on Python floats and a batch on numpy arrays; the
wrap is exact on either path, so both give the same bits.
"""

from __future__ import annotations

import math

import numpy as np

_TWO_PI = 2.0 * math.pi


def wrap_pi(angle):
    """Angle(s), rad, wrapped to (-pi, pi]: ``angle - 2 pi k`` for the integer k that fits.

    The heading errors of (3.11) (the robot turns the short way), of the yaw in e_R of
    (4.41) and the bearing innovation of (4.16)-(4.19) are wrapped with it. The result is
    exact: IEEE ``remainder`` for a float; for arrays the exact ``fmod`` and one exact
    (Sterbenz) correction by 2 pi, which gives the same bits. The modular form
    ``(a + pi) % (2 pi) - pi`` is not exact: it rounds ``a + pi`` (half an ulp of
    |a| + pi, 2e-16 rad for |a| < pi) at every call. Infinity and NaN give NaN.

    Parameters
    ----------
    angle : float or array_like
        rad, any shape.

    Returns
    -------
    float or numpy.ndarray
        A float for a scalar, otherwise an array of the input's shape.
    """
    if isinstance(angle, (float, int)) or np.ndim(angle) == 0:
        angle = float(angle)
        if not math.isfinite(angle):
            return math.nan
        wrapped = math.remainder(angle, _TWO_PI)
        return math.pi if wrapped == -math.pi else wrapped
    with np.errstate(invalid="ignore"):  # fmod(inf) is NaN, as documented
        r = np.fmod(np.asarray(angle, dtype=float), _TWO_PI)
    r = np.where(r > math.pi, r - _TWO_PI, r)
    return np.where(r <= -math.pi, r + _TWO_PI, r)


def heading_of_vector(v):
    """ENU heading of the horizontal part of ``v``, ``atan2(v_y, v_x)``, rad, in [-pi, pi].

    The direction a unicycle (3.3) moving along ``v`` faces, the bearing (4.16) of the
    offset p_Rx - p_Tx, the pan angle alpha (4.28); of a rotation's first column, the
    heading of the body x axis (:func:`bridge.geometry.heading_from_quaternion`). The zero
    vector has heading 0.

    Parameters
    ----------
    v : array_like
        Vectors of 2 or more components (x, y, ...), shape (..., k); only x and y are used.

    Returns
    -------
    float or numpy.ndarray
        A float for one vector, otherwise an array of the batch shape.
    """
    if isinstance(v, (tuple, list)) and len(v) >= 2 and not isinstance(v[0], (tuple, list)):
        return math.atan2(float(v[1]), float(v[0]))
    v = np.asarray(v, dtype=float)
    if v.ndim == 0 or v.shape[-1] < 2:
        raise ValueError(f"a heading needs a vector of at least 2 components, got shape {v.shape}")
    if v.ndim == 1:
        return math.atan2(float(v[1]), float(v[0]))
    return np.arctan2(v[..., 1], v[..., 0])
