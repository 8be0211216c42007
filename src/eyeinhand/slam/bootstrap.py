"""Two-view initialisation of the monocular map (not in LSD-SLAM, which starts from random inverse depth).

LSD-SLAM starts its first keyframe from random inverse depth and lets tracking and mapping converge
together. On the bench's plant scan that start settles on a structure whose depth is wrong by about
a fifth after median scaling, and every later keyframe inherits it (docs/results). Here the first
keyframe's structure and motion come from sparse geometry instead:

1. Shi-Tomasi corners of the first frame are tracked frame to frame by pyramidal Lucas-Kanade, each
   step checked by tracking back (forward-backward error <= ``FB_MAX_PX``).
2. Once the median track has moved ``min_flow_px`` from its start: essential matrix (RANSAC) between
   the first and the newest frame, its decomposition with the cheirality test, and triangulation.
3. Every buffered frame's pose from PnP on those points, then a bundle adjustment of all the poses
   and the points' inverse depths (each point stays on its ray in the first frame), Huber loss.
   Points reprojecting far worse than the median one are dropped and the rest refitted: many corners
   of a plant lie on leaf outlines (38% of the bench scan's first-frame corners are within 4 px of a
   depth edge, 82% with OpenCV's usual quality level 0.01, hence ``CORNER_QUALITY``), and a corner
   where two outlines at different depths cross slides as the view moves. Without this step the
   solved rotation was off by 0.26 degrees on the bench scan after 20 px of flow (0.06 after 30 px);
   with it by 0.003-0.03 degrees on three scans.
4. Scale: the median point depth is 1, as LSD-SLAM's first keyframe (mean inverse depth 1).

The SLAM then runs line stereo on the first keyframe from the buffered frames at these poses (as
kinematic mode does with the arm's poses) and goes on tracking as LSD-SLAM. The geometry is
rejected if the views look like a pure rotation (median parallax < ``MIN_PARALLAX_DEG``), too few
tracks are inliers, or the adjusted reprojection error is above ``MAX_RMS_PX``; the initialiser then
keeps adding frames, up to ``max_frames``.

Poses use the SLAM's convention: ``pose_fk`` maps first-frame (keyframe) coordinates into frame i.
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from eyeinhand.camera.model import PinholeCamera
from eyeinhand.geometry import rigid, so3_exp

MAX_CORNERS = 600
CORNER_QUALITY = 0.001        # relative to the strongest corner: low, so the backdrop's soft texture gets corners too
MIN_TRACKS = 40              # fewer live tracks: start again from the current frame
FB_MAX_PX = 1.0              # forward-backward KLT consistency, px
RANSAC_PX = 1.0              # essential-matrix inlier threshold, px
MIN_INLIER_FRACTION = 0.3
MIN_PARALLAX_DEG = 1.0       # median angle between a point's two viewing rays
MAX_RMS_PX = 1.0             # bundle-adjusted reprojection error (of each point's worst observation)
# points whose worst reprojection error exceeds max(OUTLIER_MIN_PX, OUTLIER_MEDIANS x the median point's) are
# dropped and the rest refitted, up to OUTLIER_ROUNDS times (a track sliding along an occluding outline
# drifts slowly, so a fixed pixel threshold keeps it for short baselines)
OUTLIER_MIN_PX = 0.3
OUTLIER_MEDIANS = 3.0
OUTLIER_ROUNDS = 3
RETRY_FLOW_GAIN = 1.2        # after a failed solve, the next waits until the median flow has grown by this factor
HUBER_PX = 1.0               # bundle adjustment: Huber threshold, px
BA_ITERATIONS = 30
KLT = {"winSize": (21, 21), "maxLevel": 3,
       "criteria": (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 30, 0.01)}


@dataclass
class Initialisation:
    """A solved start: one pose per buffered frame (first = identity) and the sparse points."""

    poses_fk: list[np.ndarray]   # 4x4, first-frame coordinates -> frame i, median point depth = 1
    points: np.ndarray           # (N, 3) in the first frame
    rms_px: float
    parallax_deg: float


def _to_uint8(grey: np.ndarray) -> np.ndarray:
    return np.clip(grey, 0, 255).astype(np.uint8)


class TwoViewInitialiser:
    """Collects frames until their KLT tracks give a well-conditioned two-view geometry; see the module docstring.

    ``add`` takes each grey image (any size matching ``camera``) and returns an :class:`Initialisation`
    once solved, else None; ``reason`` says why not yet.
    """

    def __init__(self, camera: PinholeCamera, min_flow_px: float = 30.0, max_frames: int = 60):
        self.camera = camera
        self.K = np.array([[camera.fx, 0.0, camera.cx], [0.0, camera.fy, camera.cy], [0.0, 0.0, 1.0]])
        self.min_flow_px = float(min_flow_px)
        self.max_frames = int(max_frames)
        self.tracks: np.ndarray | None = None   # (frames, N, 2): the corners tracked through every frame so far
        self.prev: np.ndarray | None = None
        self.reason = ""
        self.restarted = False                  # the last add() started the tracks again
        self.retry_flow_px = 0.0                # median flow the next solve waits for after a failed one

    @property
    def frames(self) -> int:
        return 0 if self.tracks is None else len(self.tracks)

    @property
    def exhausted(self) -> bool:
        return self.frames >= self.max_frames

    def _start(self, img: np.ndarray) -> None:
        corners = cv2.goodFeaturesToTrack(img, MAX_CORNERS, CORNER_QUALITY, 8, blockSize=7)
        pts = np.zeros((0, 2), np.float32) if corners is None else corners.reshape(-1, 2)
        self.tracks = pts[None].astype(np.float64)
        self.prev = img
        self.restarted = True
        self.retry_flow_px = 0.0
        self.reason = f"initialising: {len(pts)} corners in the first frame"

    def add(self, grey: np.ndarray) -> Initialisation | None:
        img = _to_uint8(grey)
        self.restarted = False
        if self.tracks is None or self.tracks.shape[1] < MIN_TRACKS:
            self._start(img)
            return None
        p0 = self.tracks[-1].astype(np.float32).reshape(-1, 1, 2)
        p1, st1, _ = cv2.calcOpticalFlowPyrLK(self.prev, img, p0, None, **KLT)
        back, st2, _ = cv2.calcOpticalFlowPyrLK(img, self.prev, p1, None, **KLT)
        ok = (st1.ravel() == 1) & (st2.ravel() == 1) & (np.linalg.norm((back - p0).reshape(-1, 2), axis=1) <= FB_MAX_PX)
        h, w = img.shape
        q = p1.reshape(-1, 2)
        ok &= (q[:, 0] >= 0) & (q[:, 1] >= 0) & (q[:, 0] <= w - 1) & (q[:, 1] <= h - 1)
        if ok.sum() < MIN_TRACKS:
            self._start(img)
            self.reason = f"initialising: tracks lost ({int(ok.sum())} left), started again"
            return None
        # a lost track is dropped from every frame: each point keeps one observation per buffered frame
        self.tracks = np.concatenate([self.tracks[:, ok], q[ok][None].astype(np.float64)])
        self.prev = img
        flow = float(np.median(np.linalg.norm(self.tracks[-1] - self.tracks[0], axis=1)))
        if flow < self.min_flow_px:
            self.reason = f"initialising: median flow {flow:.1f} of {self.min_flow_px:.0f} px"
            return None
        if flow < self.retry_flow_px:  # a solve costs ~0.1 s: no retry until the views have changed enough
            return None
        solved = self._solve()
        if solved is None:
            self.retry_flow_px = RETRY_FLOW_GAIN * flow
            self.reason += f"; next try at {self.retry_flow_px:.0f} px of flow"
        return solved

    # --- geometry ------------------------------------------------------------------------------------
    def _rays(self, px: np.ndarray) -> np.ndarray:
        c = self.camera
        return np.column_stack([(px[:, 0] - c.cx) / c.fx, (px[:, 1] - c.cy) / c.fy, np.ones(len(px))])

    def _solve(self) -> Initialisation | None:
        a, b = self.tracks[0], self.tracks[-1]
        E, mask = cv2.findEssentialMat(a, b, self.K, cv2.RANSAC, 0.999, RANSAC_PX)
        if E is None or E.shape != (3, 3):
            self.reason = "initialising: no essential matrix"
            return None
        # distanceThresh: points up to 1e4 baselines away count (the default 50 drops the backdrop)
        n_in, R, t, mask, _ = cv2.recoverPose(E, a, b, self.K, distanceThresh=1e4, mask=mask.copy())
        inl = mask.ravel() > 0
        if n_in < MIN_TRACKS or n_in < MIN_INLIER_FRACTION * len(a):
            self.reason = f"initialising: {n_in} of {len(a)} tracks fit the two-view geometry"
            return None
        P0 = self.K @ np.hstack([np.eye(3), np.zeros((3, 1))])
        P1 = self.K @ np.hstack([R, t])
        X = cv2.triangulatePoints(P0, P1, a[inl].T, b[inl].T)
        X = (X[:3] / X[3]).T
        r0 = X / np.linalg.norm(X, axis=1, keepdims=True)
        c1 = -R.T @ t.ravel()
        r1 = X - c1
        r1 /= np.linalg.norm(r1, axis=1, keepdims=True)
        parallax = float(np.degrees(np.median(np.arccos(np.clip(np.sum(r0 * r1, axis=1), -1.0, 1.0)))))
        if parallax < MIN_PARALLAX_DEG:
            self.reason = f"initialising: median parallax {parallax:.2f} of {MIN_PARALLAX_DEG} deg"
            return None
        front = X[:, 2] > 0
        obs = np.ascontiguousarray(self.tracks[:, inl][:, front])  # solvePnP takes C-ordered rows only
        X = np.ascontiguousarray(X[front])
        rho0 = 1.0 / X[:, 2]
        poses = [np.eye(4)]
        for i in range(1, len(obs)):
            okp, rv, tv = cv2.solvePnP(X, obs[i], self.K, None, flags=cv2.SOLVEPNP_ITERATIVE)
            if not okp:
                self.reason = f"initialising: PnP failed on buffered frame {i}"
                return None
            poses.append(rigid(so3_exp(rv.ravel()), tv.ravel()))
        poses, rho, err = self._adjust(obs, poses, rho0)
        for _ in range(OUTLIER_ROUNDS):  # tracks that slid along an occluding outline: refit without them
            keep = err <= max(OUTLIER_MIN_PX, OUTLIER_MEDIANS * float(np.median(err)))
            if keep.all() or keep.sum() < MIN_TRACKS:
                break
            obs = obs[:, keep]
            poses, rho, err = self._adjust(obs, poses, rho[keep])
        rms = float(np.sqrt(np.mean(err**2)))
        if not np.isfinite(rms) or rms > MAX_RMS_PX or np.any(rho <= 0):
            self.reason = f"initialising: bundle adjustment left {rms:.2f} px"
            return None
        scale = float(np.median(1.0 / rho))
        for p in poses:
            p[:3, 3] /= scale
        points = self._rays(obs[0]) / (rho * scale)[:, None]
        return Initialisation(poses, points, rms, parallax)

    def _adjust(self, obs: np.ndarray, poses: list[np.ndarray], rho: np.ndarray):
        """Bundle adjustment of the poses of frames 1.. and the points' inverse depths on their first-frame rays.

        Levenberg-Marquardt with Huber weights (``HUBER_PX``). A point is X = ray / rho in the first
        frame; its image in frame i is the projection of q = rho (R_i X + t_i) = R_i ray + rho t_i. Pose
        updates multiply on the left, T_i <- exp(omega, v) T_i, so dq = omega x q + rho v. Each point has
        one parameter, so the inverse depths are eliminated by a diagonal Schur complement and only a
        6(n-1)-square system is solved. The scale is left free (the damping keeps the system regular);
        the caller fixes it.
        Returns the poses, the inverse depths and each point's largest reprojection error, px.
        """
        n_f, n_p = len(poses) - 1, obs.shape[1]
        c = self.camera
        rays = self._rays(obs[0])
        fi, pj = (a.ravel() for a in np.indices((n_f, n_p)))  # every point is seen in every frame
        uv = obs[1:][fi, pj]
        rot = np.stack([p[:3, :3] for p in poses[1:]])
        trans = np.stack([p[:3, 3] for p in poses[1:]])
        rho = rho.astype(float).copy()

        def evaluate(rot, trans, rho):
            q = np.einsum("nij,nj->ni", rot[fi], rays[pj]) + trans[fi] * rho[pj, None]
            z = np.where(np.abs(q[:, 2]) < 1e-9, 1e-9, q[:, 2])
            r = np.column_stack([c.fx * q[:, 0] / z + c.cx, c.fy * q[:, 1] / z + c.cy]) - uv
            n = np.linalg.norm(r, axis=1)
            cost = np.where(n <= HUBER_PX, 0.5 * n**2, HUBER_PX * (n - 0.5 * HUBER_PX)).sum()
            return q, r, n, float(cost)

        q, r, n, cost = evaluate(rot, trans, rho)
        lam = 1e-3
        for _ in range(BA_ITERATIONS):
            w = np.where(n <= HUBER_PX, 1.0, HUBER_PX / np.maximum(n, 1e-12))
            z = q[:, 2]
            jq = np.zeros((len(q), 2, 3))                       # d(pixel)/dq
            jq[:, 0, 0] = c.fx / z
            jq[:, 0, 2] = -c.fx * q[:, 0] / z**2
            jq[:, 1, 1] = c.fy / z
            jq[:, 1, 2] = -c.fy * q[:, 1] / z**2
            skew = np.zeros((len(q), 3, 3))                     # dq/domega = -[q]x
            skew[:, 0, 1], skew[:, 0, 2], skew[:, 1, 2] = q[:, 2], -q[:, 1], q[:, 0]
            skew[:, 1, 0], skew[:, 2, 0], skew[:, 2, 1] = -q[:, 2], q[:, 1], -q[:, 0]
            j_pose = np.concatenate([jq @ skew, jq * rho[pj, None, None]], axis=2)  # (N, 2, 6)
            j_rho = np.einsum("nij,nj->ni", jq, trans[fi])                         # (N, 2)
            wj = w[:, None, None] * j_pose
            h_pp = np.zeros((n_f, 6, 6))
            np.add.at(h_pp, fi, np.einsum("nki,nkj->nij", wj, j_pose))
            b_p = np.zeros((n_f, 6))
            np.add.at(b_p, fi, np.einsum("nki,nk->ni", wj, r))
            h_ll = np.bincount(pj, w * np.sum(j_rho**2, axis=1), n_p)
            b_l = np.bincount(pj, w * np.sum(j_rho * r, axis=1), n_p)
            h_pl = np.zeros((n_f, n_p, 6))
            h_pl[fi, pj] = np.einsum("nki,nk->ni", wj, j_rho)   # one observation per (frame, point)
            h_pl = h_pl.transpose(0, 2, 1).reshape(6 * n_f, n_p)
            big = np.zeros((6 * n_f, 6 * n_f))
            for k in range(n_f):
                big[6 * k:6 * k + 6, 6 * k:6 * k + 6] = h_pp[k]
            while True:
                h_ll_d = h_ll * (1.0 + lam) + 1e-12
                schur = big + lam * np.diag(np.diag(big)) - (h_pl / h_ll_d) @ h_pl.T
                try:
                    d_pose = np.linalg.solve(schur + 1e-12 * np.eye(6 * n_f),
                                             -b_p.ravel() + (h_pl / h_ll_d) @ b_l)
                except np.linalg.LinAlgError:
                    d_pose = None
                if d_pose is not None:
                    d_rho = (-b_l - h_pl.T @ d_pose) / h_ll_d
                    step = d_pose.reshape(n_f, 6)
                    exp_w = so3_exp(step[:, :3])
                    new_rot = exp_w @ rot
                    new_trans = np.einsum("nij,nj->ni", exp_w, trans) + step[:, 3:]
                    new = evaluate(new_rot, new_trans, rho + d_rho)
                    if new[3] < cost:
                        break
                lam *= 4.0
                if lam > 1e8:
                    break
            if d_pose is None or new[3] >= cost:
                break
            decrease = (cost - new[3]) / max(cost, 1e-12)
            rot, trans, rho = new_rot, new_trans, rho + d_rho
            q, r, n, cost = new
            lam = max(lam / 3.0, 1e-7)
            if decrease < 1e-7:
                break
        worst = np.zeros(n_p)
        np.maximum.at(worst, pj, n)
        return [np.eye(4)] + [rigid(r, t) for r, t in zip(rot, trans)], rho, worst
