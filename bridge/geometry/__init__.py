"""Geometry shared by every layer: attitude representations and the ENU/NED frames.

It lives in ``bridge/``, the bottom layer, because the conventions are part of the bus
contract: ``state/<name>`` carries positions in world ENU and attitudes as FLU -> ENU
quaternions (:mod:`bridge.schemas.state`), and ``vehicles/`` (physics, the MAVLink
endpoint's NED), ``channel/`` (antenna placement from the bodies' attitudes) and
``mission/`` all read them. Both ``vehicles/`` and ``channel/`` import it; it imports only
numpy. :mod:`bridge.geometry.rotations` holds quaternions, rotation matrices, the z-x-y
(2.48) and z-y-x Euler angles and yaw; :mod:`bridge.geometry.angles` wraps angles to
(-pi, pi] and gives the heading of a vector; :mod:`bridge.geometry.frames` holds ENU <-> NED
and FLU <-> FRD, the one place MAVLink's frames are converted.
"""

from bridge.geometry.angles import heading_of_vector, wrap_pi
from bridge.geometry.frames import (T_ENU_NED, T_FLU_FRD, enu_to_ned, euler_zyx_frd_to_flu,
                                    euler_zyx_flu_to_frd, flu_to_frd, frd_to_flu, ned_to_enu,
                                    quaternion_enu_flu_to_ned_frd, quaternion_ned_frd_to_enu_flu,
                                    rotation_enu_flu_to_ned_frd, rotation_ned_frd_to_enu_flu,
                                    yaw_enu_to_ned, yaw_ned_to_enu)
from bridge.geometry.rotations import (euler_zxy_from_quaternion, euler_zxy_from_rotation,
                                       euler_zyx_from_quaternion, heading_from_quaternion,
                                       level_rotation,
                                       quaternion_from_euler_zxy, quaternion_from_euler_zyx,
                                       quaternion_from_rotation, quaternion_multiply,
                                       quaternion_normalize, rotation_from_euler_zxy,
                                       rotation_from_quaternion, rotation_from_yaw)

__all__ = [
    "T_ENU_NED", "T_FLU_FRD", "enu_to_ned", "euler_zxy_from_quaternion",
    "euler_zxy_from_rotation", "euler_zyx_frd_to_flu", "euler_zyx_flu_to_frd",
    "euler_zyx_from_quaternion", "flu_to_frd", "frd_to_flu", "heading_from_quaternion",
    "heading_of_vector", "level_rotation", "ned_to_enu",
    "quaternion_enu_flu_to_ned_frd", "quaternion_from_euler_zxy", "quaternion_from_euler_zyx",
    "quaternion_from_rotation", "quaternion_multiply", "quaternion_ned_frd_to_enu_flu",
    "quaternion_normalize", "rotation_enu_flu_to_ned_frd", "rotation_from_euler_zxy",
    "rotation_from_quaternion", "rotation_from_yaw", "rotation_ned_frd_to_enu_flu",
    "wrap_pi", "yaw_enu_to_ned", "yaw_ned_to_enu",
]
