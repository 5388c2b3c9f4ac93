"""Frame conversions: the one place their formulas are written.

Frames:

- world ENU: x east, y north, z up (metres); the hunt's frame.
- local NED: x north, y east, z down (metres), around a vehicle's own local
  origin; MAVLink's and PX4's frame.
- body FRD: x forward, y right, z down.

Points relative to an origin: a vehicle's local NED origin sits at
``origin = (east0, north0, up0)`` in the world; then

    enu = (east0 + y, north0 + x, up0 - z)       (point_ned_to_enu)
    ned = (n - north0, e - east0, up0 - u)       (point_enu_to_ned)

Free vectors (velocity, acceleration, force) only swap and flip axes:
``(e, n, u) = (y, x, -z)``; the map is its own inverse.

Headings: ENU yaw is counter-clockwise from east, NED yaw clockwise from
north, so ``yaw_ned = wrap_pi(pi/2 - yaw_enu)`` and back the same way.

Angles are wrapped by :func:`wrap_pi` into ``[-pi, pi)``: +pi maps to -pi,
values inside the interval come back bit for bit (the result is exactly
``a - k * 2pi`` for the float 2pi). Non-finite angles: NaN stays NaN, an
infinity raises ValueError (scalar) or gives NaN (array).

Attitude: quaternions are (w, x, y, z), Hamilton, rotating body FRD vectors
into local NED (MAVLink ATTITUDE_QUATERNION / SET_ATTITUDE_TARGET, PX4).
Euler angles are ZYX (yaw about z, then pitch about the new y, then roll about
the new x): ``R = Rz(yaw) Ry(pitch) Rx(roll)``.

Two flavours: plain-float functions on tuples for the vehicle's 250 Hz loop
(several times faster than numpy on 3-vectors), and ``*_array`` functions on
numpy arrays with the vector in the last axis ((..., 3), (..., 4)) for the
ground station. Both compute the same formulas. This module imports nothing
of ours; every package that converts frames calls it.
"""

from __future__ import annotations

import math

import numpy as np

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]  # w, x, y, z

TAU = 2.0 * math.pi
_PI = math.pi


# ---- angles -------------------------------------------------------------------------------
def wrap_pi(angle: float) -> float:
    """``angle`` wrapped into ``[-pi, pi)`` (+pi -> -pi), exactly."""
    r = math.remainder(angle, TAU)  # exact, in [-pi, pi]
    return r - TAU if r >= _PI else r


def wrap_pi_array(angle: np.ndarray | float) -> np.ndarray:
    """:func:`wrap_pi` elementwise; the same values, bit for bit."""
    r = np.fmod(np.asarray(angle, dtype=float), TAU)  # exact, in (-2pi, 2pi)
    r = np.where(r >= _PI, r - TAU, r)
    return np.where(r < -_PI, r + TAU, r)


def yaw_enu_to_ned(yaw_enu: float) -> float:
    """Heading counter-clockwise from east -> clockwise from north, in [-pi, pi)."""
    return wrap_pi(_PI / 2.0 - yaw_enu)


def yaw_ned_to_enu(yaw_ned: float) -> float:
    """Heading clockwise from north -> counter-clockwise from east, in [-pi, pi)."""
    return wrap_pi(_PI / 2.0 - yaw_ned)


def yaw_enu_to_ned_array(yaw_enu: np.ndarray | float) -> np.ndarray:
    return wrap_pi_array(_PI / 2.0 - np.asarray(yaw_enu, dtype=float))


def yaw_ned_to_enu_array(yaw_ned: np.ndarray | float) -> np.ndarray:
    return wrap_pi_array(_PI / 2.0 - np.asarray(yaw_ned, dtype=float))


# ---- points and free vectors ------------------------------------------------------------
def ned_to_enu(v: Vec3) -> Vec3:
    """A free vector from NED to ENU: (e, n, u) = (y, x, -z)."""
    return (v[1], v[0], -v[2])


def enu_to_ned(v: Vec3) -> Vec3:
    """A free vector from ENU to NED: (n, e, d) = (y, x, -z)."""
    return (v[1], v[0], -v[2])


def point_ned_to_enu(ned: Vec3, origin_enu: Vec3) -> Vec3:
    """A local NED point -> world ENU, the local origin being at ``origin_enu``."""
    return (origin_enu[0] + ned[1], origin_enu[1] + ned[0], origin_enu[2] - ned[2])


def point_enu_to_ned(enu: Vec3, origin_enu: Vec3) -> Vec3:
    """A world ENU point -> local NED around the local origin at ``origin_enu``."""
    return (enu[1] - origin_enu[1], enu[0] - origin_enu[0], origin_enu[2] - enu[2])


def _swap_flip(v: np.ndarray) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    return np.stack([v[..., 1], v[..., 0], -v[..., 2]], axis=-1)


def ned_to_enu_array(v: np.ndarray) -> np.ndarray:
    """Free vectors (..., 3) from NED to ENU."""
    return _swap_flip(v)


def enu_to_ned_array(v: np.ndarray) -> np.ndarray:
    """Free vectors (..., 3) from ENU to NED."""
    return _swap_flip(v)


def point_ned_to_enu_array(ned: np.ndarray, origin_enu: np.ndarray) -> np.ndarray:
    """Local NED points (..., 3) -> world ENU; ``origin_enu`` broadcasts against them."""
    return _swap_flip(ned) + np.asarray(origin_enu, dtype=float)


def point_enu_to_ned_array(enu: np.ndarray, origin_enu: np.ndarray) -> np.ndarray:
    """World ENU points (..., 3) -> local NED around ``origin_enu``."""
    return _swap_flip(np.asarray(enu, dtype=float) - np.asarray(origin_enu, dtype=float))


# ---- quaternions (plain floats) ------------------------------------------------------------
def quat_from_euler(roll: float, pitch: float, yaw: float) -> Quat:
    """Quaternion (w, x, y, z) of ZYX Euler angles (body FRD in NED when yaw is NED)."""
    cr, sr = math.cos(0.5 * roll), math.sin(0.5 * roll)
    cp, sp = math.cos(0.5 * pitch), math.sin(0.5 * pitch)
    cy, sy = math.cos(0.5 * yaw), math.sin(0.5 * yaw)
    return (
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    )


def euler_from_quat(q: Quat) -> Vec3:
    """ZYX Euler angles (roll, pitch, yaw) of a unit quaternion; pitch in [-pi/2, pi/2]."""
    w, x, y, z = q
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return (roll, pitch, yaw)


def yaw_from_quat(q: Quat) -> float:
    """The ZYX yaw of a unit quaternion (the heading, from north in NED)."""
    w, x, y, z = q
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def quat_mul(p: Quat, q: Quat) -> Quat:
    """Hamilton product ``p q`` (apply q first, then p)."""
    pw, px, py, pz = p
    qw, qx, qy, qz = q
    return (
        pw * qw - px * qx - py * qy - pz * qz,
        pw * qx + px * qw + py * qz - pz * qy,
        pw * qy - px * qz + py * qw + pz * qx,
        pw * qz + px * qy - py * qx + pz * qw,
    )


def quat_conj(q: Quat) -> Quat:
    """Conjugate: the inverse rotation of a unit quaternion."""
    return (q[0], -q[1], -q[2], -q[3])


def quat_rotate(q: Quat, v: Vec3) -> Vec3:
    """``v`` rotated by unit quaternion ``q`` (body -> NED): q v q*."""
    w, x, y, z = q
    # v + w t + u x t, with u = (x, y, z) and t = 2 u x v
    tx = 2.0 * (y * v[2] - z * v[1])
    ty = 2.0 * (z * v[0] - x * v[2])
    tz = 2.0 * (x * v[1] - y * v[0])
    return (
        v[0] + w * tx + (y * tz - z * ty),
        v[1] + w * ty + (z * tx - x * tz),
        v[2] + w * tz + (x * ty - y * tx),
    )


def attitude_quat_ned(roll: float, pitch: float, yaw_enu: float) -> Quat:
    """Body FRD in NED from roll, pitch and a world ENU heading (SET_ATTITUDE_TARGET)."""
    return quat_from_euler(roll, pitch, yaw_enu_to_ned(yaw_enu))


# ---- quaternions (arrays) ---------------------------------------------------------------
def quat_from_euler_array(
    roll: np.ndarray | float, pitch: np.ndarray | float, yaw: np.ndarray | float
) -> np.ndarray:
    """:func:`quat_from_euler` elementwise: quaternions (..., 4) (w, x, y, z)."""
    hr, hp, hy = (0.5 * np.asarray(a, dtype=float) for a in (roll, pitch, yaw))
    cr, sr = np.cos(hr), np.sin(hr)
    cp, sp = np.cos(hp), np.sin(hp)
    cy, sy = np.cos(hy), np.sin(hy)
    return np.stack(
        np.broadcast_arrays(
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
        ),
        axis=-1,
    )


def quat_rotate_array(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """:func:`quat_rotate` elementwise: q (..., 4) and v (..., 3) broadcast."""
    q = np.asarray(q, dtype=float)
    v = np.asarray(v, dtype=float)
    w = q[..., 0:1]
    u = q[..., 1:4]
    t = 2.0 * np.cross(u, v)
    return v + w * t + np.cross(u, t)


__all__ = [
    "TAU",
    "Quat",
    "Vec3",
    "attitude_quat_ned",
    "enu_to_ned",
    "enu_to_ned_array",
    "euler_from_quat",
    "ned_to_enu",
    "ned_to_enu_array",
    "point_enu_to_ned",
    "point_enu_to_ned_array",
    "point_ned_to_enu",
    "point_ned_to_enu_array",
    "quat_conj",
    "quat_from_euler",
    "quat_from_euler_array",
    "quat_mul",
    "quat_rotate",
    "quat_rotate_array",
    "wrap_pi",
    "wrap_pi_array",
    "yaw_enu_to_ned",
    "yaw_enu_to_ned_array",
    "yaw_from_quat",
    "yaw_ned_to_enu",
    "yaw_ned_to_enu_array",
]
