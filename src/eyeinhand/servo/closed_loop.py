"""Closed-loop IBVS of point features under a pinhole camera, for checking convergence.

A static point P (camera optical frame) seen by a camera moving with twist (v, w) in its own frame
moves as dP/dt = -v - w x P, which is the model eq. (7) is derived from. The control law is
evaluated continuously (at every stage of a fourth-order Runge-Kutta step), with the true depth, so
with the current interaction matrix the error obeys de/dt = -lambda e exactly: |e(t)| = |e(0)| exp(-lambda t).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from eyeinhand.camera.model import PinholeCamera
from eyeinhand.servo.backends import IbvsLaw


@dataclass(frozen=True)
class Run:
    """One closed-loop run."""

    times_s: np.ndarray  # (K,)
    error_norm: np.ndarray  # (K,) |s - s*| in normalised image coordinates
    final_error_px: float  # pixel distance of the feature from its desired position at the end
    decay_rate: float  # -d ln|e| / dt, least-squares fit over the run, 1/s
    converged: bool


def point_rate(law: IbvsLaw, camera: PinholeCamera, points: np.ndarray) -> np.ndarray:
    """dP/dt of the points (N, 3) under the velocity the law commands for their current image."""
    uv = camera.project(points)
    velocity = law.compute(uv, points[:, 2]).velocity
    v, w = velocity[:3], velocity[3:]
    return -v[None, :] - np.cross(w[None, :], points)


def simulate(law: IbvsLaw, camera: PinholeCamera, points: np.ndarray, desired_uv: np.ndarray,
             dt_s: float = 0.2, duration_s: float = 25.0, tolerance_px: float = 0.5) -> Run:
    """Servo ``points`` (N, 3) towards ``desired_uv`` (N, 2); the law's desired features must already be set."""
    points = np.asarray(points, dtype=float).reshape(-1, 3).copy()
    steps = int(round(duration_s / dt_s))
    times = np.arange(steps + 1) * dt_s
    errors = np.empty(steps + 1)

    def error_norm(p):
        x, y = camera.to_normalized(*camera.project(p).T)
        dx, dy = camera.to_normalized(desired_uv[:, 0], desired_uv[:, 1])
        return float(np.linalg.norm(np.concatenate([x - dx, y - dy])))

    errors[0] = error_norm(points)
    for k in range(steps):
        k1 = point_rate(law, camera, points)
        k2 = point_rate(law, camera, points + 0.5 * dt_s * k1)
        k3 = point_rate(law, camera, points + 0.5 * dt_s * k2)
        k4 = point_rate(law, camera, points + dt_s * k3)
        points = points + dt_s / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        errors[k + 1] = error_norm(points)
    final_px = float(np.linalg.norm(camera.project(points) - desired_uv, axis=1).max())
    usable = errors > 1e-12
    slope = np.polyfit(times[usable], np.log(errors[usable]), 1)[0] if usable.sum() >= 2 else float("nan")
    return Run(times, errors, final_px, float(-slope), bool(final_px <= tolerance_px))
