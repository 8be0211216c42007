"""Forward and inverse kinematics of a URDF chain in numpy (no pybullet, no ROS).

:class:`Kinematics` reads a URDF (by default the project's ``urdf/baxter.urdf``) and gives

* ``fk(q, link)`` -> (position (3,), quaternion xyzw (4,)) of ``link`` in the root frame ``base``;
* ``transform(q, link)`` -> 4x4 homogeneous matrix;
* ``jacobian(q, link)`` -> 6x7 geometric Jacobian (linear; angular) in ``base``;
* ``ik(position, quaternion, seeds)`` -> :class:`IKResult` with the real Baxter service's semantics:
  a solution within the joint limits whose position error is at most ``position_tolerance_m`` and whose
  orientation error is at most ``orientation_tolerance_rad``, or ``valid=False``. Never a silently wrong
  solution: every returned solution is re-checked by forward kinematics.

``q`` is always the 7 right-arm joints in Baxter's order (``RIGHT_ARM_JOINTS``) unless another chain
is requested with ``joints=``.
"""
from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from eyeinhand.errors import ConfigError, InputError
from eyeinhand.geometry import (
    check_position,
    check_quaternion,
    matrix_to_quat,
    quat_to_matrix,
    rotation_error,
    rpy_matrix,
    so3_exp,
)
from eyeinhand.sim.description import RIGHT_ARM_JOINTS, URDF_PATH

# result types of baxter_core_msgs/SolvePositionIK
RESULT_INVALID, SEED_USER, SEED_CURRENT, SEED_NS_MAP = 0, 1, 2, 3


@dataclass
class _Joint:
    name: str
    kind: str
    parent: str
    child: str
    origin: np.ndarray  # 4x4
    axis: np.ndarray
    lower: float = -math.inf
    upper: float = math.inf
    velocity: float = math.inf


@dataclass
class IKResult:
    """Outcome of one IK request. ``q`` is None unless ``valid``."""

    valid: bool
    q: np.ndarray | None
    result_type: int
    position_error_m: float = math.inf
    orientation_error_rad: float = math.inf
    reason: str = ""


@dataclass
class Kinematics:
    """Kinematic tree of a URDF with FK, Jacobian and IK for one chain of revolute joints."""

    joints_by_child: dict
    joints: tuple = RIGHT_ARM_JOINTS
    lower: np.ndarray = field(default=None)
    upper: np.ndarray = field(default=None)
    velocity_limits: np.ndarray = field(default=None)
    position_tolerance_m: float = 0.001
    orientation_tolerance_rad: float = 0.005
    root: str = "base"

    @classmethod
    def from_urdf(cls, path: str | Path = URDF_PATH, joints=RIGHT_ARM_JOINTS, **kwargs) -> Kinematics:
        try:
            tree = ET.parse(str(path))
        except (OSError, ET.ParseError) as err:
            raise ConfigError(f"cannot read URDF {path}: {err}") from None
        by_child, by_name = {}, {}
        for el in tree.getroot().iter("joint"):
            origin = el.find("origin")
            xyz = [float(v) for v in (origin.get("xyz", "0 0 0") if origin is not None else "0 0 0").split()]
            rpy = [float(v) for v in (origin.get("rpy", "0 0 0") if origin is not None else "0 0 0").split()]
            t = np.eye(4)
            t[:3, :3] = rpy_matrix(*rpy)
            t[:3, 3] = xyz
            axis_el = el.find("axis")
            axis = np.array([float(v) for v in axis_el.get("xyz").split()]) if axis_el is not None else np.zeros(3)
            j = _Joint(el.get("name"), el.get("type"), el.find("parent").get("link"), el.find("child").get("link"),
                       t, axis)
            lim = el.find("limit")
            if lim is not None and j.kind == "revolute":
                j.lower, j.upper = float(lim.get("lower")), float(lim.get("upper"))
                j.velocity = float(lim.get("velocity"))
            by_child[j.child] = j
            by_name[j.name] = j
        missing = [n for n in joints if n not in by_name]
        if missing:
            raise ConfigError(f"URDF {path} lacks joint(s) {', '.join(missing)}")
        kin = cls(by_child, tuple(joints), **kwargs)
        kin.lower = np.array([by_name[n].lower for n in joints])
        kin.upper = np.array([by_name[n].upper for n in joints])
        kin.velocity_limits = np.array([by_name[n].velocity for n in joints])
        kin._chains = {}
        return kin

    # --- forward kinematics ------------------------------------------------------------------------
    def has_link(self, link: str) -> bool:
        return link == self.root or link in self.joints_by_child

    def _chain(self, link: str) -> list:
        chains = self.__dict__.setdefault("_chains", {})
        if link not in chains:
            if not self.has_link(link):
                raise InputError(f"unknown link {link!r}")
            chain, cur = [], link
            while cur != self.root:
                j = self.joints_by_child.get(cur)
                if j is None:
                    raise InputError(f"link {link!r} is not connected to {self.root!r}")
                chain.append(j)
                cur = j.parent
            chains[link] = chain[::-1]
        return chains[link]

    def _compiled(self, link: str) -> list:
        """The chain to ``link`` as (origin 4x4, index into q or -1, axis) tuples, cached."""
        cache = self.__dict__.setdefault("_compiled_chains", {})
        if link not in cache:
            cache[link] = [(j.origin, self.joints.index(j.name) if j.name in self.joints else -1, j.axis,
                            j.kind in ("revolute", "continuous"), j.name) for j in self._chain(link)]
        return cache[link]

    def _forward(self, q, link: str, want_axes: bool):
        """End pose of ``link`` and, if wanted, (q index, joint origin, joint axis) of every arm joint."""
        q = np.asarray(q, float)
        t = np.eye(4)
        axes = []
        for origin, index, axis, revolute, _name in self._compiled(link):
            t = t @ origin
            if revolute:
                angle = q[index] if index >= 0 else 0.0
                if axis[0] == 0.0 and axis[1] == 0.0:  # rotation about local z (every Baxter joint)
                    c, s_ = math.cos(angle * axis[2]), math.sin(angle * axis[2])
                    x, y = t[:3, 0].copy(), t[:3, 1].copy()
                    t[:3, 0] = c * x + s_ * y
                    t[:3, 1] = c * y - s_ * x
                else:
                    r = np.eye(4)
                    r[:3, :3] = so3_exp(axis * angle)
                    t = t @ r
                if want_axes and index >= 0:
                    axes.append((index, t[:3, 3].copy(), t[:3, :3] @ axis))
        return t, axes

    def transform(self, q, link: str = "right_gripper") -> np.ndarray:
        """4x4 pose of ``link`` in ``base`` for the arm joint values ``q``."""
        return self._forward(q, link, False)[0]

    def fk(self, q, link: str = "right_gripper") -> tuple[np.ndarray, np.ndarray]:
        """(position (3,), quaternion xyzw (4,)) of ``link`` in ``base``."""
        t = self.transform(q, link)
        return t[:3, 3].copy(), matrix_to_quat(t[:3, :3])

    def jacobian(self, q, link: str = "right_gripper") -> np.ndarray:
        """6x7 geometric Jacobian of ``link``'s origin: rows vx vy vz wx wy wz in ``base``."""
        return self.transform_and_jacobian(q, link)[1]

    def transform_and_jacobian(self, q, link: str = "right_gripper") -> tuple[np.ndarray, np.ndarray]:
        """(4x4 pose, 6x7 Jacobian) of ``link`` in one pass along the chain."""
        t_end, axes = self._forward(q, link, True)
        jac = np.zeros((6, len(self.joints)))
        if axes:
            idx = [a[0] for a in axes]
            z = np.array([a[2] for a in axes])
            r = t_end[:3, 3] - np.array([a[1] for a in axes])
            # z x r, written out (np.cross is slow for many tiny calls)
            jac[0, idx] = z[:, 1] * r[:, 2] - z[:, 2] * r[:, 1]
            jac[1, idx] = z[:, 2] * r[:, 0] - z[:, 0] * r[:, 2]
            jac[2, idx] = z[:, 0] * r[:, 1] - z[:, 1] * r[:, 0]
            jac[3:, idx] = z.T
        return t_end, jac

    # --- inverse kinematics ------------------------------------------------------------------------
    def within_limits(self, q, margin: float = 1e-9) -> bool:
        q = np.asarray(q, float)
        return bool(np.all(q >= self.lower - margin) and np.all(q <= self.upper + margin))

    def errors(self, q, position, rotation, link="right_gripper") -> tuple[float, float]:
        t = self.transform(q, link)
        return float(np.linalg.norm(position - t[:3, 3])), float(np.linalg.norm(rotation_error(rotation, t[:3, :3])))

    def solve(self, position, rotation, seed, link="right_gripper", iterations: int = 150) -> np.ndarray:
        """Damped least squares from ``seed``, projected onto the joint limits at every step."""
        q = np.clip(np.asarray(seed, float), self.lower, self.upper)
        damping = 0.05
        history = []
        for it in range(iterations):
            t, jac = self.transform_and_jacobian(q, link)
            err = np.concatenate([position - t[:3, 3], rotation_error(rotation, t[:3, :3])])
            if np.linalg.norm(err[:3]) < 1e-6 and np.linalg.norm(err[3:]) < 1e-6:
                break
            step = np.linalg.norm(err)
            history.append(step)
            # stuck (a joint limit or the edge of the workspace): give up on this seed early
            if it >= 30 and history[-11] - step < 1e-5 * max(history[-11], 1e-9) and step > 1e-4:
                break
            if step > 0.2:  # keep each Cartesian correction small so the linearisation holds
                err *= 0.2 / step
            lam = damping * damping * (1.0 + 10.0 * min(step, 1.0))
            dq = jac.T @ np.linalg.solve(jac @ jac.T + lam * np.eye(6), err)
            q = np.clip(q + dq, self.lower, self.upper)
        return q

    def fallback_seeds(self, count: int = 12, rng_seed: int = 7) -> list[np.ndarray]:
        """Deterministic seeds spread over the joint space (the solver's 'null-space map' stand-in)."""
        rng = np.random.default_rng(rng_seed)
        named = [np.array([0.0, -0.55, 0.0, 0.75, 0.0, 1.26, 0.0]),     # neutral
                 np.array([0.08, -1.0, 1.19, 1.94, -0.67, 1.03, 0.50]),  # untuck
                 np.array([0.3, -0.3, 0.0, 0.3, 0.0, 1.57, 0.0])]
        lo, hi = np.maximum(self.lower, -2.5), np.minimum(self.upper, 2.5)
        return named + [rng.uniform(lo, hi) for _ in range(max(0, count - len(named)))]

    def ik(self, position, quaternion, user_seed=None, current=None, seed_mode: int = 0,
           link: str = "right_gripper", fallback_count: int = 12) -> IKResult:
        """Solve for ``link`` at (``position``, ``quaternion`` xyzw) in ``base``.

        Seeds follow Baxter's IK service: the user seed (if given and the mode allows), then the
        current joint angles, then (SEED_AUTO only) deterministic fallback seeds; ``result_type`` names
        the seed that produced the valid solution, or RESULT_INVALID.
        """
        try:
            position = check_position(position)
            rotation = quat_to_matrix(check_quaternion(quaternion))
        except InputError as err:
            return IKResult(False, None, RESULT_INVALID, reason=str(err))
        attempts = []
        if user_seed is not None and seed_mode in (0, SEED_USER):
            attempts.append((SEED_USER, user_seed))
        if current is not None and seed_mode in (0, SEED_CURRENT):
            attempts.append((SEED_CURRENT, current))
        if seed_mode in (0, SEED_NS_MAP):
            attempts += [(SEED_NS_MAP, s) for s in self.fallback_seeds(fallback_count)]
        best = IKResult(False, None, RESULT_INVALID, reason="no seed")
        for kind, seed in attempts:
            seed = np.asarray(seed, float).reshape(-1)
            if seed.shape != (len(self.joints),) or not np.isfinite(seed).all():
                continue
            q = self.solve(position, rotation, seed, link)
            pos_err, rot_err = self.errors(q, position, rotation, link)
            if pos_err <= self.position_tolerance_m and rot_err <= self.orientation_tolerance_rad \
                    and self.within_limits(q):
                return IKResult(True, q, kind, pos_err, rot_err)
            if pos_err < best.position_error_m:
                best = IKResult(False, None, RESULT_INVALID, pos_err, rot_err,
                                reason=f"not reachable within joint limits (best error {pos_err * 1000:.1f} mm, "
                                       f"{math.degrees(rot_err):.2f} deg)")
        return best
