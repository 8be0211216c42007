"""The semi-dense direct SLAM pipeline: tracking, mapping, keyframe selection and propagation.

Two modes:

* ``monocular``: LSD-SLAM. Each frame is tracked against the current keyframe (SE(3),
  :mod:`eyeinhand.slam.tracker`), then refines the keyframe's depth by line stereo
  (:mod:`eyeinhand.slam.depthmap`). The first keyframe starts either from random inverse depth, as
  LSD-SLAM (``monocularInit: random``), or from a two-view geometry of tracked corners over the
  first frames (``two_view``, :mod:`eyeinhand.slam.bootstrap`; no pose is published until it is
  solved). Scale is relative: the first keyframe's depth unit is about its median depth, and every
  new keyframe's Sim(3) scale carries the drift.
* ``kinematic``: camera poses come from the arm (tf base -> eih_camera_optical), so no tracking is
  needed and depth is metric. Optionally a photometric alignment, seeded by the kinematic pose,
  refines it (``kinematic_refine``). The first keyframe starts empty: its depth comes from the
  full-range epipolar search instead of a random guess.

The core is ROS-free: ``process`` takes an image (and a pose in kinematic mode) and returns what to
publish. World units are metres in kinematic mode and the first keyframe's unit in monocular mode.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from eyeinhand.camera.model import PinholeCamera
from eyeinhand.config import Param, check
from eyeinhand.errors import ConfigError, InputError
from eyeinhand.geometry import invert, nearest_rotation, se3_log
from eyeinhand.slam.bootstrap import TwoViewInitialiser
from eyeinhand.slam.depthmap import DepthMap
from eyeinhand.slam.frame import Frame, to_grey
from eyeinhand.slam.geometry import Sim3
from eyeinhand.slam.tracker import Tracker, TrackingReference, TrackResult

INITIALIZATION_PHASE_COUNT = 5
MIN_TEXTURED_FRACTION = 0.01  # frames with fewer usable-gradient pixels are not tracked

# The SLAM core's parameters (defaults in config/lsd_slam.yaml, section "slam").
SLAM_SPEC = (
    Param("mode", str, "monocular (relative scale) or kinematic (poses from tf, metric depth)",
          choices=("monocular", "kinematic")),
    Param("width", int, "working resolution width, px (input images are resized to it)", 32, 1280),
    Param("height", int, "working resolution height, px", 24, 960),
    Param("minUseGrad", float, "minimum 3x3-max gradient for a pixel to get depth, grey levels", 0.0, 255.0),
    Param("cameraPixelNoise", float, "image noise sigma_I, grey levels", 0.1, 50.0),
    Param("KFUsageWeight", float, "keyframe selection weight of lost point usage", 0.0, 100.0),
    Param("KFDistWeight", float, "keyframe selection weight of distance / mean depth", 0.0, 100.0),
    Param("useSubpixelStereo", bool, "refine stereo matches to sub-pixel"),
    Param("depthSmoothingFactor", float, "regularisation distance weight factor", 0.0, 100.0),
    Param("shiftedWindows", str, "when line stereo also tries the descriptors ending at the pixel (not in LSD-SLAM)",
          choices=("never", "kinematic", "always")),
    Param("fillHoles", bool, "fill invalid pixels from valid 5x5 neighbours (LSD-SLAM does)"),
    Param("propagationMaxDiff", float, "grey tolerance of a depth point warped into a new keyframe (LSD-SLAM: 40)",
          0.0, 255.0),
    Param("edgeAwareFill", bool, "hole filling only from similar-grey 5x5 neighbours that agree (not in LSD-SLAM)"),
    Param("publishFilter", str, "when keyframe messages carry only well-observed pixels (not in LSD-SLAM)",
          choices=("never", "kinematic", "always")),
    Param("publishMinSupport", int, "published pixels need this many more consistent than failed stereo "
          "observations (0 = no test)", 0, 1000),
    Param("publishMaxRelStd", float, "published pixels need inverse-depth std <= this fraction of the inverse "
          "depth (0 = no test)", 0.0, 10.0),
    Param("publishEdgeRatio", float, "published pixels need their neighbourhood's regularised inverse depths to span "
          "at most this ratio (0 = no test)", 0.0, 100.0),
    Param("publishEdgeRadius", int, "radius of that neighbourhood, px", 0, 5),
    Param("trackingMinLevel", int, "finest pyramid level tracked (0 = working resolution)", 0, 4),
    Param("trackingMaxLevel", int, "coarsest pyramid level tracked", 0, 4),
    Param("trackingEdgeRatio", float, "leave out tracking points near inverse-depth jumps above this ratio "
          "(0 = keep all, as LSD-SLAM)", 0.0, 100.0),
    Param("trackingEdgeRadius", int, "radius of that neighbourhood, px", 0, 5),
    Param("kinematic_refine", bool, "kinematic mode: refine the tf pose by photometric alignment"),
    Param("kinematic_refine_max_m", float, "kinematic mode: largest accepted refinement, m", 0.0, 1.0),
    Param("kinematic_initial_depth_m", float, "kinematic mode: depth unit of the first keyframe, m", 0.01, 10.0),
    Param("monocularInit", str, "how a monocular map starts: two_view (tracked corners, not in LSD-SLAM) or random "
          "(LSD-SLAM)", choices=("two_view", "random")),
    Param("initMinFlowPx", float, "two_view: median corner motion before the geometry is solved, px of the input "
          "image", 1.0, 1000.0),
    Param("initMaxFrames", int, "two_view: frames without a solution before the random start is used", 2, 10000),
    Param("lost_reinit_frames", int, "consecutive lost frames before re-initialising the map", 1, 1000),
    Param("seed", int, "random initialisation seed", 0, 2**31 - 1),
)


def slam_params(values: dict, where: str = "slam") -> dict:
    """Check a SLAM parameter mapping (ConfigError naming the bad parameter)."""
    out = check(SLAM_SPEC, values, where=where)
    if out["trackingMinLevel"] > out["trackingMaxLevel"]:
        raise ConfigError(f"{where}: trackingMinLevel must be <= trackingMaxLevel")
    return out


@dataclass
class Keyframe:
    """A keyframe: its frame, its depth map and its camera-to-world Sim(3)."""

    id: int
    frame: Frame
    depth: DepthMap
    cam_to_world: Sim3
    _reference: TrackingReference | None = None
    _ref_version: int = -1

    final: dict | None = None
    edge_ratio: float | None = None   # tracking leaves out points at depth discontinuities (TrackingReference)
    edge_radius_px: int = 2
    # (min support, max relative std, edge ratio, edge radius): DepthMap.published_mask
    publish_filter: tuple[int, float, float, int] = (0, 0.0, 0.0, 2)

    @property
    def prefiltered(self) -> bool:
        """arrays() holds only the pixels the publish filter kept (messages mark them, messages.PREFILTERED_ALPHA)."""
        return self.publish_filter[0] > 0 or self.publish_filter[1] > 0 or self.publish_filter[2] > 0

    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(idepth, variance, grey) float32/uint8 at working resolution; invalid idepth = -1."""
        if self.final is not None:
            return self.final["idepth"], self.final["var"], self.final["grey"]
        d = self.depth
        shown = d.published_mask(*self.publish_filter)
        idepth = np.where(shown, d.idepth_s, -1.0).astype(np.float32)
        var = np.where(shown, d.var_s, -1.0).astype(np.float32)
        grey = np.clip(self.frame.images[0], 0, 255).astype(np.uint8)
        return idepth, var, grey

    def freeze(self) -> None:
        """Keep only the final depth arrays (the keyframe is no longer mapped or tracked against)."""
        if self.final is None:
            idepth, var, grey = self.arrays()
            self.final = {"idepth": idepth, "var": var, "grey": grey, "stamp": self.frame.stamp,
                          "camera": self.frame.camera}
            self._reference = None
            self.depth = None  # the heavy per-pixel state goes; the final arrays stay
            self.frame = None

    @property
    def stamp(self) -> float:
        return self.final["stamp"] if self.final is not None else self.frame.stamp

    @property
    def camera(self) -> PinholeCamera:
        return self.final["camera"] if self.final is not None else self.frame.camera

    def reference(self, levels: int) -> TrackingReference:
        if self._reference is None or self._ref_version != self.depth.version:
            d = self.depth
            self._reference = TrackingReference(self.frame, d.idepth_s, d.var_s, d.valid_s, levels,
                                                self.edge_ratio, self.edge_radius_px)
            self._ref_version = d.version
        return self._reference


@dataclass
class FrameResult:
    """What one processed frame produced."""

    frame_id: int
    stamp: float
    pose_wc: np.ndarray | None       # camera-to-world (rigid), None if unknown
    tracking_ok: bool
    new_keyframe: bool
    keyframe: Keyframe | None         # the current keyframe (its depth was just updated)
    message: str = ""                 # a warning for the caller's log, empty if all is well
    stats: dict = field(default_factory=dict)
    info: str = ""                    # progress news for the caller's log (the two-view start's), not a fault


class SlamSystem:
    """LSD-SLAM style semi-dense SLAM on one camera; see the module docstring for the two modes."""

    def __init__(self, params: dict, camera: PinholeCamera):
        self.p = slam_params(params)
        self.input_camera = camera
        self.camera = camera.scaled(self.p["width"], self.p["height"])
        self.kinematic = self.p["mode"] == "kinematic"
        self.shifted_windows = self.p["shiftedWindows"] == "always" or (
            self.p["shiftedWindows"] == "kinematic" and self.kinematic)
        filtered = self.p["publishFilter"] == "always" or (self.p["publishFilter"] == "kinematic" and self.kinematic)
        self.publish_filter = ((self.p["publishMinSupport"], self.p["publishMaxRelStd"], self.p["publishEdgeRatio"],
                                self.p["publishEdgeRadius"]) if filtered else (0, 0.0, 0.0, 2))
        self.levels = 5
        self.tracker = Tracker(self.p["cameraPixelNoise"], self.p["trackingMinLevel"], self.p["trackingMaxLevel"])
        self.rng = np.random.default_rng(self.p["seed"])
        self.keyframes: list[Keyframe] = []
        self.constraints: list[tuple[int, int, float]] = []
        self.current: Keyframe | None = None
        self.pose_fk = np.eye(4)          # last frame relative to the current keyframe (keyframe units)
        self.last_pose_wc: np.ndarray | None = None
        self.frame_count = 0
        self.lost_count = 0
        self.next_kf_id = 0
        # monocular two-view start in progress: the initialiser, its buffered frames, the first one's pose
        self.init: TwoViewInitialiser | None = None
        self.init_frames: list[Frame] = []
        self.init_anchor = Sim3(np.eye(3), np.zeros(3), 1.0)

    # --- helpers -------------------------------------------------------------------------------------
    def _frame(self, image: np.ndarray, stamp: float) -> tuple[Frame, np.ndarray]:
        """The working-resolution frame and the input-resolution grey image."""
        grey = to_grey(image)
        h, w = grey.shape
        if (w, h) != (self.input_camera.width, self.input_camera.height):
            raise InputError(f"image is {w}x{h} but the camera is calibrated for "
                             f"{self.input_camera.width}x{self.input_camera.height}")
        small = grey
        if (w, h) != (self.camera.width, self.camera.height):
            small = cv2.resize(grey, (self.camera.width, self.camera.height), interpolation=cv2.INTER_AREA)
        frame = Frame(self.frame_count, stamp, small, self.camera, self.levels)
        self.frame_count += 1
        return frame, grey

    def _new_depth(self, frame: Frame) -> DepthMap:
        return DepthMap(frame, self.p["minUseGrad"], self.p["cameraPixelNoise"], border_px=4,
                        subpixel=self.p["useSubpixelStereo"], smoothing=self.p["depthSmoothingFactor"],
                        edge_aware_fill=self.p["edgeAwareFill"], shifted_windows=self.shifted_windows,
                        fill=self.p["fillHoles"], prop_max_diff=self.p["propagationMaxDiff"])

    def _edge_args(self) -> dict:
        ratio = self.p["trackingEdgeRatio"]
        return {"edge_ratio": ratio if ratio > 0 else None, "edge_radius_px": self.p["trackingEdgeRadius"],
                "publish_filter": self.publish_filter}

    def _start_map(self, frame: Frame, cam_to_world: Sim3, random_depth: bool) -> Keyframe:
        depth = self._new_depth(frame)
        if random_depth:
            depth.initialize_random(self.rng)
        kf = Keyframe(self.next_kf_id, frame, depth, cam_to_world, **self._edge_args())
        self.next_kf_id += 1
        if self.current is not None:
            self.current.freeze()
        self.keyframes.append(kf)
        self.current = kf
        self.pose_fk = np.eye(4)
        return kf

    def frame_pose_wc(self, kf: Keyframe, pose_fk: np.ndarray) -> np.ndarray:
        """Camera-to-world rigid pose (world units) of a frame at ``pose_fk`` from keyframe ``kf``."""
        s = kf.cam_to_world
        t_kf = invert(pose_fk)  # frame -> keyframe, keyframe units
        out = np.eye(4)
        out[:3, :3] = s.rotation @ t_kf[:3, :3]
        out[:3, 3] = s.scale * s.rotation @ t_kf[:3, 3] + s.translation
        return out

    def _kf_score(self, pose_fk: np.ndarray, usage: float) -> tuple[bool, float]:
        kf = self.current
        centre = invert(pose_fk)[:3, 3]
        dist = centre * kf.reference(self.levels).mean_idepth
        score = float(dist @ dist) * self.p["KFDistWeight"] ** 2 + (1.0 - usage) ** 2 * self.p["KFUsageWeight"] ** 2
        n = len(self.keyframes)
        min_val = min(0.2 + 0.8 * n / INITIALIZATION_PHASE_COUNT, 1.0)
        if n < INITIALIZATION_PHASE_COUNT:
            min_val *= 0.7
        return score > min_val, score

    def _usage(self, pose_fk: np.ndarray) -> float:
        """Point usage by projection (kinematic mode has no tracker to report it)."""
        ref = self.current.reference(self.levels)
        lv = next((lp for lp in ref.levels[2:] if lp is not None), None)
        if lv is None:
            return 1.0  # no depth yet: nothing to lose
        p = lv.points @ pose_fk[:3, :3].T + pose_fk[:3, 3]
        cam = self.camera
        z = p[:, 2]
        ok = z > 1e-6
        zs = np.where(ok, z, 1.0)
        u = cam.fx * p[:, 0] / zs + cam.cx
        v = cam.fy * p[:, 1] / zs + cam.cy
        ok &= (u >= 0) & (v >= 0) & (u <= cam.width - 1) & (v <= cam.height - 1)
        return float(np.sum(np.minimum(1.0, lv.points[ok, 2] / zs[ok])) / len(p))

    def _make_keyframe(self, frame: Frame, pose_fk: np.ndarray, residual: float,
                       pose_wc: np.ndarray | None = None) -> Keyframe:
        """Make ``frame`` the new keyframe. ``pose_wc`` (kinematic mode): the frame's own camera-to-world pose.

        In kinematic mode the new keyframe takes its rigid pose from tf directly. Composing it as
        ``old @ invert(pose_fk)`` with ``pose_fk`` itself computed from the old keyframe's pose
        (``invert(pose_wc) @ old``, inverted as a rigid transform) gives R_new = R_old R_old^T R_f: the old
        rotation's departure from orthonormality doubles with every keyframe, from rounding (1e-16) to
        O(1) after ~50 keyframes, after which the keyframe positions overflow within a few keyframes.
        Monocular composition has no such loop (the tracker's pose is independent of the keyframe's
        rotation), but its rotation is still projected back onto SO(3) so rounding cannot accumulate.
        """
        old = self.current
        new_depth, mu = old.depth.propagate_to(frame, pose_fk)
        if pose_wc is not None:
            sim = Sim3.from_se3(pose_wc, old.cam_to_world.scale / mu)
        else:
            sim = old.cam_to_world @ Sim3.from_se3(invert(pose_fk)) @ Sim3(np.eye(3), np.zeros(3), 1.0 / mu)
            sim.rotation = nearest_rotation(sim.rotation)
        kf = Keyframe(self.next_kf_id, frame, new_depth, sim, **self._edge_args())
        self.next_kf_id += 1
        self.constraints.append((old.id, kf.id, float(residual)))
        old.freeze()
        self.keyframes.append(kf)
        self.current = kf
        self.pose_fk = np.eye(4)
        return kf

    # --- the per-frame entry point ----------------------------------------------------------------------
    def process(self, image: np.ndarray, stamp: float, pose_wc: np.ndarray | None = None) -> FrameResult:
        """Track and map one image. ``pose_wc`` (camera-to-world, m) is required in kinematic mode.

        Raises InputError for unusable input (wrong size, NaN pose, missing pose in kinematic mode);
        tracking loss is not an error: the result says so and carries a warning message.
        """
        if self.kinematic:
            if pose_wc is None:
                raise InputError("kinematic mode needs the camera pose of every frame")
            pose_wc = np.asarray(pose_wc, float)
            if pose_wc.shape != (4, 4) or not np.isfinite(pose_wc).all():
                raise InputError("camera pose must be a finite 4x4 matrix")
        frame, grey = self._frame(image, stamp)
        if self.kinematic:
            if self.current is None:
                kf = self._start_map(frame, Sim3.from_se3(pose_wc, self.p["kinematic_initial_depth_m"]), False)
                return self._started(frame, kf, np.eye(4))
            return self._process_kinematic(frame, pose_wc)
        if self.init is not None:
            return self._initialise(frame, grey)
        if self.current is None:
            return self._restart_monocular(frame, grey, Sim3(np.eye(3), np.zeros(3), 1.0))
        return self._process_monocular(frame, grey)

    def _started(self, frame: Frame, kf: Keyframe, pose_fk: np.ndarray, message: str = "") -> FrameResult:
        """The result of ``frame``, which started the map ``kf`` and lies at ``pose_fk`` from it."""
        self.pose_fk = pose_fk
        pose = self.frame_pose_wc(kf, pose_fk)
        self.last_pose_wc = pose
        return FrameResult(frame.id, frame.stamp, pose, True, True, kf, message, {"density": kf.depth.density()})

    def _restart_monocular(self, frame: Frame, grey: np.ndarray, anchor: Sim3, message: str = "") -> FrameResult:
        """Start a monocular map whose first keyframe has camera-to-world ``anchor`` (see monocularInit)."""
        if self.p["monocularInit"] == "random":
            return self._started(frame, self._start_map(frame, anchor, True), np.eye(4), message)
        self.init = TwoViewInitialiser(self.input_camera, self.p["initMinFlowPx"], self.p["initMaxFrames"])
        self.init_frames = []
        self.init_anchor = anchor
        return self._initialise(frame, grey, message)

    def _initialise(self, frame: Frame, grey: np.ndarray, message: str = "") -> FrameResult:
        """One frame of the two-view start: buffer it; once solved, map the first frame from the buffered ones."""
        ini = self.init
        solved = ini.add(grey)
        if ini.restarted:
            self.init_frames = []
        self.init_frames.append(frame)
        if solved is None:
            if not ini.exhausted:
                return FrameResult(frame.id, frame.stamp, None, False, False, None, message, {"initialising": True},
                                   ini.reason)
            self.init = None
            kf = self._start_map(frame, self.init_anchor, True)
            return self._started(frame, kf, np.eye(4), f"no two-view geometry in {ini.frames} frames ({ini.reason}); "
                                                "started from random depth")
        self.init = None
        frames, self.init_frames = self.init_frames, []
        kf = self._start_map(frames[0], self.init_anchor, False)
        for f, pose_fk in zip(frames[1:], solved.poses_fk[1:]):
            kf.depth.update(f, pose_fk)
        result = self._started(frame, kf, solved.poses_fk[-1], message)
        result.stats.update({"init_frames": len(frames), "init_rms_px": solved.rms_px,
                             "init_parallax_deg": solved.parallax_deg})
        return result

    def _process_monocular(self, frame: Frame, grey: np.ndarray) -> FrameResult:
        kf = self.current
        ref = kf.reference(self.levels)
        textured = float(np.mean(frame.max_grad >= self.p["minUseGrad"]))
        if textured < MIN_TEXTURED_FRACTION:
            # LSD's good/bad test passes a flat image whose grey is near the keyframe's mean: refuse it here
            res = TrackResult(self.pose_fk, False, 0.0, np.inf, 0.0, 0.0,
                              f"textureless view ({100 * textured:.1f}% of pixels with gradient >= minUseGrad)")
        else:
            res = self.tracker.track(ref, frame, self.pose_fk)
        if not res.ok:
            self.lost_count += 1
            msg = res.reason or "tracking lost"
            if self.lost_count >= self.p["lost_reinit_frames"] and textured >= MIN_TEXTURED_FRACTION:
                # re-initialise: a new map at the last known pose (scale of the old keyframe)
                last = self.last_pose_wc if self.last_pose_wc is not None else np.eye(4)
                self.lost_count = 0
                result = self._restart_monocular(frame, grey, Sim3.from_se3(last, kf.cam_to_world.scale),
                                                 f"{msg}; re-initialising the map from this frame")
                result.pose_wc, result.tracking_ok = None, False  # the new map's pose is only a guess
                return result
            return FrameResult(frame.id, frame.stamp, None, False, False, kf, msg)
        self.lost_count = 0
        self.pose_fk = res.pose_fk
        pose = self.frame_pose_wc(kf, res.pose_fk)
        self.last_pose_wc = pose
        make, score = self._kf_score(res.pose_fk, res.usage)
        stats = {"usage": res.usage, "residual": res.residual, "score": score}
        if make:
            kf = self._make_keyframe(frame, res.pose_fk, res.residual)
        else:
            stats.update(kf.depth.update(frame, res.pose_fk, res.residual))
        stats["density"] = kf.depth.density()
        return FrameResult(frame.id, frame.stamp, pose, True, make, kf, "", stats)

    def _process_kinematic(self, frame: Frame, pose_wc: np.ndarray) -> FrameResult:
        kf = self.current
        s = kf.cam_to_world
        pose_fk = invert(pose_wc) @ s.se3()
        pose_fk[:3, 3] /= s.scale
        message = ""
        residual = 0.0
        refined = False
        if self.p["kinematic_refine"] and kf.depth.valid_s.mean() > 0.01:
            res = self.tracker.track(kf.reference(self.levels), frame, pose_fk)
            delta = se3_log(res.pose_fk @ invert(pose_fk))
            if res.ok and np.linalg.norm(delta[:3]) * s.scale <= self.p["kinematic_refine_max_m"]:
                pose_fk = res.pose_fk
                residual = res.residual
                refined = True
            else:
                message = "photometric refinement rejected; using the kinematic pose"
        usage = self._usage(pose_fk)
        pose = self.frame_pose_wc(kf, pose_fk)
        self.last_pose_wc = pose
        make, score = self._kf_score(pose_fk, usage)
        stats = {"usage": usage, "score": score}
        if make:
            # the new keyframe's pose: tf's (or the refined one, re-orthonormalised), never old @ invert(pose_fk)
            kf_pose = pose_wc
            if refined:
                kf_pose = pose.copy()
                kf_pose[:3, :3] = nearest_rotation(pose[:3, :3])
            kf = self._make_keyframe(frame, pose_fk, residual, kf_pose)
        else:
            stats.update(kf.depth.update(frame, pose_fk, residual))
        stats["density"] = kf.depth.density()
        return FrameResult(frame.id, frame.stamp, pose, True, make, kf, message, stats)

    def reset(self) -> None:
        """Forget the map (e.g. after a change of camera resolution)."""
        self.keyframes.clear()
        self.constraints.clear()
        self.current = None
        self.pose_fk = np.eye(4)
        self.lost_count = 0
        self.init = None
        self.init_frames = []
