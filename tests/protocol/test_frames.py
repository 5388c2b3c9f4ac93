"""protocol.frames against scipy's Rotation and the ENU/NED identities."""

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from protocol import frames as f

N = 2000


@pytest.fixture
def angles():
    rng = np.random.default_rng(20240611)
    roll = rng.uniform(-math.pi, math.pi, N)
    pitch = rng.uniform(-math.pi / 2 + 1e-3, math.pi / 2 - 1e-3, N)
    yaw = rng.uniform(-math.pi, math.pi, N)
    return roll, pitch, yaw


def _scipy(roll, pitch, yaw) -> Rotation:
    # intrinsic Z, then Y, then X: R = Rz(yaw) Ry(pitch) Rx(roll)
    return Rotation.from_euler("ZYX", np.stack([yaw, pitch, roll], axis=-1))


def _wxyz(r: Rotation) -> np.ndarray:
    xyzw = r.as_quat()
    return np.concatenate([xyzw[:, 3:], xyzw[:, :3]], axis=1)


def _same_rotation(a: np.ndarray, b: np.ndarray) -> None:
    """q and -q are the same rotation: compare |<a, b>| to 1."""
    np.testing.assert_allclose(np.abs(np.sum(a * b, axis=-1)), 1.0, atol=1e-12)


def test_quat_from_euler_matches_scipy(angles):
    ref = _wxyz(_scipy(*angles))
    fast = np.array([f.quat_from_euler(r, p, y) for r, p, y in zip(*angles, strict=True)])
    _same_rotation(fast, ref)
    _same_rotation(f.quat_from_euler_array(*angles), ref)
    np.testing.assert_allclose(f.quat_from_euler_array(*angles), fast, atol=1e-15)


def test_euler_from_quat_matches_scipy(angles):
    ref = _scipy(*angles)
    for q, (yaw, pitch, roll) in zip(_wxyz(ref), ref.as_euler("ZYX"), strict=True):
        r, p, y = f.euler_from_quat(tuple(q))
        assert (r, p) == pytest.approx((roll, pitch), abs=1e-9)
        assert f.wrap_pi(y - yaw) == pytest.approx(0.0, abs=1e-9)
        assert f.yaw_from_quat(tuple(q)) == y
    roll, pitch, yaw = angles
    back = np.array([f.euler_from_quat(f.quat_from_euler(*a)) for a in zip(*angles, strict=True)])
    np.testing.assert_allclose(back[:, :2], np.stack([roll, pitch], axis=1), atol=1e-9)
    np.testing.assert_allclose(f.wrap_pi_array(back[:, 2] - yaw), 0.0, atol=1e-9)


def test_rotate_multiply_conjugate_match_scipy(angles):
    rng = np.random.default_rng(7)
    rot = _scipy(*angles)
    other = Rotation.random(N, random_state=8)
    v = rng.normal(size=(N, 3))
    qa, qb = _wxyz(rot), _wxyz(other)
    want_rot = rot.apply(v)
    want_mul = _wxyz(rot * other)  # apply other first, then rot
    want_inv = rot.inv().apply(v)
    for i in range(N):
        a, b, vi = tuple(qa[i]), tuple(qb[i]), tuple(v[i])
        assert f.quat_rotate(a, vi) == pytest.approx(tuple(want_rot[i]), abs=1e-12)
        assert f.quat_rotate(f.quat_conj(a), vi) == pytest.approx(tuple(want_inv[i]), abs=1e-12)
        _same_rotation(np.array(f.quat_mul(a, b)), want_mul[i])
    np.testing.assert_allclose(f.quat_rotate_array(qa, v), want_rot, atol=1e-12)


def test_vectors_swap_and_flip_and_invert():
    assert f.ned_to_enu((1.0, 2.0, 3.0)) == (2.0, 1.0, -3.0)
    assert f.enu_to_ned((2.0, 1.0, -3.0)) == (1.0, 2.0, 3.0)
    v = np.random.default_rng(1).normal(size=(50, 3))
    np.testing.assert_array_equal(f.enu_to_ned_array(f.ned_to_enu_array(v)), v)
    np.testing.assert_array_equal(f.ned_to_enu_array(v)[7], f.ned_to_enu(tuple(v[7])))
    # down in NED is minus up in ENU
    assert f.ned_to_enu_array(np.array([0.0, 0.0, 1.0])).tolist() == [0.0, 0.0, -1.0]


def test_points_relative_to_an_origin():
    origin = (10.0, -20.0, 1.5)  # local NED origin at 10 m east, 20 m south, 1.5 m up
    assert f.point_ned_to_enu((0.0, 0.0, 0.0), origin) == origin
    assert f.point_ned_to_enu((1.0, 2.0, -3.0), origin) == (12.0, -19.0, 4.5)
    assert f.point_enu_to_ned((12.0, -19.0, 4.5), origin) == (1.0, 2.0, -3.0)
    p = np.random.default_rng(2).normal(size=(20, 3)) * 50
    back = f.point_enu_to_ned_array(f.point_ned_to_enu_array(p, origin), origin)
    np.testing.assert_allclose(back, p, atol=1e-12)
    np.testing.assert_allclose(f.point_ned_to_enu_array(p, origin)[3],
                               f.point_ned_to_enu(tuple(p[3]), origin))


def test_yaw_conventions():
    assert f.yaw_enu_to_ned(0.0) == pytest.approx(math.pi / 2)  # east
    assert f.yaw_enu_to_ned(math.pi / 2) == 0.0  # north
    assert f.yaw_ned_to_enu(math.pi / 2) == 0.0
    assert f.yaw_enu_to_ned(math.pi) == pytest.approx(-math.pi / 2)  # west
    assert f.yaw_ned_to_enu(0.0) == pytest.approx(math.pi / 2)
    y = np.random.default_rng(3).uniform(-10, 10, 500)
    there = f.yaw_enu_to_ned_array(y)
    np.testing.assert_allclose(f.wrap_pi_array(f.yaw_ned_to_enu_array(there) - y), 0.0,
                               atol=1e-12)
    assert [f.yaw_enu_to_ned(a) for a in y[:20]] == there[:20].tolist()
    # a heading as a quaternion: ENU heading psi is NED yaw pi/2 - psi
    assert f.attitude_quat_ned(0.0, 0.0, math.pi / 2) == pytest.approx((1.0, 0.0, 0.0, 0.0))
    forward = f.quat_rotate(f.attitude_quat_ned(0.0, 0.0, 0.3), (1.0, 0.0, 0.0))
    assert f.ned_to_enu(forward) == pytest.approx((math.cos(0.3), math.sin(0.3), 0.0))


def test_wrap_pi_at_the_boundary_and_inside():
    pi = math.pi
    assert f.wrap_pi(pi) == -pi
    assert f.wrap_pi(-pi) == -pi
    assert f.wrap_pi(3 * pi) == -pi
    assert f.wrap_pi(-3 * pi) == -pi
    assert f.wrap_pi(0.0) == 0.0
    assert f.wrap_pi(f.TAU) == 0.0
    assert f.wrap_pi(math.nextafter(pi, 0.0)) == math.nextafter(pi, 0.0)
    assert f.wrap_pi(math.nextafter(-pi, 0.0)) == math.nextafter(-pi, 0.0)
    assert f.wrap_pi(-0.1) == -0.1  # inside the interval: unchanged, bit for bit
    assert f.wrap_pi(2 * pi + 0.5) == pytest.approx(0.5)
    assert math.isnan(f.wrap_pi(math.nan))
    edge = np.array([pi, -pi, 3 * pi, -3 * pi, 0.0, -0.1, math.nextafter(pi, 0.0)])
    assert f.wrap_pi_array(edge).tolist() == [f.wrap_pi(a) for a in edge]
    a = np.random.default_rng(4).uniform(-1e3, 1e3, 10000)
    w = f.wrap_pi_array(a)
    assert np.all((w >= -pi) & (w < pi))
    assert w.tolist() == [f.wrap_pi(x) for x in a]
    np.testing.assert_allclose(np.cos(w), np.cos(a), atol=1e-9)
    np.testing.assert_allclose(np.sin(w), np.sin(a), atol=1e-9)
