"""Forward and inverse kinematics of a URDF chain in numpy (no pybullet, no ROS).

:class:`Kinematics` reads a URDF (by default the project's ``urdf/baxter.urdf``) and gives

* ``fk(q, link)`` -> (position (3,), quaternion xyzw (4,)) of ``link`` in the root frame ``base``;
* ``transform(q, link)`` -> 4x4 homogeneous matrix;
* ``jacobian(q, link)`` -> 6x7 geometric Jacobian (linear; angular) in ``base``;
* ``ik(position, quaternion, seeds)`` -> :class:`IKResult` with the real Baxter service's semantics:
  a solution within the joint limits whose position error is at most ``position_tolerance_m`` and whose
  orientation error is at most ``orientation_tolerance_rad``, or ``valid=False``. Never a silently wrong
  solution: every returned solution is re-checked by forward kinematics. Poses outside the arm's
  reachable shell (``outside_reach``) are invalid at once; ``budget_s`` bounds a solve's CPU time.

``q`` is always the 7 right-arm joints in Baxter's order (``RIGHT_ARM_JOINTS``) unless another chain
is requested with ``joints=``.
"""
from __future__ import annotations

import math
import time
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


@dataclass(frozen=True)
class _Chain:
    """A chain folded for batched FK: arm-joint origins (J, 4, 4), their indices into q (J,), unit axes
    (J, 3), the origins times the axes' skew matrices and times their squares (J, 4, 4), the fixed tail
    (4, 4)."""

    origins: np.ndarray
    indices: np.ndarray
    axes: np.ndarray
    origins_skew: np.ndarray
    origins_skew2: np.ndarray
    tail: np.ndarray


# A seed is given up as stuck (at a joint limit, or creeping along the edge of the workspace) from iteration
# STUCK_AFTER on, when its error is not STUCK_GAIN (a fraction) below the best of its last STUCK_WINDOW
# iterations. A converging seed gains far more than that (damped least squares near a solution roughly halves
# the error every few iterations); seeds that oscillate or creep kept an unreachable pose busy for all the
# iterations.
STUCK_AFTER, STUCK_WINDOW, STUCK_GAIN = 20, 10, 0.02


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

    def _compiled(self, link: str) -> _Chain:
        """The chain to ``link`` folded for batched evaluation, cached.

        Every fixed joint (and every revolute joint outside ``joints``, held at 0) is multiplied into the
        origin of the next arm joint, so the chain is origin_k x rotation(q_k) for the arm joints, then a
        fixed tail.
        """
        cache = self.__dict__.setdefault("_compiled_chains", {})
        if link not in cache:
            origins, indices, axes = [], [], []
            fixed = np.eye(4)
            for j in self._chain(link):
                fixed = fixed @ j.origin
                if j.kind in ("revolute", "continuous") and j.name in self.joints:
                    origins.append(fixed)
                    indices.append(self.joints.index(j.name))
                    axes.append(j.axis / np.linalg.norm(j.axis))
                    fixed = np.eye(4)
            origins = np.array(origins).reshape(-1, 4, 4)
            axes = np.array(axes).reshape(-1, 3)
            skew = np.zeros((len(axes), 4, 4))
            skew[:, 0, 1], skew[:, 0, 2], skew[:, 1, 2] = -axes[:, 2], axes[:, 1], -axes[:, 0]
            skew -= skew.transpose(0, 2, 1)
            # Rodrigues: origin @ rotation(angle) = origin + sin(angle) origin K + (1 - cos(angle)) origin K^2
            cache[link] = _Chain(origins, np.array(indices, int), axes, origins @ skew, origins @ skew @ skew,
                                 fixed)
        return cache[link]

    def _batch_forward(self, qs: np.ndarray, link: str) -> tuple[np.ndarray, np.ndarray]:
        """Poses for joint vectors ``qs`` (S, n): (S, 4, 4) of ``link`` and (S, J, 4, 4) of every arm joint
        frame on the chain (after its rotation)."""
        chain = self._compiled(link)
        angles = qs[:, chain.indices][..., None, None]
        local = chain.origins + np.sin(angles) * chain.origins_skew + (1.0 - np.cos(angles)) * chain.origins_skew2
        frames = np.empty_like(local)
        t = frames[:, 0] = local[:, 0]
        for k in range(1, local.shape[1]):
            t = frames[:, k] = t @ local[:, k]
        return t @ chain.tail, frames

    def _batch_jacobian(self, t_end: np.ndarray, frames: np.ndarray, link: str) -> np.ndarray:
        """(S, 6, n) geometric Jacobians of ``link``'s origin from :meth:`_batch_forward`'s output."""
        chain = self._compiled(link)
        z = np.einsum("skab,kb->sak", frames[..., :3, :3], chain.axes)  # joint axes as columns
        r = t_end[:, :3, 3, None] - frames[..., :3, 3].transpose(0, 2, 1)
        jac = np.zeros((len(t_end), 6, len(self.joints)))
        # z x r, written out (np.cross is slow for small arrays)
        jac[:, :3, chain.indices] = z[:, [1, 2, 0]] * r[:, [2, 0, 1]] - z[:, [2, 0, 1]] * r[:, [1, 2, 0]]
        jac[:, 3:, chain.indices] = z
        return jac

    def transform(self, q, link: str = "right_gripper") -> np.ndarray:
        """4x4 pose of ``link`` in ``base`` for the arm joint values ``q``."""
        return self._batch_forward(np.asarray(q, float).reshape(1, -1), link)[0][0]

    def fk(self, q, link: str = "right_gripper") -> tuple[np.ndarray, np.ndarray]:
        """(position (3,), quaternion xyzw (4,)) of ``link`` in ``base``."""
        t = self.transform(q, link)
        return t[:3, 3].copy(), matrix_to_quat(t[:3, :3])

    def jacobian(self, q, link: str = "right_gripper") -> np.ndarray:
        """6x7 geometric Jacobian of ``link``'s origin: rows vx vy vz wx wy wz in ``base``."""
        return self.transform_and_jacobian(q, link)[1]

    def transform_and_jacobian(self, q, link: str = "right_gripper") -> tuple[np.ndarray, np.ndarray]:
        """(4x4 pose, 6x7 Jacobian) of ``link`` in one pass along the chain."""
        t_end, frames = self._batch_forward(np.asarray(q, float).reshape(1, -1), link)
        return t_end[0], self._batch_jacobian(t_end, frames, link)[0]

    # --- inverse kinematics ------------------------------------------------------------------------
    def within_limits(self, q, margin: float = 1e-9):
        """Whether joint vector ``q`` (n,) is within the limits; for (S, n), one bool per row."""
        q = np.asarray(q, float)
        inside = np.all((q >= self.lower - margin) & (q <= self.upper + margin), axis=-1)
        return bool(inside) if q.ndim == 1 else inside

    def outside_reach(self, position, rotation, link: str = "right_gripper") -> str | None:
        """Why (``position``, ``rotation``) of ``link`` is outside the arm's reachable shell, or None.

        The wrist point (the last arm joint's origin, or the one before when it lies on the last joint's
        axis, as Baxter's w1 does on w2's) is fixed in ``link``'s frame, so the request puts it at one
        place. The second joint's origin lies on a circle about the first joint's axis (fixed in
        ``base``). The links from there to the wrist point are at most as long as the sum of their
        lengths (two consecutive links count as one when the joint between them turns about the first
        one's direction, as Baxter's e0 and w0 do), so a wrist point farther than that from the circle
        is out of reach for any joint angles: the check never rejects a reachable pose. A solution may miss
        the pose by the tolerances, so the shell is that much larger.
        """
        shell = self.__dict__.setdefault("_shells", {})
        if link not in shell:
            shell[link] = self._shell(link)
        if shell[link] is None:
            return None
        centre, axis, height, radius, reach, wrist_in_link = shell[link]
        d = np.asarray(position, float) + rotation @ wrist_in_link - centre
        axial = float(d @ axis)
        distance = math.hypot(float(np.linalg.norm(d - axial * axis)) - radius, axial - height)
        # an accepted solution's wrist point may lie this far from the requested one
        slack = self.position_tolerance_m + self.orientation_tolerance_rad * float(np.linalg.norm(wrist_in_link))
        if distance > reach + slack + 1e-9:
            return (f"outside the arm's reach: the wrist would be {distance:.3f} m from the shoulder, "
                    f"the links reach {reach:.3f} m")
        return None

    def _shell(self, link: str):
        """(first axis point, axis, second origin's height along and radius about it, reach, wrist point in
        ``link``'s frame) for :meth:`outside_reach`; None for chains of fewer than three arm joints."""
        chain = self._compiled(link)
        n = len(chain.indices)
        if n < 3:
            return None
        shift = [o[:3, 3] for o in chain.origins]  # joint k's origin in joint k-1's frame
        turns = [o[:3, :3] @ a for o, a in zip(chain.origins, chain.axes)]  # joint k's axis, same frame

        def along_axis(k):  # joint k's origin lies on joint k's axis through joint k-1's origin
            return np.linalg.norm(np.cross(shift[k], turns[k])) < 1e-9

        wrist, wrist_in_last = n - 1, np.zeros(3)
        if along_axis(n - 1):
            wrist, wrist_in_last = n - 2, -chain.origins[n - 1][:3, :3].T @ shift[n - 1]
        reach, k = 0.0, 2
        while k <= wrist:
            link_vector = shift[k]
            if k < wrist and along_axis(k):
                link_vector = shift[k] + chain.origins[k][:3, :3] @ shift[k + 1]
                k += 1
            reach += float(np.linalg.norm(link_vector))
            k += 1
        height = float(shift[1] @ chain.axes[0])
        radius = float(np.linalg.norm(shift[1] - height * chain.axes[0]))
        tail_r, tail_t = chain.tail[:3, :3], chain.tail[:3, 3]
        return (chain.origins[0][:3, 3], chain.origins[0][:3, :3] @ chain.axes[0], height, radius, reach,
                tail_r.T @ (wrist_in_last - tail_t))

    def ik(self, position, quaternion, user_seed=None, current=None, seed_mode: int = 0,
           link: str = "right_gripper", fallback_count: int = 20, budget_s: float | None = None) -> IKResult:
        """Solve for ``link`` at (``position``, ``quaternion`` xyzw) in ``base``.

        Seeds follow Baxter's IK service: the user seed (if given and the mode allows), then the
        current joint angles, then (SEED_AUTO only) deterministic fallback seeds; ``result_type`` names
        the seed that produced the valid solution, or RESULT_INVALID. Poses outside the reachable shell
        (:meth:`outside_reach`) are invalid at once. ``budget_s`` (CPU s of the calling thread, None =
        no limit) bounds the solve: when it runs out the answer is the first valid solution found so
        far, else invalid.
        """
        try:
            position = check_position(position)
            rotation = quat_to_matrix(check_quaternion(quaternion))
        except InputError as err:
            return IKResult(False, None, RESULT_INVALID, reason=str(err))
        outside = self.outside_reach(position, rotation, link)
        if outside is not None:
            return IKResult(False, None, RESULT_INVALID, reason=outside)
        attempts = []
        if user_seed is not None and seed_mode in (0, SEED_USER):
            attempts.append((SEED_USER, user_seed))
        if current is not None and seed_mode in (0, SEED_CURRENT):
            attempts.append((SEED_CURRENT, current))
        if seed_mode in (0, SEED_NS_MAP):
            attempts += [(SEED_NS_MAP, s) for s in self.fallback_seeds(fallback_count)]
        attempts = [(kind, np.asarray(seed, float).reshape(-1)) for kind, seed in attempts]
        attempts = [(kind, seed) for kind, seed in attempts
                    if seed.shape == (len(self.joints),) and np.isfinite(seed).all()]
        if not attempts:
            return IKResult(False, None, RESULT_INVALID, reason="no seed")
        # the user and current seeds first (usually one of them succeeds), then the fallback seeds
        stop_at = None if budget_s is None else time.thread_time() + budget_s
        best = None
        for batch in ([a for a in attempts if a[0] != SEED_NS_MAP], [a for a in attempts if a[0] == SEED_NS_MAP]):
            if batch:
                result = self._solve(position, rotation, batch, link, stop_at)
                if result.valid or "budget" in result.reason:
                    return result if "budget" not in result.reason else IKResult(
                        False, None, RESULT_INVALID, reason=f"no solution within the IK budget of "
                                                            f"{budget_s * 1000:.0f} ms CPU")
                if best is None or result.position_error_m < best.position_error_m:
                    best = result
        return best

    def _solve(self, position, rotation, attempts, link, stop_at, iterations: int = 150) -> IKResult:
        """Damped least squares from every seed of ``attempts`` at once (one batch), projected onto the
        joint limits at every step. Each seed follows the same path as it would alone; the answer is the
        first seed in ``attempts`` order that ends valid, as if they were tried in turn. ``stop_at``
        (time.thread_time(), None = never): stop there with the first valid solution, else invalid."""
        kinds = [kind for kind, _ in attempts]
        q = np.clip(np.array([seed for _, seed in attempts]), self.lower, self.upper)
        count = len(q)
        idx, qa = np.arange(count), q.copy()  # the seeds still iterating and their joints
        active, valid = np.ones(count, bool), np.zeros(count, bool)
        pos_err, rot_err = np.full(count, math.inf), np.full(count, math.inf)
        history = np.zeros((iterations, count))
        damping, eye = 0.05, np.eye(6)
        for it in range(iterations + 1):
            t, frames = self._batch_forward(qa, link)
            err = np.empty((len(qa), 6))
            err[:, :3] = position - t[:, :3, 3]
            err[:, 3:] = _rotation_errors(rotation, t[:, :3, :3])
            squares = err * err
            p_norm, r_norm = np.sqrt(squares[:, :3].sum(axis=1)), np.sqrt(squares[:, 3:].sum(axis=1))
            step = np.sqrt(p_norm * p_norm + r_norm * r_norm)
            finished = (p_norm < 1e-6) & (r_norm < 1e-6)
            if it == iterations:
                finished[:] = True
            else:
                history[it, idx] = step
                if it >= STUCK_AFTER:  # stuck (a joint limit or the edge of the workspace): give up on this seed
                    best = history[it - STUCK_WINDOW:it, idx].min(axis=0)
                    finished |= (step > (1.0 - STUCK_GAIN) * best) & (step > 1e-4)
            if finished.any():
                done = idx[finished]
                q[done], pos_err[done], rot_err[done] = qa[finished], p_norm[finished], r_norm[finished]
                valid[done] = ((p_norm[finished] <= self.position_tolerance_m)
                               & (r_norm[finished] <= self.orientation_tolerance_rad)
                               & self.within_limits(qa[finished]))
                active[done] = False
                first = next((k for k in range(count) if active[k] or valid[k]), None)
                if first is None or not active[first]:
                    break  # the first seed in order that can still succeed did (or none can)
                keep = ~finished
                idx, qa, err, step, t, frames = idx[keep], qa[keep], err[keep], step[keep], t[keep], frames[keep]
            err *= np.minimum(1.0, 0.2 / step)[:, None]  # keep each Cartesian correction small (linearisation)
            lam = damping * damping * (1.0 + 10.0 * np.minimum(step, 1.0))
            jac = self._batch_jacobian(t, frames, link)
            jt = jac.transpose(0, 2, 1)
            dq = (jt @ np.linalg.solve(jac @ jt + lam[:, None, None] * eye, err[..., None]))[..., 0]
            qa = np.clip(qa + dq, self.lower, self.upper)
            if stop_at is not None and time.thread_time() > stop_at:
                if valid.any():
                    break
                return IKResult(False, None, RESULT_INVALID, reason="budget")
        if valid.any():
            k = int(np.argmax(valid))
            return IKResult(True, q[k].copy(), kinds[k], float(pos_err[k]), float(rot_err[k]))
        k = int(np.argmin(pos_err))
        return IKResult(False, None, RESULT_INVALID, float(pos_err[k]), float(rot_err[k]),
                        reason=f"not reachable within joint limits (best error {pos_err[k] * 1000:.1f} mm, "
                               f"{math.degrees(rot_err[k]):.2f} deg)")

    def fallback_seeds(self, count: int = 12, rng_seed: int = 7) -> list[np.ndarray]:
        """Deterministic seeds spread over the joint space (the solver's 'null-space map' stand-in); the named
        right-arm poses are mirrored (s0, e0, w0, w2 negated) for a left-arm chain."""
        rng = np.random.default_rng(rng_seed)
        named = [np.array([0.0, -0.55, 0.0, 0.75, 0.0, 1.26, 0.0]),     # neutral
                 np.array([0.08, -1.0, 1.19, 1.94, -0.67, 1.03, 0.50]),  # untuck
                 np.array([0.3, -0.3, 0.0, 0.3, 0.0, 1.57, 0.0])]
        if self.joints[0].startswith("left_"):
            named = [q * np.array([-1.0, 1.0, -1.0, 1.0, -1.0, 1.0, -1.0]) for q in named]
        lo, hi = np.maximum(self.lower, -2.5), np.minimum(self.upper, 2.5)
        return named + [rng.uniform(lo, hi) for _ in range(max(0, count - len(named)))]


def _rotation_errors(goal: np.ndarray, rotations: np.ndarray) -> np.ndarray:
    """:func:`rotation_error` of ``goal`` against each of ``rotations`` (S, 3, 3) -> (S, 3)."""
    e = goal @ rotations.transpose(0, 2, 1)
    angle = np.arccos(np.minimum(np.maximum((e[:, 0, 0] + e[:, 1, 1] + e[:, 2, 2] - 1.0) / 2.0, -1.0), 1.0))
    out = np.empty((len(e), 3))
    out[:, 0], out[:, 1], out[:, 2] = e[:, 2, 1] - e[:, 1, 2], e[:, 0, 2] - e[:, 2, 0], e[:, 1, 0] - e[:, 0, 1]
    regular = (angle >= 1e-9) & (math.pi - angle >= 1e-6)
    if regular.all():
        out *= (angle / (2.0 * np.sin(angle)))[:, None]
    else:
        out *= np.where(regular, angle / (2.0 * np.sin(np.where(regular, angle, 1.0))), 0.0)[:, None]
    for k in np.flatnonzero(math.pi - angle < 1e-6):  # 180 degrees: rare, the scalar path handles it
        out[k] = rotation_error(goal, rotations[k])
    return out
