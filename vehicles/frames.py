"""Former home of the frame conversions, now :mod:`bridge.geometry`; the old names remain.

``vehicles/mav/`` and ``mission/`` still import these names from here; new code imports
:mod:`bridge.geometry` (the same functions under their names there). This module holds no
formula of its own: every name below is the geometry module's function.
"""

from __future__ import annotations

from bridge.geometry import (T_ENU_NED, T_FLU_FRD, enu_to_ned, euler_zxy_from_quaternion,
                             euler_zyx_frd_to_flu, euler_zyx_flu_to_frd,
                             euler_zyx_from_quaternion, flu_to_frd, frd_to_flu, ned_to_enu,
                             quaternion_enu_flu_to_ned_frd, quaternion_from_euler_zxy,
                             quaternion_from_euler_zyx, quaternion_multiply,
                             quaternion_ned_frd_to_enu_flu, quaternion_normalize,
                             rotation_enu_flu_to_ned_frd, rotation_from_quaternion,
                             rotation_ned_frd_to_enu_flu, wrap_pi, yaw_enu_to_ned,
                             yaw_ned_to_enu)

quat_multiply = quaternion_multiply
quat_normalize = quaternion_normalize
quat_to_rotmat = rotation_from_quaternion
quat_from_euler = quaternion_from_euler_zyx
euler_from_quat = euler_zyx_from_quaternion
quat_from_euler_zxy = quaternion_from_euler_zxy
euler_zxy_from_quat = euler_zxy_from_quaternion
quat_enu_flu_to_ned_frd = quaternion_enu_flu_to_ned_frd
quat_ned_frd_to_enu_flu = quaternion_ned_frd_to_enu_flu
rotmat_enu_flu_to_ned_frd = rotation_enu_flu_to_ned_frd
rotmat_ned_frd_to_enu_flu = rotation_ned_frd_to_enu_flu
euler_flu_to_frd = euler_zyx_flu_to_frd
euler_frd_to_flu = euler_zyx_frd_to_flu

__all__ = [
    "T_ENU_NED", "T_FLU_FRD", "enu_to_ned", "ned_to_enu", "flu_to_frd", "frd_to_flu",
    "quat_multiply", "quat_normalize", "quat_to_rotmat", "quat_from_euler", "euler_from_quat",
    "quat_from_euler_zxy", "euler_zxy_from_quat", "quat_enu_flu_to_ned_frd",
    "quat_ned_frd_to_enu_flu", "rotmat_enu_flu_to_ned_frd", "rotmat_ned_frd_to_enu_flu",
    "yaw_enu_to_ned", "yaw_ned_to_enu", "euler_flu_to_frd", "euler_frd_to_flu", "wrap_pi",
]
