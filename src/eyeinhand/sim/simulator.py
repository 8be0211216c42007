"""The simulated Baxter, its eye-in-hand camera and the plant, in pybullet DIRECT mode (no GUI, no ROS).

Quick start (the ROS-free core API; ``eyeinhand.ros.baxter_sim`` wraps it in Baxter's ROS interface)::

    from eyeinhand.sim import Scene, Simulator
    sim = Simulator(Scene.load("config/scenes/default.yaml"))      # defaults: config/baxter_sim.yaml
    sim.set_joint_targets({"right_s0": 0.3})                        # POSITION mode, other joints keep theirs
    sim.step(0.5)                                                   # advance 0.5 s of sim time
    q = sim.joint_positions()                                       # (7,) rad, right_s0 ... right_w2
    T = sim.camera_pose()                                           # 4x4 base -> eih_camera_optical
    rgb, depth = sim.render()                                       # uint8 HxWx3, float32 HxW metres (z)
    rgb, depth = sim.render_from(T)                                 # any camera pose (4x4 or (p, q_xyzw))
    res = sim.ik(position, quaternion_xyzw)                         # IKResult(valid, q, result_type, ...)
    p, q_xyzw = sim.fk(q, "right_gripper")                          # pose of a link in base
    gt = sim.ground_truth()                                         # GroundTruth (fruit centre, visibility...)
    sim.notify_state("VisualServo")                                 # starts timed scene events
    sim.reset_scene(Scene.load("config/scenes/paper/loc01_low.yaml"))  # the next trial: new plant, arm at start
    sim.close()

:class:`Simulator` is the front of four parts, each in its own module: :mod:`~eyeinhand.sim.world` (the
pybullet bodies of Baxter and the plant), :mod:`~eyeinhand.sim.commands` (Baxter's joint command
semantics: modes, the command timeout, the speed ratio, over the velocity-limited, series-elastic joint
model of :mod:`~eyeinhand.sim.joints`), :mod:`~eyeinhand.sim.events` (timed pushes of the scene) and
:mod:`~eyeinhand.sim.rendering` (camera images, exposure and noise, segmentation). Kinematics (FK, IK,
Jacobians) come from :mod:`~eyeinhand.sim.kinematics`. Camera: pinhole intrinsics from config (paper:
640x480, fx = fy = 517, cx = 320, cy = 240), optical frame ``eih_camera_optical``.

Parameters (``SPEC``, defaults in ``config/baxter_sim.yaml``; pass overrides as ``params={...}``).
"""
from __future__ import annotations

import math
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from eyeinhand import config
from eyeinhand.camera.model import PinholeCamera
from eyeinhand.config import Param
from eyeinhand.errors import ConfigError, InputError
from eyeinhand.geometry import matrix_to_quat, pose_matrix
from eyeinhand.sim import commands
from eyeinhand.sim.commands import BaxterArm, Notice
from eyeinhand.sim.description import LEFT_ARM_JOINTS, RIGHT_ARM_JOINTS, URDF_PATH
from eyeinhand.sim.events import SceneEvents
from eyeinhand.sim.kinematics import IKResult, Kinematics
from eyeinhand.sim.rendering import Renderer, load_renderer
from eyeinhand.sim.scene import Scene
from eyeinhand.sim.world import World

SPEC = [
    Param("scene", str, "scene YAML path; empty = config/scenes/default.yaml"),
    Param("real_time_factor", float, "sim time per wall time; 0 = as fast as possible", 0.0, 100.0),
    Param("step_s", float, "simulation step, s", 0.0005, 0.05),
    Param("renderer", str, "camera renderer", choices=("auto", "egl", "tiny", "gl")),
    Param("clock_rate_hz", float, "/clock rate, Hz (sim time; at most one message per step)", 1.0, 1000.0),
    Param("joint_state_rate_hz", float, "joint_states and endpoint_state rate, Hz (sim time)", 1.0, 1000.0),
    Param("robot_state_rate_hz", float, "/robot/state rate, Hz", 0.5, 1000.0),
    Param("ground_truth_rate_hz", float, "/sim/ground_truth rate, Hz", 0.1, 100.0),
    Param("ground_truth_mask_step", int, "ground-truth masks sample every k-th camera pixel across and down, px",
          1, 16),
    *commands.SPEC,
    Param("initial_right_positions", list, "right arm start angles, rad (7 values)"),
    Param("left_positions", list, "left arm angles, rad (7 values)"),
    Param("ik_position_tolerance_m", float, "IK position tolerance, m", 1e-6, 0.01),
    Param("ik_orientation_tolerance_rad", float, "IK orientation tolerance, rad", 1e-6, 0.2),
    Param("ik_fallback_seeds", int, "extra seeds tried by SEED_AUTO", 0, 200),
    Param("ik_budget_s", float, "IK service: CPU time allowed per pose, s (then RESULT_INVALID)", 0.001, 10.0),
    Param("ik_max_poses", int, "IK service: poses solved per request; later poses are RESULT_INVALID", 1, 10000),
    Param("camera_rate_hz", float, "hand camera frame rate, Hz (sim time)", 0.1, 120.0),
    Param("camera_width", int, "image width, px", 16, 4096),
    Param("camera_height", int, "image height, px", 16, 4096),
    Param("camera_fx", float, "focal length x, px", 1.0, 1e5),
    Param("camera_fy", float, "focal length y, px", 1.0, 1e5),
    Param("camera_cx", float, "principal point x, px", 0.0, 4096.0),
    Param("camera_cy", float, "principal point y, px", 0.0, 4096.0),
    Param("camera_near_m", float, "near clipping plane, m", 0.001, 1.0),
    Param("camera_far_m", float, "far clipping plane, m", 0.5, 1000.0),
    Param("camera_noise_std", float, "additive Gaussian noise, fraction of full scale", 0.0, 0.5),
    Param("camera_exposure_ms", float, "exposure time, ms", 0.1, 1000.0),
    Param("camera_reference_exposure_ms", float, "exposure at which brightness is as rendered, ms", 0.1, 1000.0),
    Param("camera_noise_seed", int, "seed of the camera noise generator", 0),
    Param("harvest_max_lateral_m", float, "harvest: the fruit centre lies at most this far from the optical axis, m",
          0.0, 0.2),
    Param("harvest_max_distance_m", float, "harvest: the camera is at most this far from the fruit surface, m",
          0.0, 0.5),
]
def load_params(overrides: dict | None = None) -> dict:
    """config/baxter_sim.yaml merged with ``overrides`` and checked against SPEC."""
    names = {p.name for p in SPEC}
    defaults = {k: v for k, v in config.defaults("baxter_sim").items() if k in names}  # node-only keys live there too
    values = {**defaults, **(overrides or {})}
    out = config.check(SPEC, values, where="baxter_sim")
    for key in ("sea_stiffness", "sea_damping", "initial_right_positions", "left_positions"):
        v = out[key]
        if len(v) != 7 or not all(isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)
                                  for x in v):
            raise ConfigError(f"baxter_sim: parameter '{key}' must be 7 finite numbers, got {v!r}")
        out[key] = [float(x) for x in v]
    if out["camera_near_m"] >= out["camera_far_m"]:
        raise ConfigError("baxter_sim: camera_near_m must be smaller than camera_far_m")
    return out


@dataclass(frozen=True)
class HarvestResult:
    """What one harvest action did: the fruit nearest the optical axis in front of the camera (or None)."""

    time_s: float
    fruit: int | None             # scene index of that fruit
    kind: str                     # its kind (red, green), '' without one
    lateral_m: float              # its centre's distance from the optical axis, m (nan without one)
    distance_m: float             # camera origin to its surface, m (nan without one)
    detached: bool                # it was within reach (harvest_max_lateral_m, harvest_max_distance_m) and came off

    @property
    def message(self) -> str:
        if self.fruit is None:
            return "no fruit in front of the camera"
        where = f"fruit {self.fruit} ({self.kind}) {self.lateral_m * 1000:.1f} mm off the axis, " \
                f"{self.distance_m * 1000:.1f} mm from the camera"
        return ("harvested " if self.detached else "not harvested: ") + where


@dataclass
class GroundTruth:
    """What the evaluation may know and the control nodes may not."""

    time_s: float
    fruit_centre: np.ndarray        # target fruit centre in base, m
    fruit_radius_m: float           # half the fruit diameter
    visible_fraction: float         # visible fruit pixels / pixels it would cover unoccluded, [0, 1] (mask_camera)
    in_view: bool                   # any part of the fruit projects into the image (ignoring occlusion)
    stem_contact: bool              # the robot touches a hard obstacle (the pole or a fruit peduncle)
    camera_pose: np.ndarray         # 4x4 base -> eih_camera_optical
    fruit_distance_m: float         # camera origin to fruit centre


def mask_camera(camera: PinholeCamera, step: int) -> PinholeCamera:
    """The camera that sees the rays of every ``step``-th pixel of ``camera`` across and down, starting at pixel
    ``step // 2``: its pixel (u, v) is ``camera``'s (step u + step // 2, step v + step // 2)."""
    if step == 1:
        return camera
    offset = step // 2
    return PinholeCamera(len(range(offset, camera.width, step)), len(range(offset, camera.height, step)),
                         camera.fx / step, camera.fy / step, (camera.cx - offset) / step, (camera.cy - offset) / step,
                         name=camera.name)


def _load_pybullet():
    import pybullet

    from eyeinhand.sim.render_gl import SceneClient  # a pybullet client that notes colours and textures

    return pybullet, SceneClient


class Simulator:
    """Baxter + hand camera + sweet-pepper plant. Single-threaded: call it from one thread only."""

    def __init__(self, scene: Scene | None = None, params: dict | None = None, urdf: str | Path = URDF_PATH):
        self.params = load_params(params)
        self.scene = scene if scene is not None else Scene.load(self.params["scene"] or None)
        self._urdf = urdf
        self.kin = Kinematics.from_urdf(urdf, position_tolerance_m=self.params["ik_position_tolerance_m"],
                                        orientation_tolerance_rad=self.params["ik_orientation_tolerance_rad"])
        self._tmp = tempfile.TemporaryDirectory(prefix="eyeinhand-sim-")
        self.time_s = 0.0
        self.camera = PinholeCamera(self.params["camera_width"], self.params["camera_height"],
                                    self.params["camera_fx"], self.params["camera_fy"], self.params["camera_cx"],
                                    self.params["camera_cy"], name="eih_camera_optical")
        self.mask_step = self.params["ground_truth_mask_step"]
        self.mask_camera = mask_camera(self.camera, self.mask_step)
        # the left arm is parked (never commanded): its gripper pose is computed once
        self.left_endpoint = Kinematics.from_urdf(urdf, joints=LEFT_ARM_JOINTS).fk(self.params["left_positions"],
                                                                                   "left_gripper")
        self._p = None
        self.arm = None
        self._start_scene()

    def _start_scene(self) -> None:
        """Build the scene's world in a new pybullet client (with its renderer) and put everything at a trial's
        start: the right arm at its start posture at rest (enabled as before, or as ``start_enabled`` says at
        first), the scene's events counted from now, its camera noise and exposure."""
        pb, scene_client = _load_pybullet()
        self._p = scene_client(pb.DIRECT)
        self.renderer_name, flag = load_renderer(pb, self._p, self.params["renderer"])  # before any body
        self.world = World(pb, self._p, self.scene, self._urdf, self.params["left_positions"], Path(self._tmp.name))
        self.renderer = Renderer(pb, self._p, self.renderer_name, flag, self.world, self.params["camera_near_m"],
                                 self.params["camera_far_m"], self.params["camera_reference_exposure_ms"],
                                 self.params["camera_noise_seed"])
        enabled = self.arm.enabled if self.arm is not None else None
        self.arm = BaxterArm(RIGHT_ARM_JOINTS, self.params["initial_right_positions"], self.kin.lower, self.kin.upper,
                             self.kin.velocity_limits, self.params)
        if enabled is not None:
            self.arm.set_enabled(enabled)
        self.events = SceneEvents(self.scene.events, start_s=self.time_s)
        self.noise_std = self.scene.camera.noise_std if self.scene.camera.noise_std is not None \
            else self.params["camera_noise_std"]
        self.exposure_ms = self.scene.camera.exposure_ms if self.scene.camera.exposure_ms is not None \
            else self.params["camera_exposure_ms"]
        self._last_seg = None   # (sim time, segmentation, pose) of the last render that kept its mask
        self._fk_cache: dict[str, tuple] = {}
        self._sync_robot()

    def reset_scene(self, scene: Scene) -> None:
        """The next trial without a new simulator: a new pybullet world of ``scene`` (pybullet's EGL renderer keeps
        removed bodies in its images, so the client goes whole), the right arm back at its start posture with zero
        velocity and no command (Baxter's commands start over: mode, timeout and speed ratio from the parameters;
        enabled stays as it was), the scene's events, camera noise and exposure, the renderer's lighting and noise
        generator as a new simulator has them. Sim time, the kinematics and the parameters stay."""
        self._close_world()
        self.scene = scene
        self._start_scene()

    # --- joints -----------------------------------------------------------------------------------
    @property
    def joints(self):
        """The right arm's :class:`~eyeinhand.sim.joints.JointDynamics` (motor and link angles)."""
        return self.arm.joints

    @property
    def enabled(self) -> bool:
        return self.arm.enabled

    @property
    def speed_ratio(self) -> float:
        return self.arm.speed_ratio

    @property
    def command_timeout_s(self) -> float:
        return self.arm.command_timeout_s

    def _sync_robot(self) -> None:
        self.world.set_arm(self.joints.q, self.joints.q_dot)

    def joint_positions(self) -> np.ndarray:
        """Right-arm link angles (7,), rad, in RIGHT_ARM_JOINTS order."""
        return self.joints.q.copy()

    def joint_velocities(self) -> np.ndarray:
        return self.joints.q_dot.copy()

    def joint_state(self) -> tuple[list[str], list[float], list[float], list[float]]:
        """(names, positions, velocities, efforts) of every movable joint, alphabetical like the real robot's
        /robot/joint_states (which also lists the fixed head_nod and torso_t0; left out here because
        robot_state_publisher warns about them). Efforts are not modelled (zeros)."""
        values = {"head_pan": 0.0}
        values.update(zip(LEFT_ARM_JOINTS, self.params["left_positions"]))
        values.update(zip(RIGHT_ARM_JOINTS, self.joints.q))
        velocities = dict(zip(RIGHT_ARM_JOINTS, self.joints.q_dot))
        names = sorted(values)
        return (names, [float(values[n]) for n in names], [float(velocities.get(n, 0.0)) for n in names],
                [0.0] * len(names))

    def set_enabled(self, enabled: bool) -> None:
        """Enable or disable the arm; disabling holds the joint angles of now."""
        self.arm.set_enabled(enabled)

    def set_speed_ratio(self, ratio: float) -> list[Notice]:
        """Speed ratio of the next position commands (see :meth:`BaxterArm.set_speed_ratio`)."""
        return self.arm.set_speed_ratio(ratio)

    def set_command_timeout(self, seconds: float) -> None:
        """Joint command timeout, s (see :meth:`BaxterArm.set_command_timeout`)."""
        self.arm.set_command_timeout(seconds)

    def command(self, mode: str, names, values) -> list[Notice]:
        """Apply one joint command (Baxter's JointCommand): ``mode`` 'position' or 'velocity'.

        Returns a Notice per value clamped; raises :class:`~eyeinhand.sim.commands.Rejected` (an
        InputError), and changes nothing, for a command that cannot be used (see
        :meth:`BaxterArm.command`)."""
        return self.arm.command(mode, names, values, self.time_s)

    def set_joint_targets(self, targets, mode: str = "position") -> list[Notice]:
        """Convenience for :meth:`command`: ``targets`` is a {name: value} dict or 7 values in order."""
        if isinstance(targets, dict):
            return self.command(mode, targets.keys(), targets.values())
        return self.command(mode, RIGHT_ARM_JOINTS, list(np.asarray(targets, float).reshape(-1)))

    def reset_joints(self, q) -> None:
        """Teleport the right arm to ``q`` (7,) at rest (for tests and set-up, not for control)."""
        self.arm.reset(q)
        self._sync_robot()

    # --- time -------------------------------------------------------------------------------------
    def step(self, dt: float) -> None:
        """Advance the simulation by ``dt`` seconds of sim time (joint dynamics, command timeout, events)."""
        if not dt > 0 or not math.isfinite(dt):
            raise InputError(f"step dt must be > 0 s, got {dt}")
        self.arm.step(dt, self.time_s)
        self.time_s += dt
        self._sync_robot()
        for index, delta in self.events.step(self.time_s, lambda: self.camera_pose()[:3, 3], self.fruit_position):
            self.world.move_fruit(index, delta)

    def notify_state(self, name: str) -> None:
        """Tell the scene that the application entered state ``name`` (starts events waiting for it)."""
        self.events.notify_state(name, self.time_s)

    def push_fruit(self, index: int, offset_m) -> None:
        """Move fruit ``index`` (and its peduncle) by ``offset_m`` (3,) in base at once."""
        if not 0 <= index < len(self.world.fruit_bodies):
            raise InputError(f"no fruit {index}")
        self.world.move_fruit(index, offset_m)

    def harvest(self) -> HarvestResult:
        """The harvest action (the gripper cuts the fruit it is centred on): the fruit still on the plant whose
        centre lies nearest the optical axis in front of the camera comes off (:meth:`World.detach_fruit`)
        when it lies within ``harvest_max_lateral_m`` of the axis and its surface within
        ``harvest_max_distance_m`` of the camera."""
        pose = self.camera_pose()
        best = None
        for index, fruit in enumerate(self.scene.fruits):
            if index in self.world.detached:
                continue
            local = pose[:3, :3].T @ (self.fruit_position(index) - pose[:3, 3])
            if local[2] <= 0.0:
                continue
            lateral = float(math.hypot(local[0], local[1]))
            if best is None or lateral < best[1]:
                best = (index, lateral, float(np.linalg.norm(local)) - 0.5 * fruit.diameter_m)
        if best is None:
            return HarvestResult(self.time_s, None, "", float("nan"), float("nan"), False)
        index, lateral, distance = best
        ok = lateral <= self.params["harvest_max_lateral_m"] and distance <= self.params["harvest_max_distance_m"]
        if ok:
            self.world.detach_fruit(index)
        return HarvestResult(self.time_s, index, self.scene.fruits[index].kind, lateral, distance, ok)

    def fruit_position(self, index: int | None = None) -> np.ndarray:
        return self.world.fruit_position(self.scene.target_index if index is None else index)

    # --- kinematics -------------------------------------------------------------------------------
    def _current(self, link: str) -> tuple[np.ndarray, np.ndarray]:
        """(4x4 pose, Jacobian) of ``link`` at the current joint angles, cached until the arm moves."""
        hit = self._fk_cache.get(link)
        if hit is not None and np.array_equal(hit[0], self.joints.q):
            return hit[1], hit[2]
        t, jac = self.kin.transform_and_jacobian(self.joints.q, link)
        self._fk_cache[link] = (self.joints.q.copy(), t, jac)
        return t, jac

    def fk(self, q=None, link: str = "right_gripper") -> tuple[np.ndarray, np.ndarray]:
        """(position, quaternion xyzw) of ``link`` in base for right-arm angles ``q`` (default: current)."""
        if q is None:
            t = self._current(link)[0]
            return t[:3, 3].copy(), matrix_to_quat(t[:3, :3])
        return self.kin.fk(q, link)

    def link_pose(self, link: str, q=None) -> np.ndarray:
        return self._current(link)[0].copy() if q is None else self.kin.transform(q, link)

    def endpoint_pose(self) -> tuple[np.ndarray, np.ndarray]:
        return self.fk(None, "right_gripper")

    def endpoint_twist(self) -> np.ndarray:
        """(vx, vy, vz, wx, wy, wz) of right_gripper in base."""
        return self._current("right_gripper")[1] @ self.joints.q_dot

    def camera_pose(self, q=None) -> np.ndarray:
        """4x4 pose of eih_camera_optical in base."""
        return self.link_pose("eih_camera_optical", q)

    def ik(self, position, quaternion=None, seed=None, seed_mode: int = 0, link: str = "right_gripper") -> IKResult:
        """Baxter-style IK for ``link`` (see Kinematics.ik); the current joint angles are the SEED_CURRENT seed.

        ``position`` (3,) with ``quaternion`` xyzw (4,), or a 4x4 pose in base as ``position`` alone."""
        if quaternion is None:
            pose = np.asarray(position, float)
            if pose.shape != (4, 4) or not np.isfinite(pose).all():
                raise InputError("ik: give position and quaternion, or one finite 4x4 pose")
            position, quaternion = pose[:3, 3], matrix_to_quat(pose[:3, :3])
        return self.kin.ik(position, quaternion, user_seed=seed, current=self.joints.q.copy(), seed_mode=seed_mode,
                           link=link, fallback_count=self.params["ik_fallback_seeds"])

    # --- camera -----------------------------------------------------------------------------------
    def _as_pose(self, pose) -> np.ndarray:
        if isinstance(pose, tuple) and len(pose) == 2:
            return pose_matrix(*pose)
        pose = np.asarray(pose, float)
        if pose.shape != (4, 4) or not np.isfinite(pose).all():
            raise InputError("camera pose must be a finite 4x4 matrix or (position, quaternion xyzw)")
        return pose

    def render_from(self, pose, effects: bool = True, segmentation: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """Render the hand camera's view from an arbitrary optical-frame pose in base.

        ``pose``: 4x4 base -> optical (z forward, x right, y down) or (position, quaternion xyzw).
        Returns (rgb uint8 HxWx3, depth float32 HxW in metres along the optical z axis, inf = nothing).
        ``effects`` applies exposure gain and sensor noise (as the live camera does). ``segmentation``
        keeps the object mask for :meth:`ground_truth` at this pose (costs an extra pass with EGL)."""
        pose = self._as_pose(pose)
        rgb, depth, seg = self.renderer.render(pose, self.camera, segmentation=segmentation)
        if seg is not None:
            self._last_seg = (self.time_s, seg, pose)
        return (self.renderer.effects(rgb, self.exposure_ms, self.noise_std, self.scene.camera.colour_gains)
                if effects else rgb), depth

    def render(self, effects: bool = True, segmentation: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """The hand camera's current image: (rgb uint8 HxWx3, depth float32 HxW metres)."""
        return self.render_from(self.camera_pose(), effects, segmentation)

    # --- ground truth -----------------------------------------------------------------------------
    def visible_fraction(self, pose=None, index: int | None = None) -> tuple[float, bool]:
        """(visible fraction of fruit ``index`` from camera ``pose`` (default: current), in view), counted on
        the rays of :attr:`mask_camera` (every ``ground_truth_mask_step``-th pixel of the camera)."""
        index = self.scene.target_index if index is None else index
        pose = self.camera_pose() if pose is None else self._as_pose(pose)
        last = self._last_seg
        if last is not None and last[0] == self.time_s and np.allclose(last[2], pose, atol=1e-9):
            offset = self.mask_step // 2
            seg = last[1][offset::self.mask_step, offset::self.mask_step]
        else:
            _, _, seg = self.renderer.render(pose, self.mask_camera)
        return self.renderer.visible_fraction(pose, self.mask_camera, index, seg)

    def stem_contact(self) -> bool:
        """True when any robot link touches the pole or a fruit peduncle (hard obstacles)."""
        return self.world.stem_contact()

    def ground_truth(self) -> GroundTruth:
        pose = self.camera_pose()
        fraction, in_view = self.visible_fraction(pose)
        centre = self.fruit_position()
        fruit = self.scene.fruits[self.scene.target_index]
        return GroundTruth(self.time_s, centre, 0.5 * fruit.diameter_m, fraction, in_view, self.stem_contact(),
                           pose, float(np.linalg.norm(centre - pose[:3, 3])))

    def _close_world(self) -> None:
        self.renderer.close()
        try:
            self._p.disconnect()
        except Exception:  # noqa: BLE001 - already disconnected
            pass

    def close(self) -> None:
        self._close_world()
        self._tmp.cleanup()
