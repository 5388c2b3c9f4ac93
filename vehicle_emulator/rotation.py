"""Small-vector math on plain float tuples, and the emulator's own quaternion helpers.

The vehicle model steps at 250 Hz on 3-vectors; for arrays this small plain
Python floats are several times faster than numpy calls. Quaternions are
(w, x, y, z), Hamilton convention, rotating body FRD vectors into NED.

Rotation formulas shared with the ground station (quaternion product,
conjugate, rotation, ZYX Euler angles) live in :mod:`protocol.frames` and
are re-exported here under the controller's short names; this module adds
only what the control cascade alone needs (normalising, the shortest arc,
a quaternion from a rotation matrix's columns).
"""

from __future__ import annotations

import math

from protocol.frames import Quat, Vec3
from protocol.frames import euler_from_quat as q_to_euler
from protocol.frames import quat_conj as q_conj
from protocol.frames import quat_mul as q_mul
from protocol.frames import quat_rotate as q_rotate


def add(a: Vec3, b: Vec3) -> Vec3:
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def sub(a: Vec3, b: Vec3) -> Vec3:
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def scale(a: Vec3, k: float) -> Vec3:
    return (a[0] * k, a[1] * k, a[2] * k)


def dot(a: Vec3, b: Vec3) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def cross(a: Vec3, b: Vec3) -> Vec3:
    return (
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    )


def norm(a: Vec3) -> float:
    return math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])


def normalized(a: Vec3) -> Vec3:
    n = norm(a)
    if n < 1e-12:
        return (0.0, 0.0, 0.0)
    return (a[0] / n, a[1] / n, a[2] / n)


def q_normalized(q: Quat) -> Quat:
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    if n < 1e-12:
        return (1.0, 0.0, 0.0, 0.0)
    return (q[0] / n, q[1] / n, q[2] / n, q[3] / n)


def q_canonical(q: Quat) -> Quat:
    """The same rotation with w >= 0 (the shorter way round)."""
    return q if q[0] >= 0.0 else (-q[0], -q[1], -q[2], -q[3])


def q_from_two_vectors(a: Vec3, b: Vec3) -> Quat:
    """Shortest rotation taking unit vector a onto unit vector b."""
    c = cross(a, b)
    d = dot(a, b)
    if d < -1.0 + 1e-9:
        # Opposite: rotate 180 deg about any axis perpendicular to a.
        axis = cross(a, (1.0, 0.0, 0.0))
        if norm(axis) < 1e-6:
            axis = cross(a, (0.0, 1.0, 0.0))
        axis = normalized(axis)
        return (0.0, axis[0], axis[1], axis[2])
    return q_normalized((1.0 + d, c[0], c[1], c[2]))


def q_from_dcm_columns(bx: Vec3, by: Vec3, bz: Vec3) -> Quat:
    """Quaternion of the rotation whose matrix has columns bx, by, bz."""
    m00, m10, m20 = bx
    m01, m11, m21 = by
    m02, m12, m22 = bz
    tr = m00 + m11 + m22
    if tr > 0.0:
        s = math.sqrt(tr + 1.0) * 2.0
        return q_normalized((0.25 * s, (m21 - m12) / s, (m02 - m20) / s, (m10 - m01) / s))
    if m00 > m11 and m00 > m22:
        s = math.sqrt(1.0 + m00 - m11 - m22) * 2.0
        return q_normalized(((m21 - m12) / s, 0.25 * s, (m01 + m10) / s, (m02 + m20) / s))
    if m11 > m22:
        s = math.sqrt(1.0 + m11 - m00 - m22) * 2.0
        return q_normalized(((m02 - m20) / s, (m01 + m10) / s, 0.25 * s, (m12 + m21) / s))
    s = math.sqrt(1.0 + m22 - m00 - m11) * 2.0
    return q_normalized(((m10 - m01) / s, (m02 + m20) / s, (m12 + m21) / s, 0.25 * s))


def clamp(v: float, lo: float, hi: float) -> float:
    return lo if v < lo else hi if v > hi else v


__all__ = [
    "Quat",
    "Vec3",
    "add",
    "clamp",
    "cross",
    "dot",
    "norm",
    "normalized",
    "q_canonical",
    "q_conj",
    "q_from_dcm_columns",
    "q_from_two_vectors",
    "q_mul",
    "q_normalized",
    "q_rotate",
    "q_to_euler",
    "scale",
    "sub",
]
