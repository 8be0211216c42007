"""eyeinhand.geometry: quaternion and pose conventions, round trips, SO(3)/SE(3) exp and log, the checks."""
import math

import numpy as np
import pytest

from eyeinhand import geometry as g
from eyeinhand.errors import InputError

RNG = np.random.default_rng(7)


def rz(a):
    return np.array([[math.cos(a), -math.sin(a), 0.0], [math.sin(a), math.cos(a), 0.0], [0.0, 0.0, 1.0]])


def ry(a):
    return np.array([[math.cos(a), 0.0, math.sin(a)], [0.0, 1.0, 0.0], [-math.sin(a), 0.0, math.cos(a)]])


def rx(a):
    return np.array([[1.0, 0.0, 0.0], [0.0, math.cos(a), -math.sin(a)], [0.0, math.sin(a), math.cos(a)]])


def test_quaternion_order_is_xyzw_and_rpy_is_urdf_fixed_axis():
    np.testing.assert_allclose(g.quat_to_matrix([0.0, 0.0, math.sin(0.35), math.cos(0.35)]), rz(0.7), atol=1e-15)
    np.testing.assert_allclose(g.quat_to_matrix([0.0, 0.0, 0.0, 2.0]), np.eye(3))  # any non-zero norm
    np.testing.assert_allclose(g.rpy_matrix(0.3, -0.4, 1.2), rz(1.2) @ ry(-0.4) @ rx(0.3), atol=1e-15)


def test_quaternion_and_pose_round_trips_are_exact_with_w_non_negative():
    for q in RNG.normal(size=(200, 4)):
        q /= np.linalg.norm(q)
        back = g.matrix_to_quat(g.quat_to_matrix(q))
        assert back[3] >= 0.0
        np.testing.assert_allclose(back, q if q[3] >= 0 else -q, atol=1e-12)
        p = RNG.normal(size=3)
        t = g.pose_matrix(p, q)
        p2, q2 = g.pose_from_matrix(t)
        np.testing.assert_allclose(g.pose_matrix(p2, q2), t, atol=1e-12)
        np.testing.assert_allclose(g.invert(t) @ t, np.eye(4), atol=1e-12)
    # 180 degrees: w = 0, the axis survives
    np.testing.assert_allclose(np.abs(g.matrix_to_quat(rx(math.pi))), [1.0, 0.0, 0.0, 0.0], atol=1e-12)


def test_rigid_and_invert():
    t = g.rigid(rz(0.4), [1.0, 2.0, 3.0])
    np.testing.assert_allclose(t[:3, :3], rz(0.4))
    np.testing.assert_allclose(t[3], [0, 0, 0, 1])
    np.testing.assert_allclose(g.invert(t), np.linalg.inv(t), atol=1e-12)


@pytest.mark.parametrize("value, words", [([0, 0, 0, 2], "not normalised"), ([0, 0, np.inf, 1], "finite"),
                                          ([0, 0, 1], "4 finite numbers")])
def test_check_quaternion_names_the_problem(value, words):
    with pytest.raises(InputError, match=words):
        g.check_quaternion(value, "goal orientation")
    np.testing.assert_allclose(g.check_quaternion([0, 0, 0, 1.0005]), [0, 0, 0, 1])  # within 1e-3: normalised


def test_check_position_and_bad_quaternions_to_matrix():
    np.testing.assert_allclose(g.check_position((1, 2, 3)), [1.0, 2.0, 3.0])
    with pytest.raises(InputError, match="goal position must be 3 finite numbers"):
        g.check_position([1, np.nan, 3], "goal position")
    for bad in ([0, 0, 0, 0], [np.nan, 0, 0, 1], [0, 0, np.inf, 1]):
        with pytest.raises(InputError, match="quaternion"):
            g.quat_to_matrix(bad)


def test_so3_exp_log_round_trip_small_large_and_near_pi():
    for w in [np.array([1e-12, 0.0, 0.0]), np.array([0.3, -0.2, 1.1]), np.array([0.0, 0.0, math.pi - 1e-7])]:
        r = g.so3_exp(w)
        np.testing.assert_allclose(r.T @ r, np.eye(3), atol=1e-12)
        np.testing.assert_allclose(g.so3_log(r), w, atol=1e-12)
    np.testing.assert_allclose(g.so3_exp([0.0, 0.0, 0.7]), rz(0.7), atol=1e-15)
    stack = RNG.normal(size=(5, 3))
    np.testing.assert_allclose(g.so3_exp(stack), [g.so3_exp(w) for w in stack], atol=1e-15)
    np.testing.assert_allclose(g.hat([1.0, 2.0, 3.0]) @ [0.4, 0.5, 0.6], np.cross([1.0, 2.0, 3.0], [0.4, 0.5, 0.6]))


def test_rotation_error_turns_r_into_r_goal():
    r, r_goal = rz(0.3) @ rx(0.2), ry(-0.5)
    err = g.rotation_error(r_goal, r)
    np.testing.assert_allclose(g.so3_exp(err) @ r, r_goal, atol=1e-12)
    np.testing.assert_allclose(g.rotation_error(r, r), 0.0, atol=1e-15)


def test_se3_exp_log_round_trip():
    for _ in range(20):
        xi = RNG.normal(size=6) * np.array([0.3, 0.3, 0.3, 1.0, 1.0, 1.0])
        w = np.linalg.norm(xi[3:])
        xi[3:] *= min(1.0, 3.0 / w)  # the log's angle is in [0, pi]
        np.testing.assert_allclose(g.se3_log(g.se3_exp(xi)), xi, atol=1e-9)
    tiny = np.array([1e-3, -2e-3, 5e-4, 1e-12, -1e-12, 0.0])
    np.testing.assert_allclose(g.se3_log(g.se3_exp(tiny)), tiny, atol=1e-15)


def test_se3_exp_pure_rotation_and_pure_translation():
    rot = g.se3_exp(np.array([0, 0, 0, 0, 0, 0.5]) * 2.0)
    np.testing.assert_allclose(rot[:3, 3], 0.0, atol=1e-12)  # a spin about the axis does not translate
    np.testing.assert_allclose(rot[:3, :3], rz(1.0), atol=1e-12)
    tr = g.se3_exp(np.array([0.1, 0.0, 0.03, 0, 0, 0]) * 0.5)
    np.testing.assert_allclose(tr, g.rigid(np.eye(3), [0.05, 0.0, 0.015]))
    # a screw: rotating while moving along the axis and sideways traces the closed-form arc
    t = g.se3_exp([0.2, 0.0, 0.1, 0.0, 0.0, math.pi / 2])
    np.testing.assert_allclose(t[:3, 3], [0.2 / (math.pi / 2), 0.2 / (math.pi / 2), 0.1], atol=1e-12)


def test_nearest_rotation():
    r = g.so3_exp(np.array([0.3, -0.2, 1.1]))
    assert np.allclose(g.nearest_rotation(r), r, atol=1e-14)
    bent = r @ (np.eye(3) + 1e-3 * np.array([[1.0, 0.5, 0.0], [0.5, -2.0, 0.1], [0.0, 0.1, 0.3]]))
    fixed = g.nearest_rotation(bent)
    assert np.allclose(fixed @ fixed.T, np.eye(3), atol=1e-14) and np.linalg.det(fixed) > 0
    assert np.abs(fixed - r).max() < 3e-3
