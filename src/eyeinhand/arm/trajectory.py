"""Joint-space point-to-point trajectories within velocity limits (paper 3.3.1: slow down Baxter).

The profile is the minimum-jerk quintic s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5, whose peak speed is
1.875 times the mean speed. The duration is chosen so that no joint exceeds ``speed_ratio`` times
its velocity limit, and all joints start and stop together (straight line in joint space).
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from eyeinhand.errors import InputError

PEAK_FACTOR = 1.875  # max ds/dtau of the quintic profile


@dataclass(frozen=True)
class JointTrajectory:
    """A straight joint-space move ``start`` -> ``goal`` over ``duration_s`` with a quintic profile."""

    start: np.ndarray
    goal: np.ndarray
    duration_s: float

    def sample(self, t_s: float) -> np.ndarray:
        """Joint positions (rad) at ``t_s`` seconds after the start (clamped to [0, duration])."""
        if self.duration_s <= 0.0:
            return self.goal.copy()
        tau = min(max(t_s / self.duration_s, 0.0), 1.0)
        s = tau ** 3 * (10.0 - 15.0 * tau + 6.0 * tau * tau)
        return self.start + s * (self.goal - self.start)

    def velocity(self, t_s: float) -> np.ndarray:
        """Joint velocities (rad/s) at ``t_s``."""
        if self.duration_s <= 0.0:
            return np.zeros_like(self.goal)
        tau = min(max(t_s / self.duration_s, 0.0), 1.0)
        ds = 30.0 * tau ** 2 * (1.0 - tau) ** 2
        return ds / self.duration_s * (self.goal - self.start)

    def peak_velocity(self) -> np.ndarray:
        if self.duration_s <= 0.0:
            return np.zeros_like(self.goal)
        return PEAK_FACTOR * np.abs(self.goal - self.start) / self.duration_s


def plan(start: Sequence[float], goal: Sequence[float], velocity_limits: Sequence[float], speed_ratio: float,
         min_duration_s: float = 0.0) -> JointTrajectory:
    """Plan a move whose peak joint speeds stay within ``speed_ratio * velocity_limits`` (rad/s)."""
    q0 = np.asarray(start, dtype=float)
    q1 = np.asarray(goal, dtype=float)
    limits = np.asarray(velocity_limits, dtype=float)
    if not (q0.shape == q1.shape == limits.shape) or q0.ndim != 1:
        raise InputError(f"start, goal and velocity limits must have the same length, got "
                         f"{q0.shape}, {q1.shape}, {limits.shape}")
    if not (np.isfinite(q0).all() and np.isfinite(q1).all()):
        raise InputError("joint positions must be finite")
    if not (0.0 < speed_ratio <= 1.0):
        raise InputError(f"speed ratio must be in (0, 1], got {speed_ratio}")
    if (limits <= 0).any():
        raise InputError("velocity limits must be > 0 rad/s")
    allowed = limits * speed_ratio
    duration = float(np.max(PEAK_FACTOR * np.abs(q1 - q0) / allowed)) if q0.size else 0.0
    return JointTrajectory(q0, q1, max(duration, min_duration_s))


def limit_step(current: Sequence[float], target: Sequence[float], max_velocity: Sequence[float],
               dt_s: float) -> np.ndarray:
    """Move from ``current`` towards ``target`` by at most ``max_velocity * dt_s`` per joint.

    The step is scaled uniformly (not clipped per joint), so the direction in joint space is kept.
    """
    q = np.asarray(current, dtype=float)
    if dt_s <= 0.0:
        return q.copy()
    delta = np.asarray(target, dtype=float) - q
    bound = np.asarray(max_velocity, dtype=float) * dt_s
    ratio = float(np.max(np.abs(delta) / bound)) if delta.size else 0.0
    if ratio > 1.0:
        delta = delta / ratio
    return q + delta


def stopping_travel(speed, elapsed_s: float, period_s: float):
    """How far a stop has gone ``elapsed_s`` into it, decelerating linearly from ``speed`` to rest over ``period_s``.

    ``speed * (s - s^2 / (2 period_s))`` with s = min(elapsed_s, period_s): speed x period_s / 2 in all; a
    period of 0 stops at once. ``speed`` may be an array (per joint, rad/s) or a number (m/s).
    """
    if period_s <= 0.0:
        return speed * 0.0
    s = min(max(elapsed_s, 0.0), period_s)
    return speed * (s - s * s / (2.0 * period_s))


def damped_stop(q0, dq0, elapsed_s: float, period_s: float, measured_velocity, gain_s: float) -> np.ndarray:
    """The joint position command ``elapsed_s`` into a stop from ``q0`` at ``dq0``: :func:`stopping_travel`'s
    linear deceleration over ``period_s``, less ``gain_s`` times the measured link velocity's excess over the
    planned one (rad/s x s = rad).

    A series-elastic link that rings about its motor is damped by moving the motor against the ringing; a
    plain position hold leaves only the spring's own damping (Baxter's: about 1 s to settle). ``gain_s`` 0
    is the plain deceleration.
    """
    q0, dq0 = np.asarray(q0, float), np.asarray(dq0, float)
    planned_velocity = dq0 * (max(0.0, 1.0 - elapsed_s / period_s) if period_s > 0.0 else 0.0)
    return damped(q0 + stopping_travel(dq0, elapsed_s, period_s), planned_velocity, measured_velocity, gain_s)


def damped(command, planned_velocity, measured_velocity, gain_s: float) -> np.ndarray:
    """The joint position ``command`` (rad) less ``gain_s`` times the measured link velocity's excess over the
    ``planned_velocity`` (rad/s x s = rad): the motor moves against the series-elastic links' ringing."""
    excess = np.asarray(measured_velocity, float) - np.asarray(planned_velocity, float)
    return np.asarray(command, float) - gain_s * excess
