"""Joint-level dynamics of the simulated arm: velocity-limited position servos, optionally series-elastic.

Each joint has a *motor* angle ``theta`` and a *link* angle ``q`` (the one reported and rendered).

* The motor tracks its target with a saturated proportional law: ``theta_dot = clip(gain * (target -
  theta), +-speed)``, where ``speed`` is the joint's velocity limit times the speed ratio (POSITION
  mode), or follows a commanded velocity (VELOCITY mode, clipped to the velocity limit). The motor
  never leaves the joint limits.
* Rigid model (``series_elastic=False``): ``q = theta``.
* Series-elastic model (Baxter's SEAs): the link is coupled to the motor by a spring and damper,
  ``q_ddot = k * (theta - q) + d * (theta_dot - q_dot)`` (per unit inertia, so ``k = omega_n^2`` in
  1/s^2 and ``d = 2 zeta omega_n`` in 1/s). A fast move reaches the target with a large link velocity
  and rings about it; a slow move arrives with little and does not overshoot (Barth et al. 2016, sec. 5).
* The link never turns faster than the joint's velocity limit, whatever the motor does (Baxter's joint
  controllers cap the joint speed): the spring's pull beyond the limit is lost, as in a saturating
  velocity loop. A step at speed ratio 1 reaches the limit, then overshoots and rings at most that fast.
* A hold (what Baxter does when joint commands stop arriving) keeps the joint angles the arm has at
  that moment. With the series-elastic model those are the link angles: the joint controller servoes
  the motor to ``hold - hold_damping_s * q_dot`` at ``hold_gain``, so it works against the link's
  velocity and the link comes to rest instead of ringing about a motor stopped under way.
"""
from __future__ import annotations

import numpy as np


class JointDynamics:
    """Integrates motor and link angles of n joints. All arrays have shape (n,); SI units (rad, s)."""

    def __init__(self, q0, lower, upper, velocity_limits, position_gain: float = 10.0, series_elastic: bool = False,
                 stiffness=None, damping=None, substep_s: float = 0.0025, hold_gain: float | None = None,
                 hold_damping_s: float = 0.0):
        self.lower = np.asarray(lower, float)
        self.upper = np.asarray(upper, float)
        self.velocity_limits = np.asarray(velocity_limits, float)
        self.position_gain = float(position_gain)
        self.series_elastic = bool(series_elastic)
        n = len(self.lower)
        self.stiffness = np.full(n, 150.0) if stiffness is None else np.asarray(stiffness, float)
        self.damping = np.full(n, 5.0) if damping is None else np.asarray(damping, float)
        self.substep_s = float(substep_s)
        self.hold_gain = self.position_gain if hold_gain is None else float(hold_gain)
        self.hold_damping_s = float(hold_damping_s)
        self._held = None  # the link angles a hold keeps (series-elastic only), else None
        self.theta = np.clip(np.asarray(q0, float), self.lower, self.upper)
        self.theta_dot = np.zeros(n)
        self.q = self.theta.copy()
        self.q_dot = np.zeros(n)
        self.target = self.theta.copy()
        self.mode = "position"
        self.speed_ratio = 1.0
        self.velocity_command = np.zeros(n)

    def set_position_target(self, target, speed_ratio: float | None = None) -> None:
        self.target = np.clip(np.asarray(target, float), self.lower, self.upper)
        self._held = None
        if speed_ratio is not None:
            self.speed_ratio = float(np.clip(speed_ratio, 0.0, 1.0))
        self.mode = "position"

    def set_velocity(self, velocity) -> None:
        self.velocity_command = np.clip(np.asarray(velocity, float), -self.velocity_limits, self.velocity_limits)
        self.mode = "velocity"
        self._held = None

    def hold(self) -> None:
        """Hold the joint angles of now (what Baxter does when commands stop arriving): the link angles, damped,
        with the series-elastic model; the motor angles (= the link's) with the rigid one."""
        if self.series_elastic:
            self.set_position_target(self.q.copy())
            self._held = self.target.copy()
        else:
            self.set_position_target(self.theta.copy())

    def reset(self, q) -> None:
        self.theta = np.clip(np.asarray(q, float), self.lower, self.upper)
        self.q = self.theta.copy()
        self.theta_dot[:] = 0.0
        self.q_dot[:] = 0.0
        self.target = self.theta.copy()
        self.mode = "position"
        self._held = None

    def at_rest(self) -> bool:
        """True when nothing would change: the motor is on its position target and the link on the motor."""
        return (self.mode == "position" and not self.q_dot.any() and not self.theta_dot.any()
                and np.array_equal(self.theta, self.target) and np.array_equal(self.q, self.theta))

    def step(self, dt: float) -> None:
        if self.at_rest():
            return
        steps = max(1, int(round(dt / self.substep_s)))
        h = dt / steps
        for _ in range(steps):
            if self.mode == "velocity":
                vel = self.velocity_command.copy()
            elif self._held is not None:  # a hold: the joint controller at full speed, against the link's velocity
                moving = np.abs(self.q_dot) > 1e-6  # (then exactly on the held angles, so the joint can settle)
                self.target = np.clip(np.where(moving, self._held - self.hold_damping_s * self.q_dot, self._held),
                                      self.lower, self.upper)
                vel = np.clip(self.hold_gain * (self.target - self.theta), -self.velocity_limits, self.velocity_limits)
            else:
                speed = self.velocity_limits * self.speed_ratio
                vel = np.clip(self.position_gain * (self.target - self.theta), -speed, speed)
            if self.mode == "position":  # land exactly on the target instead of creeping towards it forever
                close = np.abs(self.target - self.theta) < 1e-9
                vel[close] = 0.0
                theta = np.where(close, self.target, self.theta + vel * h)
            else:
                theta = self.theta + vel * h
            theta = np.clip(theta, self.lower, self.upper)
            self.theta_dot = (theta - self.theta) / h
            self.theta = theta
            if self.series_elastic:
                acc = self.stiffness * (self.theta - self.q) + self.damping * (self.theta_dot - self.q_dot)
                self.q_dot = np.clip(self.q_dot + acc * h,   # semi-implicit Euler: stable for k h^2 << 1
                                     -self.velocity_limits, self.velocity_limits)
                self.q = self.q + self.q_dot * h
                if np.all(np.abs(self.theta - self.q) < 1e-9) and np.all(np.abs(self.q_dot) < 1e-9) \
                        and not self.theta_dot.any():
                    self.q, self.q_dot = self.theta.copy(), np.zeros_like(self.q_dot)  # settled exactly
            else:
                self.q = self.theta.copy()
                self.q_dot = self.theta_dot.copy()
