"""Baxter's joint command semantics for the simulated right arm (numpy only, no pybullet, no ROS).

What the real robot does with what arrives on ``/robot/limb/right/...`` (RSDK 1.2.0; see the Baxter
reference INTERFACE.md), over the joint model of :mod:`eyeinhand.sim.joints`:

* ``joint_command`` (JointCommand): POSITION_MODE (and RAW_POSITION_MODE, treated alike) moves the
  given joints to their targets at the speed ratio times the velocity limits; VELOCITY_MODE follows
  the given velocities. Joints left out keep their current command. A command must be repeated faster
  than ``command_timeout_s``: without one for that long the arm leaves the mode and holds its joint
  angles of that moment (damped, see :meth:`JointDynamics.hold`). A disabled robot ignores commands.
* ``set_speed_ratio`` (Float64): the fraction of the velocity limits for position moves, clipped to
  [0, 1] as Baxter does; it applies from the next position command.
* ``joint_command_timeout`` (Float64): the command timeout, s.

Every value is checked: a command or value that cannot be used raises :class:`Rejected` and changes
nothing (the arm keeps doing what it did); one that can be used after clamping (a target beyond a
joint limit, a velocity beyond the velocity limit, a speed ratio outside [0, 1]) is applied clamped
and reported as a :class:`Notice`. Both carry a ``cause`` (the kind of problem) so a caller can
throttle its warnings per cause.
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from eyeinhand.config import Param
from eyeinhand.errors import InputError
from eyeinhand.sim.joints import JointDynamics

SPEC = [
    Param("start_enabled", bool, "robot enabled at start (the real robot boots disabled)"),
    Param("command_timeout_s", float, "joint_command timeout before holding, s", 0.01, 10.0),
    Param("speed_ratio", float, "POSITION mode speed, fraction of the velocity limits", 0.0, 1.0),
    Param("position_gain", float, "motor position servo gain, 1/s", 0.1, 1000.0),
    Param("series_elastic", bool, "spring/damper between motor and link"),
    Param("sea_stiffness", list, "per-joint spring, 1/s^2 (7 values)"),
    Param("sea_damping", list, "per-joint damper, 1/s (7 values)"),
    Param("hold_gain", float, "joint controller gain of a hold, 1/s", 0.1, 1000.0),
    Param("hold_damping_s", float, "a hold's motor offset against the link velocity, s (rad per rad/s)", 0.0, 1.0),
]
_RANGES = {p.name: p for p in SPEC}


class Rejected(InputError):
    """A command or value that was not applied; ``cause`` names the kind of problem."""

    def __init__(self, cause: str, text: str):
        super().__init__(text)
        self.cause = cause


@dataclass(frozen=True)
class Notice:
    """Something applied after clamping: ``cause`` the kind of problem, ``text`` the one-line warning."""

    cause: str
    text: str


def _number(value) -> float | None:
    """``value`` as a finite float, or None."""
    if isinstance(value, bool):
        return None
    try:
        x = float(value)
    except (TypeError, ValueError):
        return None
    return x if math.isfinite(x) else None


class BaxterArm:
    """One arm as Baxter's joint controllers present it: enable, JointCommand modes, timeout, speed ratio.

    ``names`` are the arm's joint names in order; ``lower``, ``upper`` (rad) and ``velocity_limits``
    (rad/s) have one value per joint; ``params`` holds the keys of :data:`SPEC`. Times are sim seconds,
    passed in by the caller."""

    def __init__(self, names: Sequence[str], q0, lower, upper, velocity_limits, params: dict):
        self.names = list(names)
        self.lower, self.upper = np.asarray(lower, float), np.asarray(upper, float)
        self.velocity_limits = np.asarray(velocity_limits, float)
        self.joints = JointDynamics(q0, self.lower, self.upper, self.velocity_limits, params["position_gain"],
                                    params["series_elastic"], params["sea_stiffness"], params["sea_damping"],
                                    hold_gain=params["hold_gain"], hold_damping_s=params["hold_damping_s"])
        self.speed_ratio = float(params["speed_ratio"])
        self.joints.speed_ratio = self.speed_ratio
        self.command_timeout_s = float(params["command_timeout_s"])
        self.enabled = bool(params["start_enabled"])
        self.last_command_time_s = -math.inf
        self.holding = True

    # --- robot-level settings ------------------------------------------------------------------------
    def set_enabled(self, enabled: bool) -> None:
        """Enable or disable the arm; disabling holds the joint angles of now."""
        self.enabled = bool(enabled)
        if not self.enabled:
            self.joints.hold()
            self.holding = True

    def set_speed_ratio(self, ratio) -> list[Notice]:
        """Speed ratio for the next position commands; outside [0, 1] it is clipped (as on Baxter)."""
        spec = _RANGES["speed_ratio"]
        x = _number(ratio)
        if x is None:
            raise Rejected("speed_ratio invalid", f"speed ratio {ratio!r} ignored: must be a finite number in "
                                                  f"{spec.describe_range()}; keeping {self.speed_ratio}")
        clipped = min(max(x, spec.low), spec.high)
        self.speed_ratio = clipped
        if clipped != x:
            return [Notice("speed_ratio clipped", f"speed ratio {x} outside {spec.describe_range()}: clipped to "
                                                  f"{clipped}")]
        return []

    def set_command_timeout(self, seconds) -> None:
        """The joint command timeout, s; a value outside its range is ignored."""
        spec = _RANGES["command_timeout_s"]
        x = _number(seconds)
        if x is None or not spec.low <= x <= spec.high:
            raise Rejected("joint_command_timeout invalid",
                           f"joint_command_timeout {seconds!r} s ignored: must be in {spec.describe_range()} s; "
                           f"keeping {self.command_timeout_s} s")
        self.command_timeout_s = x

    # --- commands ------------------------------------------------------------------------------------
    def command(self, mode: str, names, values, time_s: float) -> list[Notice]:
        """Apply one JointCommand at sim time ``time_s``: ``mode`` 'position' or 'velocity'.

        Raises :class:`Rejected`, and changes nothing, for a command that cannot be used: unknown mode,
        robot disabled, names/values length mismatch, empty, a non-finite value, a duplicate joint or a
        joint that is not on this arm. Returns a Notice naming the targets clamped to the joint
        limits or the velocities clamped to the velocity limits, if any."""
        if mode not in ("position", "velocity"):
            raise Rejected("mode", f"unsupported command mode {mode!r} (POSITION_MODE or VELOCITY_MODE)")
        if not self.enabled:
            raise Rejected("disabled", "robot is disabled: command ignored (publish true on /robot/set_super_enable)")
        names, values = list(names), list(values)
        if len(names) != len(values):
            raise Rejected("length mismatch", f"{len(names)} joint names but {len(values)} command values")
        if not names:
            raise Rejected("empty", "empty command")
        numbers = [_number(v) for v in values]
        if any(x is None for x in numbers):
            bad = [f"{n}={v!r}" for n, v, x in zip(names, values, numbers) if x is None]
            raise Rejected("non-finite", f"non-finite command value(s) {', '.join(bad)}")
        duplicates = sorted({n for n in names if names.count(n) > 1})
        if duplicates:
            raise Rejected("duplicate joint", f"joint(s) named more than once: {', '.join(duplicates)}")
        unknown = [n for n in names if n not in self.names]
        if unknown:
            raise Rejected("unknown joint", f"joint(s) not on this arm: {', '.join(map(repr, unknown))} "
                                            f"(known: {', '.join(self.names)})")
        pairs = [(self.names.index(n), x) for n, x in zip(names, numbers)]
        clamped = []
        if mode == "position":
            lo, hi = self.lower, self.upper
            target = self.joints.target.copy() if not self.holding and self.joints.mode == "position" \
                else self.joints.theta.copy()
            for i, v in pairs:
                if not lo[i] <= v <= hi[i]:
                    clamped.append(f"{self.names[i]} {v:.4f} to [{lo[i]:.4f}, {hi[i]:.4f}]")
                target[i] = np.clip(v, lo[i], hi[i])
            self.joints.set_position_target(target, self.speed_ratio)
            notices = [Notice("target clamped", "target(s) clamped to the joint limits, rad: "
                              + ", ".join(clamped))] if clamped else []
        else:
            vmax = self.velocity_limits
            vel = self.joints.velocity_command.copy() if self.joints.mode == "velocity" and not self.holding \
                else np.zeros(len(self.names))
            for i, v in pairs:
                if abs(v) > vmax[i]:
                    clamped.append(f"{self.names[i]} {v:.3f} to +-{vmax[i]:.2f}")
                vel[i] = np.clip(v, -vmax[i], vmax[i])
            self.joints.set_velocity(vel)
            notices = [Notice("velocity clamped", "velocity(ies) clamped to the velocity limits, rad/s: "
                              + ", ".join(clamped))] if clamped else []
        self.last_command_time_s = time_s
        self.holding = False
        return notices

    def step(self, dt: float, time_s: float) -> None:
        """Advance ``dt`` s from sim time ``time_s``: hold once the last command is older than the timeout."""
        if not self.holding and time_s - self.last_command_time_s > self.command_timeout_s:
            self.joints.hold()
            self.holding = True
        self.joints.step(dt)

    def reset(self, q) -> None:
        """Teleport to ``q`` at rest and hold there (for tests and set-up, not for control)."""
        self.joints.reset(q)
        self.holding = True
