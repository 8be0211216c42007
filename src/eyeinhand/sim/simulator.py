"""The simulated Baxter, its eye-in-hand camera and the crop, in pybullet DIRECT mode (no GUI, no ROS).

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
    sim.close()

Joint dynamics: :mod:`eyeinhand.sim.joints` (velocity limits x speed ratio, optional series-elastic
spring/damper). Commands older than ``command_timeout_s`` make the arm hold where it is, like Baxter.
Camera: pinhole intrinsics from config (paper: 640x480, fx = fy = 517, cx = 320, cy = 240), optical
frame ``eih_camera_optical`` (z forward, x right, y down); ``depth`` is the z coordinate in that frame
(``inf`` where nothing was hit). Renderer: pybullet's EGL plugin when it loads (loaded before any body,
as it must be), else ER_TINY_RENDERER.

Parameters (``SPEC``, defaults in ``config/baxter_sim.yaml``; pass overrides as ``params={...}``).
"""
from __future__ import annotations

import math
import pkgutil
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from eyeinhand import config
from eyeinhand.camera.model import PinholeCamera
from eyeinhand.config import Param
from eyeinhand.errors import ConfigError, InputError
from eyeinhand.sim import crop
from eyeinhand.sim.description import LEFT_ARM_JOINTS, RIGHT_ARM_JOINTS, URDF_PATH
from eyeinhand.sim.joints import JointDynamics
from eyeinhand.sim.kinematics import IKResult, Kinematics, matrix_to_quat, quat_to_matrix
from eyeinhand.sim.scene import Scene

SPEC = [
    Param("scene", str, "scene YAML path; empty = config/scenes/default.yaml"),
    Param("real_time_factor", float, "sim time per wall time; 0 = as fast as possible", 0.0, 100.0),
    Param("step_s", float, "simulation step, s", 0.0005, 0.05),
    Param("renderer", str, "camera renderer", choices=("auto", "egl", "tiny")),
    Param("clock_rate_hz", float, "/clock rate, Hz (sim time; at most one message per step)", 1.0, 1000.0),
    Param("joint_state_rate_hz", float, "joint_states and endpoint_state rate, Hz (sim time)", 1.0, 1000.0),
    Param("robot_state_rate_hz", float, "/robot/state rate, Hz", 0.5, 1000.0),
    Param("ground_truth_rate_hz", float, "/sim/ground_truth rate, Hz", 0.1, 100.0),
    Param("start_enabled", bool, "robot enabled at start (the real robot boots disabled)"),
    Param("command_timeout_s", float, "joint_command timeout before holding, s", 0.01, 10.0),
    Param("speed_ratio", float, "POSITION mode speed, fraction of the velocity limits", 0.0, 1.0),
    Param("position_gain", float, "motor position servo gain, 1/s", 0.1, 1000.0),
    Param("series_elastic", bool, "spring/damper between motor and link"),
    Param("sea_stiffness", list, "per-joint spring, 1/s^2 (7 values)"),
    Param("sea_damping", list, "per-joint damper, 1/s (7 values)"),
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
]

WOOD = (0.55, 0.40, 0.26)
PEDUNCLE_GREEN = (0.20, 0.38, 0.10)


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


@dataclass
class GroundTruth:
    """What the evaluation may know and the control nodes may not."""

    time_s: float
    fruit_centre: np.ndarray        # target fruit centre in base, m
    fruit_radius_m: float           # half the fruit diameter
    visible_fraction: float         # visible fruit pixels / pixels the fruit would cover unoccluded, [0, 1]
    in_view: bool                   # any part of the fruit projects into the image (ignoring occlusion)
    stem_contact: bool              # the robot touches a hard obstacle (the pole or a fruit peduncle)
    camera_pose: np.ndarray         # 4x4 base -> eih_camera_optical
    fruit_distance_m: float         # camera origin to fruit centre


def pose_matrix(position, quaternion) -> np.ndarray:
    t = np.eye(4)
    t[:3, :3] = quat_to_matrix(quaternion)
    t[:3, 3] = position
    return t


def _load_pybullet():
    import pybullet
    from pybullet_utils import bullet_client

    return pybullet, bullet_client


class Simulator:
    """Baxter + hand camera + sweet-pepper crop. Single-threaded: call it from one thread only."""

    def __init__(self, scene: Scene | None = None, params: dict | None = None, urdf: str | Path = URDF_PATH):
        self.params = load_params(params)
        self.scene = scene if scene is not None else Scene.load(self.params["scene"] or None)
        pb, bullet_client = _load_pybullet()
        self._pb = pb
        self._p = bullet_client.BulletClient(connection_mode=pb.DIRECT)
        self.renderer_name = self._setup_renderer(self.params["renderer"])
        p = self._p
        p.setGravity(0, 0, 0)
        self.kin = Kinematics.from_urdf(urdf, position_tolerance_m=self.params["ik_position_tolerance_m"],
                                        orientation_tolerance_rad=self.params["ik_orientation_tolerance_rad"])
        self.robot = p.loadURDF(str(urdf), useFixedBase=True, flags=pb.URDF_USE_MATERIAL_COLORS_FROM_MTL)
        self._joint_index, self._link_index = {}, {}
        for i in range(p.getNumJoints(self.robot)):
            info = p.getJointInfo(self.robot, i)
            self._joint_index[info[1].decode()] = i
            self._link_index[info[12].decode()] = i
        for name, value in zip(LEFT_ARM_JOINTS, self.params["left_positions"]):
            p.resetJointState(self.robot, self._joint_index[name], value)
        self.joints = JointDynamics(self.params["initial_right_positions"], self.kin.lower, self.kin.upper,
                                    self.kin.velocity_limits, self.params["position_gain"],
                                    self.params["series_elastic"], self.params["sea_stiffness"],
                                    self.params["sea_damping"])
        self.joints.speed_ratio = self.params["speed_ratio"]
        self.speed_ratio = self.params["speed_ratio"]
        self.time_s = 0.0
        self.enabled = self.params["start_enabled"]
        self.last_command_time_s = -math.inf
        self.holding = True
        self._state_entered: dict[str, float] = {}
        self._event_near: dict[int, float] = {}  # event -> sim time the camera first came within its within_m
        self._event_applied: dict[int, np.ndarray] = {}  # event -> offset applied so far
        self._event_done: set[int] = set()
        self._fruit_offsets = [np.zeros(3) for _ in self.scene.fruits]
        self._rng = np.random.default_rng(self.params["camera_noise_seed"])
        self._tmp = tempfile.TemporaryDirectory(prefix="eyeinhand-sim-")
        self.camera = PinholeCamera(self.params["camera_width"], self.params["camera_height"],
                                    self.params["camera_fx"], self.params["camera_fy"], self.params["camera_cx"],
                                    self.params["camera_cy"], name="eih_camera_optical")
        self.noise_std = self.scene.camera.noise_std if self.scene.camera.noise_std is not None \
            else self.params["camera_noise_std"]
        self.exposure_ms = self.scene.camera.exposure_ms if self.scene.camera.exposure_ms is not None \
            else self.params["camera_exposure_ms"]
        self._light = self._lighting()
        self._build_world()
        self._fruit_client = None
        self._last_seg = None
        self._sync_robot()

    # --- set-up -----------------------------------------------------------------------------------
    def _setup_renderer(self, wanted: str) -> str:
        pb, p = self._pb, self._p
        self._renderer_flag = pb.ER_TINY_RENDERER
        if wanted in ("auto", "egl"):
            loader = pkgutil.get_loader("eglRenderer")
            plugin = p.loadPlugin(loader.get_filename(), "_eglRendererPlugin") if loader is not None else -1
            if plugin >= 0:
                self._renderer_flag = pb.ER_BULLET_HARDWARE_OPENGL
                return "egl"
            if wanted == "egl":
                raise ConfigError("baxter_sim: renderer 'egl' requested but pybullet's eglRenderer plugin did not "
                                  "load (use renderer: auto or tiny)")
        return "tiny"

    def _lighting(self) -> dict:
        lg = self.scene.lighting
        rng = np.random.default_rng(self.scene.seed + 1000)
        j = lg.jitter
        direction = np.asarray(lg.direction, float) / np.linalg.norm(lg.direction)
        direction = direction + rng.normal(0, j, 3) if j else direction
        scale = (1.0 + rng.uniform(-j, j)) if j else 1.0
        return {"lightDirection": [float(v) for v in direction / np.linalg.norm(direction)],
                "lightColor": [float(v) for v in lg.colour],
                "lightAmbientCoeff": lg.ambient * scale, "lightDiffuseCoeff": lg.diffuse * scale,
                "lightSpecularCoeff": lg.specular, "shadow": int(lg.shadows)}

    def _texture(self, name: str, base_rgb, contrast: float, blob_px: int, seed: int, detail: float = 0.3,
                 detail_px: int = 1, veins: float = 0.0) -> int:
        """A seeded noise texture (so SLAM finds gradients on large surfaces); returns a pybullet texture id.

        Brightness = base * (1 + contrast * (blobs + detail * fine noise)): blobs of ``blob_px`` texels
        and a finer octave of ``detail_px`` texels (1 = per-texel noise). ``veins`` > 0 adds a leaf's
        lighter midrib along the texture's v axis with side veins, relative brightness ``veins``.
        Brightness only (all channels scaled alike), so hue (CIELab a) is kept."""
        import cv2

        rng = np.random.default_rng(seed)
        small = rng.uniform(-1, 1, (256 // blob_px + 1, 256 // blob_px + 1, 1))
        field = cv2.resize(small, (256, 256), interpolation=cv2.INTER_CUBIC)[..., None]
        if detail_px <= 1:
            fine = rng.uniform(-1, 1, (256, 256, 1)) * detail
        else:
            coarse = rng.uniform(-1, 1, (256 // detail_px + 1, 256 // detail_px + 1))
            fine = cv2.resize(coarse, (256, 256), interpolation=cv2.INTER_LINEAR)[..., None] * detail
        img = np.asarray(base_rgb)[None, None, :] * (1 + contrast * (field + fine))
        if veins > 0:
            u = np.linspace(-1, 1, 256)[None, :]
            v = np.linspace(0, 1, 256)[:, None]
            midrib = np.exp(-(u / 0.03) ** 2)
            side = np.exp(-(((v - 0.35 * np.abs(u)) * 10.0) % 1.0 - 0.5) ** 2 / 0.004) * (np.abs(u) > 0.03)
            img = img * (1 + veins * np.maximum(midrib, 0.6 * side))[..., None]
        img = np.clip(img, 0, 1)
        path = Path(self._tmp.name) / f"{name}.png"
        cv2.imwrite(str(path), (img[..., ::-1] * 255).astype(np.uint8))
        return self._p.loadTexture(str(path))

    def _segment(self, a, b, radius, rgba, collide: bool) -> int:
        """A cylinder body from point a to point b."""
        p = self._p
        a, b = np.asarray(a, float), np.asarray(b, float)
        axis = b - a
        length = float(np.linalg.norm(axis))
        if length < 1e-6:
            return -1
        z = axis / length
        rot = crop._frame(z)  # x = z-direction; permute so the cylinder's z is along the segment
        rot = np.stack([rot[:, 1], rot[:, 2], rot[:, 0]], axis=1)
        vis = p.createVisualShape(self._pb.GEOM_CYLINDER, radius=radius, length=length, rgbaColor=list(rgba))
        col = p.createCollisionShape(self._pb.GEOM_CYLINDER, radius=radius, height=length) if collide else -1
        return p.createMultiBody(0, col, vis, list((a + b) / 2), list(matrix_to_quat(rot)))

    def _obj_file(self, mesh: crop.Mesh) -> str:
        """Write ``mesh`` as a Wavefront OBJ (EGL's shape converter loads files, not in-memory vertices)."""
        self._obj_count = getattr(self, "_obj_count", 0) + 1
        path = Path(self._tmp.name) / f"mesh{self._obj_count}.obj"
        lines = [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in mesh.vertices]
        lines += [f"vt {u:.5f} {v:.5f}" for u, v in mesh.uvs]
        lines += [f"vn {x:.5f} {y:.5f} {z:.5f}" for x, y, z in mesh.normals]
        lines += [f"f {a}/{a}/{a} {b}/{b}/{b} {c}/{c}/{c}" for a, b, c in mesh.indices + 1]
        path.write_text("\n".join(lines) + "\n")
        return str(path)

    def _mesh_body(self, mesh: crop.Mesh, rgba, position=(0, 0, 0), texture: int | None = None,
                   collision_radius: float | None = None, client=None) -> int:
        p = client or self._p
        vis = p.createVisualShape(self._pb.GEOM_MESH, fileName=self._obj_file(mesh), rgbaColor=list(rgba),
                                  specularColor=[0.2, 0.2, 0.2])
        col = p.createCollisionShape(self._pb.GEOM_SPHERE, radius=collision_radius) \
            if collision_radius is not None else -1
        body = p.createMultiBody(0, col, vis, list(position))
        p.changeVisualShape(body, -1, rgbaColor=list(rgba))  # OBJ without a material: set the colour here
        if texture is not None:
            p.changeVisualShape(body, -1, textureUniqueId=texture)
        return body

    def _build_world(self) -> None:
        p, pb, s = self._p, self._pb, self.scene
        plant = s.plant
        seed = s.seed
        # floor and (optionally) a backdrop behind the plant, with seeded textures
        floor_vis = p.createVisualShape(pb.GEOM_BOX, halfExtents=[3, 3, 0.01], rgbaColor=[0.45, 0.43, 0.40, 1])
        floor = p.createMultiBody(0, -1, floor_vis, [0, 0, s.floor_z_m - 0.01])
        p.changeVisualShape(floor, -1, textureUniqueId=self._texture("floor", (0.45, 0.43, 0.40), 0.35, 16, seed))
        self.obstacles = []
        foot = np.asarray(plant.position)
        if s.backdrop:
            away = foot[:2] / max(np.linalg.norm(foot[:2]), 1e-6)
            centre = np.array([*(foot[:2] + away * 0.9), s.floor_z_m + 1.2])
            yaw = math.atan2(away[1], away[0])
            vis = p.createVisualShape(pb.GEOM_BOX, halfExtents=[0.01, 1.6, 1.2], rgbaColor=[0.75, 0.76, 0.78, 1])
            back = p.createMultiBody(0, -1, vis, centre.tolist(), p.getQuaternionFromEuler([0, 0, yaw]))
            # a greenhouse wall is not blank: broad blotches plus 2-texel (2.5 cm) structure, which the
            # hand camera resolves at the backdrop's 1.1-1.9 m, so semi-dense SLAM finds depth on it
            p.changeVisualShape(back, -1, textureUniqueId=self._texture("backdrop", (0.72, 0.74, 0.78), 0.25, 8,
                                                                        seed + 1, detail=1.2, detail_px=2))
        # the pole: a thin wooden stem from the floor up (hard obstacle)
        top = foot + np.array([0, 0, plant.stem_height_m])
        bottom = np.array([foot[0], foot[1], min(foot[2], s.floor_z_m)])
        self.stem = self._segment(bottom, top, plant.stem_radius_m, (*plant.stem_colour, 1), collide=True)
        self.obstacles.append(self.stem)
        # leaves: mottling the camera resolves (16-texel blobs, 6-texel detail on a ~0.2 m blade) and veins
        leaf_tex = self._texture("leaf", (1.0, 1.0, 1.0), 0.2, 16, seed + 2, detail=0.6, detail_px=6, veins=0.35)
        self.leaf_bodies = []
        for leaf in s.leaves:
            mesh, start, base = crop.leaf_blade(plant, leaf)
            self.leaf_bodies.append(self._mesh_body(mesh, (*leaf.colour, 1), texture=leaf_tex))
            self._segment(start, base, 0.0015, (0.30, 0.36, 0.22, 1), collide=False)
        for occ in s.occluders:
            mesh, start, base = crop.occluder_blade(plant, s.fruits[occ.fruit], occ)
            self.leaf_bodies.append(self._mesh_body(mesh, (*occ.colour, 1), texture=leaf_tex))
            self._segment(start, base, 0.0015, (0.30, 0.36, 0.22, 1), collide=False)
        self.fruit_bodies, self.peduncle_bodies, self._fruit_meshes = [], [], []
        for fruit in s.fruits:
            mesh = crop.pepper(fruit)
            self._fruit_meshes.append(mesh)
            self.fruit_bodies.append(self._mesh_body(mesh, (*fruit.colour, 1), fruit.position,
                                                     collision_radius=0.5 * fruit.diameter_m))
            ped = -1
            if fruit.peduncle:
                start = crop.pepper_top(fruit)
                ped = self._segment(start, crop.stem_point_towards(plant, start), 0.006, (*PEDUNCLE_GREEN, 1),
                                    collide=True)
                self.obstacles.append(ped)
            self.peduncle_bodies.append(ped)

    # --- joints -----------------------------------------------------------------------------------
    def _sync_robot(self) -> None:
        if getattr(self, "_synced_q", None) is not None and np.array_equal(self._synced_q, self.joints.q):
            return
        self._synced_q = self.joints.q.copy()
        for name, q, v in zip(RIGHT_ARM_JOINTS, self.joints.q, self.joints.q_dot):
            self._p.resetJointState(self.robot, self._joint_index[name], float(q), float(v))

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
        """Enable or disable the arm; disabling holds where the motors are."""
        self.enabled = bool(enabled)
        if not self.enabled:
            self.joints.hold()
            self.holding = True

    def set_speed_ratio(self, ratio: float) -> None:
        if not math.isfinite(ratio):
            raise InputError(f"speed ratio must be finite, got {ratio}")
        self.speed_ratio = float(np.clip(ratio, 0.0, 1.0))

    def command(self, mode: str, names, values) -> list[str]:
        """Apply one joint command (Baxter's JointCommand): ``mode`` 'position' or 'velocity'.

        Returns warnings for what was clamped or ignored (out-of-limit targets, too-fast velocities,
        joints that are not right-arm joints). Raises InputError, and changes nothing, for a command
        that cannot be used at all (robot disabled, NaN/inf, length mismatch, empty, unknown mode).
        """
        names, values = list(names), list(values)
        if mode not in ("position", "velocity"):
            raise InputError(f"unsupported command mode {mode!r} (POSITION_MODE or VELOCITY_MODE)")
        if not self.enabled:
            raise InputError("robot is disabled: command ignored (publish true on /robot/set_super_enable)")
        if len(names) != len(values):
            raise InputError(f"{len(names)} joint names but {len(values)} command values")
        if not names:
            raise InputError("empty command")
        try:
            arr = np.asarray(values, dtype=float)
        except (TypeError, ValueError):
            raise InputError("command values must be numbers") from None
        if not np.isfinite(arr).all():
            bad = [n for n, v in zip(names, arr) if not math.isfinite(v)]
            raise InputError(f"non-finite command for {', '.join(bad)}")
        warnings = []
        unknown = [n for n in names if n not in RIGHT_ARM_JOINTS]
        if unknown:
            warnings.append(f"ignored joint(s) not on the right arm: {', '.join(unknown)}")
        pairs = [(RIGHT_ARM_JOINTS.index(n), v) for n, v in zip(names, arr) if n in RIGHT_ARM_JOINTS]
        if not pairs:
            raise InputError(f"no right-arm joint in the command (got {', '.join(names)})")
        lo, hi, vmax = self.kin.lower, self.kin.upper, self.kin.velocity_limits
        if mode == "position":
            target = self.joints.target.copy() if not self.holding and self.joints.mode == "position" \
                else self.joints.theta.copy()
            for i, v in pairs:
                if not lo[i] <= v <= hi[i]:
                    warnings.append(f"{RIGHT_ARM_JOINTS[i]} target {v:.4f} rad clamped to [{lo[i]:.4f}, {hi[i]:.4f}]")
                target[i] = np.clip(v, lo[i], hi[i])
            self.joints.set_position_target(target, self.speed_ratio)
        else:
            vel = self.joints.velocity_command.copy() if self.joints.mode == "velocity" and not self.holding \
                else np.zeros(7)
            for i, v in pairs:
                if abs(v) > vmax[i]:
                    warnings.append(f"{RIGHT_ARM_JOINTS[i]} velocity {v:.3f} rad/s clamped to +-{vmax[i]:.2f}")
                vel[i] = np.clip(v, -vmax[i], vmax[i])
            self.joints.set_velocity(vel)
        self.last_command_time_s = self.time_s
        self.holding = False
        return warnings

    def set_joint_targets(self, targets, mode: str = "position") -> list[str]:
        """Convenience for :meth:`command`: ``targets`` is a {name: value} dict or 7 values in order."""
        if isinstance(targets, dict):
            return self.command(mode, targets.keys(), targets.values())
        return self.command(mode, RIGHT_ARM_JOINTS, list(np.asarray(targets, float).reshape(-1)))

    def reset_joints(self, q) -> None:
        """Teleport the right arm to ``q`` (7,) at rest (for tests and set-up, not for control)."""
        self.joints.reset(q)
        self.holding = True
        self._sync_robot()

    # --- time -------------------------------------------------------------------------------------
    def step(self, dt: float) -> None:
        """Advance the simulation by ``dt`` seconds of sim time (joint dynamics, command timeout, events)."""
        if not dt > 0 or not math.isfinite(dt):
            raise InputError(f"step dt must be > 0 s, got {dt}")
        if not self.holding and self.time_s - self.last_command_time_s > self.params["command_timeout_s"]:
            self.joints.hold()
            self.holding = True
        self.joints.step(dt)
        self.time_s += dt
        self._sync_robot()
        self._run_events()

    def notify_state(self, name: str) -> None:
        """Tell the scene that the application entered state ``name`` (starts events waiting for it)."""
        self._state_entered.setdefault(name, self.time_s)

    def _run_events(self) -> None:
        for k, ev in enumerate(self.scene.events):
            if k in self._event_done:
                continue
            t0 = self._state_entered.get(ev.after_state) if ev.after_state else 0.0
            if t0 is None:
                continue
            if ev.within_m > 0.0:
                if k not in self._event_near:
                    camera = self.camera_pose()[:3, 3]
                    if np.linalg.norm(self.fruit_position(ev.fruit) - camera) > ev.within_m:
                        continue
                    self._event_near[k] = self.time_s
                t0 = self._event_near[k]
            start = t0 + ev.delay_s
            if self.time_s < start:
                continue
            frac = 1.0 if ev.duration_s <= 0 else min(1.0, (self.time_s - start) / ev.duration_s)
            offset = np.asarray(ev.offset_m) * frac
            delta = offset - self._event_applied.get(k, np.zeros(3))
            self._event_applied[k] = offset
            self._move_fruit(ev.fruit, delta)
            if frac >= 1.0:
                self._event_done.add(k)

    def _move_fruit(self, index: int, delta) -> None:
        self._fruit_offsets[index] = self._fruit_offsets[index] + delta
        for body in (self.fruit_bodies[index], self.peduncle_bodies[index]):
            if body < 0:
                continue
            pos, orn = self._p.getBasePositionAndOrientation(body)
            self._p.resetBasePositionAndOrientation(body, list(np.asarray(pos) + delta), orn)

    def push_fruit(self, index: int, offset_m) -> None:
        """Move fruit ``index`` (and its peduncle) by ``offset_m`` (3,) in base at once."""
        if not 0 <= index < len(self.fruit_bodies):
            raise InputError(f"no fruit {index}")
        self._move_fruit(index, np.asarray(offset_m, float))

    def fruit_position(self, index: int | None = None) -> np.ndarray:
        index = self.scene.target_index if index is None else index
        return np.asarray(self.scene.fruits[index].position) + self._fruit_offsets[index]

    # --- kinematics -------------------------------------------------------------------------------
    def _current(self, link: str) -> tuple[np.ndarray, np.ndarray]:
        """(4x4 pose, Jacobian) of ``link`` at the current joint angles, cached until the arm moves."""
        cache = self.__dict__.setdefault("_fk_cache", {})
        hit = cache.get(link)
        if hit is not None and np.array_equal(hit[0], self.joints.q):
            return hit[1], hit[2]
        t, jac = self.kin.transform_and_jacobian(self.joints.q, link)
        cache[link] = (self.joints.q.copy(), t, jac)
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
    def _matrices(self, pose: np.ndarray, camera: PinholeCamera):
        gl = pose @ np.diag([1.0, -1.0, -1.0, 1.0])
        view = np.linalg.inv(gl)
        w, h, n, f = camera.width, camera.height, self.params["camera_near_m"], self.params["camera_far_m"]
        # pixel centres at integer (u, v) as in camera_info / OpenCV; OpenGL puts them at half-integers
        cx, cy = camera.cx + 0.5, camera.cy + 0.5
        proj = np.array([[2 * camera.fx / w, 0, 1 - 2 * cx / w, 0],
                         [0, 2 * camera.fy / h, 2 * cy / h - 1, 0],
                         [0, 0, -(f + n) / (f - n), -2 * f * n / (f - n)],
                         [0, 0, -1, 0]])
        return view.T.ravel().tolist(), proj.T.ravel().tolist()

    def _raw_render(self, pose: np.ndarray, camera: PinholeCamera, client=None, renderer=None,
                    segmentation: bool = True):
        client = client or self._p
        view, proj = self._matrices(pose, camera)
        flags = 0 if segmentation else self._pb.ER_NO_SEGMENTATION_MASK
        out = client.getCameraImage(camera.width, camera.height, view, proj, renderer=renderer or self._renderer_flag,
                                    flags=flags, **self._light)
        rgba = np.asarray(out[2], dtype=np.uint8).reshape(camera.height, camera.width, 4)
        zbuf = np.asarray(out[3], dtype=np.float32).reshape(camera.height, camera.width)
        seg = np.asarray(out[4], dtype=np.int32).reshape(camera.height, camera.width) if segmentation else None
        n, f = self.params["camera_near_m"], self.params["camera_far_m"]
        with np.errstate(divide="ignore"):
            depth = np.float32(f * n) / (np.float32(f) - np.float32(f - n) * zbuf)
        depth[zbuf >= 1.0] = np.inf
        return rgba[..., :3].copy(), depth, seg

    def _noise_frame(self, shape) -> np.ndarray:
        """Gaussian noise (int16, in grey levels) for one frame: a random slice of a bank of frames."""
        size = int(np.prod(shape))
        bank = getattr(self, "_noise_bank", None)
        if bank is None or self._noise_bank_std != self.noise_std or bank.size < 2 * size:
            bank = np.rint(self._rng.normal(0.0, self.noise_std * 255.0, 6 * size)).astype(np.int16)
            self._noise_bank, self._noise_bank_std = bank, self.noise_std
        start = int(self._rng.integers(0, bank.size - size))
        return bank[start:start + size].reshape(shape)

    def _effects(self, rgb: np.ndarray) -> np.ndarray:
        """Exposure gain (saturating) and additive sensor noise, in 8-bit grey levels."""
        gain = self.exposure_ms / self.params["camera_reference_exposure_ms"]
        if gain == 1.0 and self.noise_std <= 0:
            return rgb
        img = rgb.astype(np.int16)
        if gain != 1.0:
            img = np.minimum(np.rint(img * np.float32(gain)), 255).astype(np.int16)
        if self.noise_std > 0:
            img += self._noise_frame(img.shape)
        np.clip(img, 0, 255, out=img)
        return img.astype(np.uint8)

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
        rgb, depth, seg = self._raw_render(pose, self.camera, segmentation=segmentation)
        if seg is not None:
            self._last_seg = (self.time_s, seg, pose)
        return (self._effects(rgb) if effects else rgb), depth

    def render(self, effects: bool = True, segmentation: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """The hand camera's current image: (rgb uint8 HxWx3, depth float32 HxW metres)."""
        return self.render_from(self.camera_pose(), effects, segmentation)

    # --- ground truth -----------------------------------------------------------------------------
    def _fruit_alone_pixels(self, pose: np.ndarray, index: int, camera: PinholeCamera) -> int:
        """Pixels the fruit would cover with nothing in front of it (a second pybullet world)."""
        pb = self._pb
        if self._fruit_client is None:
            from pybullet_utils import bullet_client

            self._fruit_client = bullet_client.BulletClient(connection_mode=pb.DIRECT)
            self._fruit_alone = []
            for mesh in self._fruit_meshes:
                self._fruit_alone.append(self._mesh_body(mesh, (1, 0, 0, 1), (0, 0, -100),
                                                         client=self._fruit_client))
        body = self._fruit_alone[index]
        self._fruit_client.resetBasePositionAndOrientation(body, self.fruit_position(index).tolist(), [0, 0, 0, 1])
        _, _, seg = self._raw_render(pose, camera, self._fruit_client, pb.ER_TINY_RENDERER)  # one mesh: cheap
        self._fruit_client.resetBasePositionAndOrientation(body, [0, 0, -100], [0, 0, 0, 1])
        return int(np.count_nonzero(seg == body))

    def visible_fraction(self, pose=None, index: int | None = None) -> tuple[float, bool]:
        """(visible fraction of fruit ``index`` from camera ``pose`` (default: current), in view)."""
        index = self.scene.target_index if index is None else index
        pose = self.camera_pose() if pose is None else self._as_pose(pose)
        last = self._last_seg
        if last is not None and last[0] == self.time_s and np.allclose(last[2], pose, atol=1e-9):
            seg = last[1]
        else:
            _, _, seg = self._raw_render(pose, self.camera)
        visible = int(np.count_nonzero(seg == self.fruit_bodies[index]))
        alone = self._fruit_alone_pixels(pose, index, self.camera)
        if alone == 0:
            return 0.0, False
        return float(min(1.0, visible / alone)), True

    def stem_contact(self) -> bool:
        """True when any robot link touches the pole or a fruit peduncle (hard obstacles)."""
        self._p.performCollisionDetection()
        return any(self._p.getClosestPoints(self.robot, body, 0.0) for body in self.obstacles if body >= 0)

    def ground_truth(self) -> GroundTruth:
        pose = self.camera_pose()
        fraction, in_view = self.visible_fraction(pose)
        centre = self.fruit_position()
        fruit = self.scene.fruits[self.scene.target_index]
        return GroundTruth(self.time_s, centre, 0.5 * fruit.diameter_m, fraction, in_view, self.stem_contact(),
                           pose, float(np.linalg.norm(centre - pose[:3, 3])))

    def close(self) -> None:
        for client in (self._fruit_client, self._p):
            if client is not None:
                try:
                    client.disconnect()
                except Exception:  # noqa: BLE001 - already disconnected
                    pass
        self._fruit_client = None
        self._tmp.cleanup()
