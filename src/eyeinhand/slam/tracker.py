"""Direct SE(3) image alignment of a frame against a keyframe's semi-dense inverse depth (LSD-SLAM).

Coarse to fine over the pyramid, Levenberg-Marquardt in se(3) with left-multiplied updates, residuals
weighted by their photometric plus depth-propagated variance and a Huber norm.
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from eyeinhand import config
from eyeinhand.geometry import se3_exp
from eyeinhand.slam.frame import Frame, interpolate_fast


def config_default(name: str):
    """The default of ``name`` in config/lsd_slam.yaml: the code keeps no second set of numbers."""
    return config.defaults("lsd_slam")[name]


MAX_ITERATIONS = (5, 20, 50, 100, 100)  # per level 0..4
HUBER_K = 1.5
MAX_RESIDUAL = 6.0  # normalised weighted error above which a result is a failure (unrelated images give ~8)
# Unweighted median |I_frame - I_ref| above which a result is a failure, grey levels. The weighted error
# alone cannot tell: right after the random initialisation every point has a large depth variance.
MAX_MEDIAN_ABS_RESIDUAL = 20.0
MAX_REJECTS = 3  # consecutive rejected LM steps before a level is considered converged


@dataclass
class LevelPoints:
    """Reference points of one pyramid level: kf-frame 3-D points, intensity, inverse depth and variance."""

    points: np.ndarray  # (N, 3) m (or SLAM units)
    colour: np.ndarray  # (N,)
    idepth: np.ndarray  # (N,)
    var: np.ndarray     # (N,) inverse-depth variance


def depth_edges(idepth: np.ndarray, valid: np.ndarray, ratio: float, radius_px: int) -> np.ndarray:
    """Valid pixels whose (2r+1)^2 neighbourhood of valid inverse depths spans more than ``ratio``."""
    k = np.ones((2 * radius_px + 1, 2 * radius_px + 1), np.uint8)
    d = np.where(valid, idepth, 0.0).astype(np.float32)
    hi = cv2.dilate(d, k)
    lo = cv2.erode(np.where(valid, d, np.float32(np.inf)), k)  # only valid pixels are tested: lo is finite there
    with np.errstate(over="ignore", invalid="ignore"):
        return valid & (hi > ratio * lo)


class TrackingReference:
    """A keyframe's depth at every pyramid level, built once per depth-map version.

    With ``edge_ratio`` set, points within ``edge_radius_px`` of an inverse-depth discontinuity of the
    map (neighbourhood ratio above ``edge_ratio``) are left out (not in LSD-SLAM): next to an occluding
    outline the keyframe's grey mixes foreground and background and the background is hidden or revealed
    from frame to frame, so those points pull the pose even with exact depth.
    """

    def __init__(self, keyframe: Frame, idepth: np.ndarray, var: np.ndarray, valid: np.ndarray, levels: int = 5,
                 edge_ratio: float | None = None, edge_radius_px: int | None = None):
        """``edge_ratio`` None: no points left out; ``edge_radius_px`` None: trackingEdgeRadius of the config."""
        self.keyframe = keyframe
        if edge_radius_px is None:
            edge_radius_px = config_default("trackingEdgeRadius")
        self.levels: list[LevelPoints | None] = []
        if edge_ratio is not None:
            valid = valid & ~depth_edges(idepth, valid, edge_ratio, edge_radius_px)
        d = np.where(valid, idepth, 0.0).astype(np.float64)
        iv = np.where(valid & (var > 0), 1.0 / np.maximum(var, 1e-12), 0.0)
        for level in range(levels):
            if level > 0:
                h, w = d.shape[0] // 2 * 2, d.shape[1] // 2 * 2
                wsum = iv[:h:2, :w:2] + iv[1:h:2, :w:2] + iv[:h:2, 1:w:2] + iv[1:h:2, 1:w:2]
                dsum = (d * iv)[:h:2, :w:2] + (d * iv)[1:h:2, :w:2] + (d * iv)[:h:2, 1:w:2] + (d * iv)[1:h:2, 1:w:2]
                with np.errstate(invalid="ignore", divide="ignore"):
                    d = np.where(wsum > 0, dsum / wsum, 0.0)
                iv = wsum
            fx, fy, cx, cy = keyframe.intrinsics(level)
            ys, xs = np.nonzero((iv > 0) & (d > 1e-6))
            if len(xs) < 10:
                self.levels.append(None)
                continue
            di = d[ys, xs]
            pts = np.stack([(xs - cx) / fx / di, (ys - cy) / fy / di, 1.0 / di], axis=1)
            self.levels.append(LevelPoints(pts, keyframe.images[level][ys, xs].astype(np.float64), di,
                                           1.0 / iv[ys, xs]))
        self.mean_idepth = float(np.mean(d[d > 0])) if (d > 0).any() else 1.0


@dataclass
class TrackResult:
    """Outcome of one alignment: T_fk (keyframe -> frame), success flag and LSD's quality numbers."""

    pose_fk: np.ndarray
    ok: bool
    usage: float          # fraction of reference points still seen at their depth (0..1)
    residual: float       # final normalised weighted error at the finest tracked level
    good_ratio: float     # good / (good + bad)
    good_density: float   # good / level pixels
    reason: str = ""


class Tracker:
    """SE3 tracker with LSD-SLAM's weighting, LM schedule and failure test.

    ``pixel_noise`` is cameraPixelNoise (sigma_I, grey levels); levels ``min_level``..``max_level``
    are tracked coarse to fine; each one not given is the config's (cameraPixelNoise, trackingMinLevel,
    trackingMaxLevel of config/lsd_slam.yaml).
    """

    def __init__(self, pixel_noise: float | None = None, min_level: int | None = None, max_level: int | None = None):
        self.var_i = float(config_default("cameraPixelNoise") if pixel_noise is None else pixel_noise) ** 2
        self.min_level = config_default("trackingMinLevel") if min_level is None else min_level
        self.max_level = config_default("trackingMaxLevel") if max_level is None else max_level
        self.iterations: dict[int, int] = {}  # accepted-or-tried LM iterations per level (diagnostics)

    def _evaluate(self, lp: LevelPoints, frame: Frame, level: int, pose: np.ndarray, need_jacobian: bool):
        fx, fy, cx, cy = frame.intrinsics(level)
        h, w = frame.images[level].shape
        r, t = pose[:3, :3], pose[:3, 3]
        p = lp.points @ r.T + t
        z = p[:, 2]
        front = z > 1e-6
        zs = np.where(front, z, 1.0)
        u = fx * p[:, 0] / zs + cx
        v = fy * p[:, 1] / zs + cy
        inside = front & (u > 1) & (v > 1) & (u < w - 2) & (v < h - 2)
        n_in = int(inside.sum())
        if n_in < max(10, 0.01 * w * h):
            return None
        idx = np.nonzero(inside)[0]
        p, zs, u, v = p[idx], zs[idx], u[idx], v[idx]
        s = interpolate_fast(frame.stacked(level), u, v).astype(np.float64)
        gx, gy = s[:, 1] * fx, s[:, 2] * fy
        res = s[:, 0] - lp.colour[idx]
        x, y = p[:, 0], p[:, 1]
        # derivative of the residual w.r.t. the reference inverse depth, for the variance weight
        d = lp.idepth[idx]
        drdd = (gx * (t[0] * zs - t[2] * x) + gy * (t[1] * zs - t[2] * y)) / (zs * zs * d)
        w_v = 1.0 / (self.var_i + lp.var[idx] * drdd * drdd)
        e = np.abs(res) * np.sqrt(w_v)
        w_h = np.where(e < HUBER_K, 1.0, HUBER_K / np.maximum(e, 1e-12))
        weight = w_h * w_v
        err = float(np.sum(weight * res * res) / len(res))
        out = {"err": err, "n": len(res), "res": res, "weight": weight, "idx": idx, "z": zs,
               "grad2": (s[:, 1] ** 2 + s[:, 2] ** 2)}
        if need_jacobian:
            iz = 1.0 / zs
            jp = np.stack([gx * iz, gy * iz, -(gx * x + gy * y) * iz * iz], axis=1)
            jr = np.cross(p, jp)
            out["J"] = np.hstack([jp, jr])
        return out

    def _align_level(self, lp: LevelPoints, frame: Frame, level: int, pose: np.ndarray):
        """Levenberg-Marquardt at one level from ``pose``; returns (pose, evaluation) or None if out of view."""
        cur = self._evaluate(lp, frame, level, pose, True)
        if cur is None:
            return None
        lam = 0.0
        n_iter = 0
        rejects = 0
        for _ in range(MAX_ITERATIONS[level]):
            n_iter += 1
            jw = cur["J"] * cur["weight"][:, None]
            h_mat = jw.T @ cur["J"]
            g = jw.T @ cur["res"]
            a = h_mat.copy()
            a[np.diag_indices(6)] *= 1.0 + lam
            try:
                delta = -np.linalg.solve(a, g)
            except np.linalg.LinAlgError:
                break
            new_pose = se3_exp(delta) @ pose
            new = self._evaluate(lp, frame, level, new_pose, False)
            if new is not None and new["err"] < cur["err"]:
                ratio = new["err"] / cur["err"]
                pose = new_pose
                cur = self._evaluate(lp, frame, level, pose, True)
                lam = 0.0 if lam <= 0.2 else lam * 0.5
                rejects = 0
                if ratio > 0.999 or float(delta @ delta) <= 1e-8:
                    break
            else:
                rejects += 1
                # LSD stops only when the step is tiny; in numpy each try costs ~1 ms, so a few
                # consecutive rejections end the level instead
                if float(delta @ delta) <= 1e-8 or rejects > MAX_REJECTS:
                    break
                lam = 0.2 if lam == 0 else lam * 2.0
        self.iterations[level] = self.iterations.get(level, 0) + n_iter
        return pose, cur

    def track(self, reference: TrackingReference, frame: Frame, pose_fk_init: np.ndarray) -> TrackResult:
        """Align ``frame`` to the reference keyframe, starting at ``pose_fk_init`` (keyframe -> frame).

        Coarse to fine; if the result's error at the finest level is above the error of the finest level
        aligned straight from ``pose_fk_init`` (a coarse level jumped into a wrong minimum, not in
        LSD-SLAM), that direct alignment is kept instead.
        """
        pose = np.array(pose_fk_init, float)
        last = None
        last_level = self.min_level
        for level in range(self.max_level, self.min_level - 1, -1):
            lp = reference.levels[level] if level < len(reference.levels) else None
            if lp is None:
                continue
            out = self._align_level(lp, frame, level, pose)
            if out is None:
                return TrackResult(pose, False, 0.0, np.inf, 0.0, 0.0, f"too few points in view at level {level}")
            pose, last = out
            last_level = level
        if last is not None and last_level < self.max_level:
            start = self._evaluate(reference.levels[last_level], frame, last_level, pose_fk_init, False)
            if start is not None and start["err"] < last["err"]:
                out = self._align_level(reference.levels[last_level], frame, last_level, np.array(pose_fk_init, float))
                if out is not None and out[1]["err"] < last["err"]:
                    pose, last = out
        if last is None:
            return TrackResult(pose, False, 0.0, np.inf, 0.0, 0.0, "keyframe has no depth")
        lp = reference.levels[last_level]
        fw, fh = frame.images[last_level].shape[1], frame.images[last_level].shape[0]
        good = last["res"] ** 2 / (40.0**2 + 0.5**2 * last["grad2"]) < 1.0
        n_good = int(good.sum())
        n_bad = len(good) - n_good
        good_density = n_good / float(fw * fh)
        good_ratio = n_good / max(1, n_good + n_bad)
        z_ref = lp.points[last["idx"], 2]
        usage = float(np.sum(np.minimum(1.0, z_ref / last["z"])) / len(lp.points))
        median_abs = float(np.median(np.abs(last["res"])))
        ok = (good_density > 0.04 and good_ratio > 0.5 and last["err"] < MAX_RESIDUAL
              and median_abs < MAX_MEDIAN_ABS_RESIDUAL and np.isfinite(pose).all())
        reason = "" if ok else (f"tracking lost (good density {good_density:.3f}, good ratio {good_ratio:.2f}, "
                                f"residual {last['err']:.1f}, median |r| {median_abs:.1f})")
        return TrackResult(pose, bool(ok), usage, last["err"], good_ratio, good_density, reason)
