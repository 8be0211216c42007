"""Servo streaming maths: a camera-frame twist becomes an end-effector pose step through the hand-eye
transform; twists are saturated to configured limits before they ever reach the arm.
"""
from __future__ import annotations

import numpy as np

from eyeinhand.errors import InputError
from eyeinhand.geometry import invert, se3_exp


def saturate_twist(twist, max_linear_mps: float, max_angular_radps: float) -> np.ndarray:
    """Scale the linear and angular parts of (vx, vy, vz, wx, wy, wz) down to their norms' limits."""
    xi = np.asarray(twist, dtype=float).reshape(-1)
    if xi.shape != (6,) or not np.isfinite(xi).all():
        raise InputError(f"twist must be 6 finite numbers, got {list(xi)}")
    out = xi.copy()
    lin = float(np.linalg.norm(out[:3]))
    ang = float(np.linalg.norm(out[3:]))
    if lin > max_linear_mps:
        out[:3] *= max_linear_mps / lin
    if ang > max_angular_radps:
        out[3:] *= max_angular_radps / ang
    return out


def camera_twist_to_ee_pose(base_T_ee: np.ndarray, ee_T_cam: np.ndarray, twist_cam, dt_s: float) -> np.ndarray:
    """New end-effector pose (4x4 in base) after the camera moves by ``twist_cam`` for ``dt_s``.

    ``twist_cam`` is expressed in the camera frame (v in m/s, w in rad/s, a body twist), ``ee_T_cam``
    is the hand-eye transform (camera pose in the end-effector frame).
    """
    base_T_cam = base_T_ee @ ee_T_cam
    new_cam = base_T_cam @ se3_exp(np.asarray(twist_cam, dtype=float) * dt_s)
    return new_cam @ invert(ee_T_cam)


def clamp_lead(goal: np.ndarray, measured: np.ndarray, max_lead_m: float) -> np.ndarray:
    """Pull a streamed goal back so that its position leads the measured pose by at most ``max_lead_m``.

    Keeps an integrated virtual goal from running away while the arm lags or is blocked.
    """
    offset = goal[:3, 3] - measured[:3, 3]
    dist = float(np.linalg.norm(offset))
    if dist <= max_lead_m:
        return goal
    out = goal.copy()
    out[:3, 3] = measured[:3, 3] + offset * (max_lead_m / dist)
    return out
