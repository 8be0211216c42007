"""Rotations and rigid transforms: quaternions, pose matrices, SO(3) and SE(3) exp/log, the input checks.

The one place for this maths in the core; rotations go through scipy's ``Rotation``. Conventions
(REP 103): quaternions are (x, y, z, w); a pose is (position (3,) in m, quaternion) or a 4x4
homogeneous matrix ``T_ab`` that maps points of frame b into frame a (``x_a = T_ab x_b``); a twist
or tangent vector is ordered (v_x, v_y, v_z, w_x, w_y, w_z). Every quaternion returned has w >= 0.
"""
from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from eyeinhand.errors import InputError


def check_quaternion(quaternion, what: str = "quaternion", tolerance: float = 1e-3) -> np.ndarray:
    """``quaternion`` (x, y, z, w) normalised; InputError unless 4 finite numbers with |q| = 1 within ``tolerance``."""
    q = np.asarray(quaternion, dtype=float).reshape(-1)
    if q.shape != (4,) or not np.isfinite(q).all():
        raise InputError(f"{what} must be 4 finite numbers (x, y, z, w), got {q.tolist()}")
    norm = float(np.linalg.norm(q))
    if abs(norm - 1.0) > tolerance:
        raise InputError(f"{what} is not normalised (|q| = {norm:.4f})")
    return q / norm


def check_position(position, what: str = "position") -> np.ndarray:
    """``position`` as a (3,) array; InputError if it is not 3 finite numbers."""
    p = np.asarray(position, dtype=float).reshape(-1)
    if p.shape != (3,) or not np.isfinite(p).all():
        raise InputError(f"{what} must be 3 finite numbers, got {p.tolist()}")
    return p


def check_rigid(transform, what: str = "transform", tolerance: float = 1e-6) -> np.ndarray:
    """Return ``transform`` as a 4x4 float array; InputError unless it is a finite rigid transform.

    Rigid: bottom row (0, 0, 0, 1), a rotation block with R^T R = I and det R = +1 within ``tolerance``.
    """
    t = np.asarray(transform, dtype=float)
    if t.shape != (4, 4) or not np.isfinite(t).all():
        raise InputError(f"{what} must be a finite 4x4 matrix, got shape {t.shape}")
    rot = t[:3, :3]
    error = float(np.max(np.abs(rot.T @ rot - np.eye(3))))
    if not np.allclose(t[3], [0.0, 0.0, 0.0, 1.0], atol=tolerance) or error > tolerance or np.linalg.det(rot) < 0:
        raise InputError(f"{what} is not a rigid transform (|R^T R - I| = {error:.2g}, det R = "
                         f"{np.linalg.det(rot):.3f}, bottom row {list(t[3])})")
    return t


def quat_to_matrix(quaternion) -> np.ndarray:
    """Quaternion (x, y, z, w) of any non-zero norm -> 3x3 rotation; InputError if not finite or zero."""
    q = np.asarray(quaternion, dtype=float)
    if q.shape != (4,) or not np.isfinite(q).all() or not q.any():
        raise InputError(f"quaternion must be 4 finite numbers, not all zero, got {q.tolist()}")
    return Rotation.from_quat(q).as_matrix()


def matrix_to_quat(rotation: np.ndarray) -> np.ndarray:
    """3x3 rotation -> unit quaternion (x, y, z, w) with w >= 0."""
    q = Rotation.from_matrix(rotation).as_quat()
    return -q if q[3] < 0 else q


def rpy_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """URDF fixed-axis roll-pitch-yaw (rad) -> 3x3 rotation Rz(yaw) Ry(pitch) Rx(roll)."""
    return Rotation.from_euler("xyz", [roll, pitch, yaw]).as_matrix()


def rigid(rotation: np.ndarray, translation) -> np.ndarray:
    """(3x3 rotation, translation (3,)) -> 4x4 homogeneous transform."""
    out = np.eye(4)
    out[:3, :3] = rotation
    out[:3, 3] = translation
    return out


def pose_matrix(position, quaternion) -> np.ndarray:
    """(position (3,), quaternion xyzw (4,), any non-zero norm) -> 4x4 homogeneous transform."""
    return rigid(quat_to_matrix(quaternion), np.asarray(position, dtype=float))


def pose_from_matrix(transform: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """4x4 homogeneous transform -> (position (3,), quaternion xyzw with w >= 0)."""
    transform = np.asarray(transform, dtype=float)
    return transform[:3, 3].copy(), matrix_to_quat(transform[:3, :3])


def invert(transform: np.ndarray) -> np.ndarray:
    """Inverse of a rigid 4x4 transform."""
    r = transform[:3, :3]
    return rigid(r.T, -r.T @ transform[:3, 3])


def nearest_rotation(m: np.ndarray) -> np.ndarray:
    """The rotation matrix nearest to ``m`` in the Frobenius norm (SVD projection onto SO(3))."""
    u, _, vt = np.linalg.svd(np.asarray(m, float))
    d = np.diag([1.0, 1.0, np.sign(np.linalg.det(u @ vt))])
    return u @ d @ vt


def hat(w) -> np.ndarray:
    """3-vector -> skew-symmetric matrix with hat(w) @ x == cross(w, x)."""
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def so3_exp(w) -> np.ndarray:
    """Rotation vector (rad), or an (N, 3) stack of them -> 3x3 rotation (or (N, 3, 3))."""
    return Rotation.from_rotvec(np.asarray(w, dtype=float)).as_matrix()


def so3_log(rotation: np.ndarray) -> np.ndarray:
    """3x3 rotation -> rotation vector (rad), angle in [0, pi]."""
    return Rotation.from_matrix(rotation).as_rotvec()


def rotation_error(r_goal: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Rotation vector (axis * angle, rad, in the frame both are expressed in) that turns ``r`` into ``r_goal``."""
    return so3_log(r_goal @ r.T)


def se3_exp(xi) -> np.ndarray:
    """Twist (v, w) -> 4x4 transform: the exact exponential, so a pure rotation does not translate.

    A constant body twist ``xi`` (m/s, rad/s) applied for ``dt`` seconds moves a frame by
    ``T @ se3_exp(xi * dt)``.

    The rotation comes from the same Rodrigues terms as the left Jacobian rather than from
    :func:`so3_exp`: they agree within 1e-15, but the monocular SLAM tracking (an exponential per
    iteration) amplifies even that into a different trajectory.
    """
    xi = np.asarray(xi, dtype=float).reshape(6)
    v, w = xi[:3], xi[3:]
    theta = float(np.linalg.norm(w))
    k = hat(w)
    if theta < 1e-10:
        rotation, left_jacobian = np.eye(3) + k, np.eye(3) + 0.5 * k
    else:
        kk = k @ k
        a, b, c = np.sin(theta) / theta, (1.0 - np.cos(theta)) / theta**2, (theta - np.sin(theta)) / theta**3
        rotation, left_jacobian = np.eye(3) + a * k + b * kk, np.eye(3) + b * k + c * kk
    return rigid(rotation, left_jacobian @ v)


def se3_log(transform: np.ndarray) -> np.ndarray:
    """4x4 rigid transform -> twist (v, w), the inverse of :func:`se3_exp`."""
    w = so3_log(transform[:3, :3])
    theta = float(np.linalg.norm(w))
    k = hat(w)
    if theta < 1e-10:
        inverse_jacobian = np.eye(3) - 0.5 * k
    else:
        inverse_jacobian = (np.eye(3) - 0.5 * k + (1.0 / theta**2 - (1.0 + np.cos(theta))
                                                   / (2.0 * theta * np.sin(theta))) * (k @ k))
    return np.concatenate([inverse_jacobian @ transform[:3, 3], w])
