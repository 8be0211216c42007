"""A keyframe's semi-dense inverse depth map with per-pixel variance (LSD-SLAM's DepthMap).

Inverse depths are in the keyframe's own units: monocular and kinematic maps are both rescaled to
mean inverse depth 1 when a keyframe is made, and the keyframe's Sim(3) scale carries the unit
(metric in kinematic mode). Everything is vectorised over pixels.
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from eyeinhand.slam.frame import Frame, interpolate_fast
from eyeinhand.slam.tracker import depth_edges

# LSD-SLAM's constants (settings.h), in units of a mean-1 inverse depth map.
MAX_VAR = 0.25                  # 0.5^2
VAR_RANDOM_INIT_INITIAL = 0.125
VALIDITY_COUNTER_INC = 5
VALIDITY_COUNTER_DEC = 5
VALIDITY_COUNTER_INITIAL_OBSERVE = 5
VALIDITY_COUNTER_MAX = 5.0
VALIDITY_COUNTER_MAX_VARIABLE = 250.0
VAL_SUM_MIN_FOR_CREATE = 30
VAL_SUM_MIN_FOR_KEEP = 24
VAL_SUM_MIN_FOR_UNBLACKLIST = 100
MIN_BLACKLIST = -1
SUCC_VAR_INC_FAC = 1.01
FAIL_VAR_INC_FAC = 1.1
MAX_ERROR_STEREO = 1300.0
MIN_DISTANCE_ERROR_STEREO = 1.5
MAX_SAMPLE_RESIDUAL_STEREO = 8.0  # grey levels; occlusion test on each descriptor sample (our addition) ...
SAMPLE_RESIDUAL_GRAD_FAC = 0.25    # ... plus this times the sample's gradient along the line (interpolation error)
MAX_EPL_LENGTH_CROP = 30
MIN_EPL_LENGTH_CROP = 3
MIN_EPL_LENGTH_SQUARED = 1.0
MIN_EPL_GRAD_SQUARED = 4.0
MIN_EPL_ANGLE_SQUARED = 0.3 * 0.3
MAX_IDEPTH = 20.0               # 1 / MIN_DEPTH (0.05)
REG_DIST_VAR = 0.075 * 0.075
STEREO_EPL_VAR_FAC = 2.0
MAX_DIFF_CONSTANT = 40.0        # LSD-SLAM's propagation grey tolerance (the default of ``prop_max_diff``)
MAX_DIFF_GRAD_MULT = 0.5
SHIFTED_WINDOW_GAIN = 0.5       # shifted windows (our addition): SSD factor a shifted window must beat
FILL_MAX_IDEPTH_RATIO = 1.25    # edge-aware hole filling (our addition): neighbours must agree within this
FILL_MAX_GREY_DIFF = 12.0       # edge-aware hole filling: only neighbours within this many grey levels count
SUPPORT_FAIL_COST = 2           # support counter (our addition): a failed observation of a hypothesis costs this


@dataclass
class StereoResult:
    """Per-candidate line-stereo output: success mask, inverse depth, variance, error code (0 = ok)."""

    ok: np.ndarray
    idepth: np.ndarray
    var: np.ndarray
    code: np.ndarray  # 0 ok, -1 out of image/geometry, -2 ambiguous, -3 error too large, -5 occlusion test


class DepthMap:
    """Inverse depth, variance, validity and blacklist per pixel of one keyframe."""

    def __init__(self, keyframe: Frame, min_use_grad: float, pixel_noise: float, border_px: int = 4,
                 subpixel: bool = True, smoothing: float = 1.0, edge_aware_fill: bool = False,
                 shifted_windows: bool = False, fill: bool = True, prop_max_diff: float = MAX_DIFF_CONSTANT):
        self.keyframe = keyframe
        h, w = keyframe.images[0].shape
        self.shape = (h, w)
        self.min_use_grad = float(min_use_grad)
        self.var_i = float(pixel_noise) ** 2
        self.border = int(border_px)
        self.subpixel = subpixel
        self.reg_dist_var = REG_DIST_VAR * smoothing
        self.edge_aware_fill = edge_aware_fill
        self.shifted_windows = shifted_windows
        self.fill = fill
        self.prop_max_diff = float(prop_max_diff)
        self.valid = np.zeros((h, w), bool)
        self.idepth = np.zeros((h, w), np.float64)
        self.var = np.zeros((h, w), np.float64)
        self.validity = np.zeros((h, w), np.float64)
        self.blacklist = np.zeros((h, w), np.int32)
        # support (our addition): consistent stereo observations of the current hypothesis minus failed ones
        # (inconsistent, ambiguous or occlusion-test failures); 0 for random starts, filled and unconfirmed pixels
        self.support = np.zeros((h, w), np.int32)
        self.idepth_s = np.zeros((h, w), np.float64)
        self.var_s = np.zeros((h, w), np.float64)
        self.valid_s = np.zeros((h, w), bool)
        # random-start hypotheses not yet confirmed by a stereo match: searched over the full range
        self.unobserved = np.zeros((h, w), bool)
        mg = keyframe.max_grad
        self.max_validity = VALIDITY_COUNTER_MAX + VALIDITY_COUNTER_MAX_VARIABLE * mg / 255.0
        inner = np.zeros((h, w), bool)
        b = self.border
        inner[b:h - b, b:w - b] = True
        self.usable = (mg >= self.min_use_grad) & inner
        self.version = 0

    # --- initialisation ------------------------------------------------------------------------
    def initialize_random(self, rng: np.random.Generator) -> None:
        """LSD's random start: usable pixels get inverse depth U(0.5, 1.5), variance 0.125, validity 20.

        Unlike LSD-SLAM, these guesses are marked ``unobserved``: until a line-stereo match confirms
        them, :meth:`update` searches their whole inverse-depth range instead of guess +- 2 sigma (a
        plant 3x nearer than its backdrop lies outside every random guess's +- 2 sigma segment), and
        the first successful match replaces the guess instead of being fused with it.
        """
        m = self.usable
        self.valid = m.copy()
        self.unobserved = m.copy()
        self.idepth = np.where(m, rng.uniform(0.5, 1.5, self.shape), 0.0)
        self.var = np.where(m, VAR_RANDOM_INIT_INITIAL, 0.0)
        self.validity = np.where(m, 20.0, 0.0)
        self.regularize(remove_occlusions=False, validity_th=VAL_SUM_MIN_FOR_KEEP)

    def initialize_from(self, idepth: np.ndarray, var: np.ndarray, valid: np.ndarray) -> None:
        """Start from a given inverse depth map (e.g. for tests)."""
        self.valid = valid & self.usable
        self.idepth = np.where(self.valid, idepth, 0.0)
        self.var = np.where(self.valid, var, 0.0)
        self.validity = np.where(self.valid, 20.0, 0.0)
        self.regularize(remove_occlusions=False, validity_th=0)

    # --- line stereo -----------------------------------------------------------------------------
    def line_stereo(self, frame: Frame, pose_fk: np.ndarray, ys: np.ndarray, xs: np.ndarray,
                    min_idepth: np.ndarray, prior_idepth: np.ndarray, max_idepth: np.ndarray,
                    track_residual: float = 0.0) -> StereoResult:
        """Search the epipolar line in ``frame`` for keyframe pixels (xs, ys).

        ``pose_fk`` maps keyframe coordinates to frame coordinates (keyframe units). Returns inverse
        depths in keyframe units with LSD-SLAM's observation variance.
        """
        n = len(xs)
        cam = self.keyframe.camera
        fx, fy, cx, cy = cam.fx, cam.fy, cam.cx, cam.cy
        h, w = self.shape
        kimg = self.keyframe.images[0]
        fimg = frame.images[0]
        gxk, gyk = self.keyframe.grads[0]
        code = np.zeros(n, np.int8)
        r, t = pose_fk[:3, :3], pose_fk[:3, 3]
        tc = -r.T @ t  # frame camera centre in keyframe coordinates
        xf, yf = xs.astype(np.float64), ys.astype(np.float64)
        # epipolar direction in the keyframe and the gradient tests
        epx = -fx * tc[0] + tc[2] * (xf - cx)
        epy = -fy * tc[1] + tc[2] * (yf - cy)
        ep2 = epx * epx + epy * epy
        gx = 2.0 * gxk[ys, xs].astype(np.float64)  # full central differences
        gy = 2.0 * gyk[ys, xs].astype(np.float64)
        g2 = gx * gx + gy * gy
        gdot = gx * epx + gy * epy
        with np.errstate(divide="ignore", invalid="ignore"):
            epl_grad2 = gdot * gdot / ep2
            angle2 = epl_grad2 / g2
        geo_ok = ((ep2 >= MIN_EPL_LENGTH_SQUARED) & (epl_grad2 >= MIN_EPL_GRAD_SQUARED)
                  & (angle2 >= MIN_EPL_ANGLE_SQUARED))
        code[~geo_ok] = -1
        norm = np.sqrt(np.maximum(ep2, 1e-12))
        epxn, epyn = epx / norm, epy / norm
        q = np.stack([(xf - cx) / fx, (yf - cy) / fy, np.ones(n)], axis=1)
        rq = q @ r.T
        # rescale factor z_frame / z_keyframe of the point at the prior inverse depth d: the point q / d lands at
        # depth (R q)_z / d + t_z, so the ratio is (R q)_z + t_z d (LSD-SLAM: pReal[2] * prior_idepth)
        rho = rq[:, 2] + t[2] * prior_idepth
        code[(code == 0) & ~((rho > 0.7) & (rho < 1.4))] = -1
        # end points of the search segment
        zf = rq[:, 2] + t[2] * min_idepth
        zc = rq[:, 2] + t[2] * max_idepth
        code[(code == 0) & ((zf <= 1e-6) | (zc <= 1e-6))] = -1
        zf = np.where(zf > 1e-6, zf, 1.0)
        zc = np.where(zc > 1e-6, zc, 1.0)
        far_u = fx * (rq[:, 0] + t[0] * min_idepth) / zf + cx
        far_v = fy * (rq[:, 1] + t[1] * min_idepth) / zf + cy
        close_u = fx * (rq[:, 0] + t[0] * max_idepth) / zc + cx
        close_v = fy * (rq[:, 1] + t[1] * max_idepth) / zc + cy
        lx, ly = close_u - far_u, close_v - far_v
        length = np.sqrt(lx * lx + ly * ly)
        short = length < 1e-6
        incx = np.where(short, epxn, lx / np.maximum(length, 1e-6))
        incy = np.where(short, epyn, ly / np.maximum(length, 1e-6))
        # crop: at most 30 px from the far end, at least 3 px (extended both ways)
        length = np.minimum(length, MAX_EPL_LENGTH_CROP)
        ext = np.maximum(MIN_EPL_LENGTH_CROP - length, 0.0) * 0.5
        far_u -= incx * ext
        far_v -= incy * ext
        length = np.maximum(length, MIN_EPL_LENGTH_CROP)
        # keyframe descriptor: 5 samples along the epipolar direction, spacing rho; with shifted windows also
        # the two descriptors that end at the pixel (samples -4..0 and 0..4)
        rho_c = np.clip(rho, 0.7, 1.4)
        n_steps = np.floor(length + 1e-6).astype(int) + 1
        shifts = (0, -2, 2) if self.shifted_windows else (0,)
        todo = np.nonzero(code == 0)[0]  # only pixels that passed the geometric tests are matched
        cands = self._match_windows(kimg, fimg, xf[todo], yf[todo], epxn[todo], epyn[todo], rho_c[todo], shifts,
                                    far_u[todo], far_v[todo], incx[todo], incy[todo], length[todo], n_steps[todo])
        best = cands[0]
        for cand in cands[1:]:
            # a shifted window replaces the centred one where both pass the tests and it matches clearly
            # better (a centred descriptor that straddles an occluding outline matches the outline's
            # disparity: edge fattening; the window on the pixel's own side does not). Where only a
            # shifted window passes, nothing is rescued: such matches were found less accurate.
            better = cand["ok"] & best["ok"] & (cand["err"] < SHIFTED_WINDOW_GAIN * best["err"])
            for key in best:
                best[key] = np.where(better, cand[key], best[key])
        code[todo] = best["code"]
        best_pos, did_sub, grad_along = np.zeros(n), np.zeros(n, bool), np.zeros(n)
        best_pos[todo], did_sub[todo], grad_along[todo] = best["pos"], best["sub"], best["grad_along"]
        mu = far_u + incx * best_pos
        mv = far_v + incy * best_pos
        x_dom = np.abs(incx) >= np.abs(incy)
        xr = (mu - cx) / fx
        yr = (mv - cy) / fy
        with np.errstate(divide="ignore", invalid="ignore"):
            den_x = xr * t[2] - t[0]
            den_y = yr * t[2] - t[1]
            d_x = (rq[:, 0] - xr * rq[:, 2]) / den_x
            d_y = (rq[:, 1] - yr * rq[:, 2]) / den_y
            a_x = incx / fx * (rq[:, 0] * t[2] - rq[:, 2] * t[0]) / (den_x * den_x)
            a_y = incy / fy * (rq[:, 1] * t[2] - rq[:, 2] * t[1]) / (den_y * den_y)
        idepth = np.where(x_dom, d_x, d_y)
        alpha = np.where(x_dom, a_x, a_y)
        track_fac = 0.25 * (1.0 + track_residual)
        with np.errstate(divide="ignore", invalid="ignore"):
            geo = track_fac * track_fac / angle2  # |g|^2 / (g . e)^2 with e the unit epipolar direction
            photo = 4.0 * self.var_i / (grad_along + 1e-6)
        var = alpha * alpha * (np.where(did_sub, 0.05, 0.5) * rho_c * rho_c + geo + photo)
        bad = ~np.isfinite(idepth) | ~np.isfinite(var) | (idepth < -1e-3 * MAX_IDEPTH)
        code[(code == 0) & bad] = -1
        ok = code == 0
        return StereoResult(ok, np.where(ok, idepth, 0.0), np.where(ok, var, 0.0), code)

    def _match_windows(self, kimg, fimg, xf, yf, epxn, epyn, rho_c, shifts, far_u, far_v, incx, incy, length,
                       n_steps) -> list[dict]:
        """Search the 5-sample descriptors whose centres lie ``shifts`` samples from the pixel; one dict per shift.

        The descriptor shifted by s holds the keyframe samples at (s - 2 .. s + 2) x rho along the epipolar
        direction and is sought with its centre at ``far + inc (s + pos)``; the returned ``pos`` (px from
        ``far``) is then the pixel's own position on the segment. One set of keyframe samples and, per
        segment, one set of frame samples serve every shift. Codes: 0 ok, -1, -2, -3, -5 as in
        :class:`StereoResult`.
        """
        n = len(xf)
        reach = 2 + max(abs(s) for s in shifts)
        offsets = np.arange(-reach, reach + 1, dtype=np.float64)
        kdesc = interpolate_fast(kimg, xf[:, None] + epxn[:, None] * rho_c[:, None] * offsets,
                                 yf[:, None] + epyn[:, None] * rho_c[:, None] * offsets).astype(np.float64)
        descs = [kdesc[:, reach + s - 2:reach + s + 3] for s in shifts]
        found = [(np.zeros(n), np.full(n, np.inf), np.full(n, np.inf), np.zeros(n, bool)) for _ in shifts]
        # search, bucketed by segment length so short (converged) segments cost few samples
        lo_steps = 0
        for steps in (4, 8, 16, MAX_EPL_LENGTH_CROP + 1):
            sel = np.nonzero((n_steps > lo_steps) & (n_steps <= steps))[0]
            lo_steps = steps
            if not len(sel):
                continue
            kk = np.arange(-reach, steps + reach, dtype=np.float32)  # sample m lies kk[m] px from far
            pu = far_u[sel, None].astype(np.float32) + incx[sel, None].astype(np.float32) * kk
            pv = far_v[sel, None].astype(np.float32) + incy[sel, None].astype(np.float32) * kk
            h, w = self.shape
            inside = (pu >= 2.0) & (pv >= 2.0) & (pu <= w - 3.0) & (pv <= h - 3.0)
            samples = interpolate_fast(fimg, pu, pv)
            for (best_pos, best_err, second_err, did_sub), s, desc in zip(found, shifts, descs):
                out = self._search(samples, inside, reach + s - 2, desc[sel], steps, length[sel])
                best_pos[sel], best_err[sel], second_err[sel], did_sub[sel] = out
        k5 = np.arange(-2, 3, dtype=np.float64)
        results = []
        for (best_pos, best_err, second_err, did_sub), s, desc in zip(found, shifts, descs):
            code = np.where(np.isfinite(best_err), 0, -1).astype(np.int8)
            code[(code == 0) & (best_err > 4.0 * MAX_ERROR_STEREO)] = -3
            code[(code == 0) & (MIN_DISTANCE_ERROR_STEREO * best_err > second_err)] = -2
            grad_along = np.sum(np.diff(desc, axis=1) ** 2, 1) / (rho_c * rho_c)
            code[(code == 0) & (best_err > MAX_ERROR_STEREO + np.sqrt(grad_along) * 20.0)] = -3
            # occlusion test (not in LSD-SLAM): at the match, every one of the 5 samples must agree with the
            # keyframe's within MAX_SAMPLE_RESIDUAL_STEREO. A descriptor that straddles a depth edge matches the
            # edge (the occluder's disparity) with its far-side samples landing on other background texture:
            # the SSD can stay small while those samples disagree. Such pixels get no observation (code -5).
            cu = far_u + incx * (best_pos + s)
            cv_ = far_v + incy * (best_pos + s)
            m_res = interpolate_fast(fimg, cu[:, None] + incx[:, None] * k5, cv_[:, None] + incy[:, None] * k5) - desc
            tol = MAX_SAMPLE_RESIDUAL_STEREO + SAMPLE_RESIDUAL_GRAD_FAC * np.abs(np.gradient(desc, axis=1))
            code[(code == 0) & (np.abs(m_res) > tol).any(axis=1)] = -5
            results.append({"ok": code == 0, "err": best_err, "code": code, "pos": best_pos, "sub": did_sub,
                            "grad_along": grad_along})
        return results

    def _search(self, samples, inside, base, desc, steps, length):
        """SSD of the 5-sample descriptor at 1 px steps along each segment; best, second best, sub-pixel.

        ``samples`` (n, M) are the frame's grey values along each segment, ``inside`` whether they lie within
        the image border; the window of centre position c covers samples ``base + c .. base + c + 4``.
        """
        n = len(desc)
        desc = desc.astype(np.float32)
        diff = samples[:, base:base + steps] - desc[:, :1]
        ssd = diff * diff
        for j in range(1, 5):
            diff = np.subtract(samples[:, base + j:base + j + steps], desc[:, j:j + 1], out=diff)
            ssd += diff * diff
        # the image is convex, so a window lies inside if its first and last samples do
        centres = np.arange(steps)
        allowed = inside[:, base:base + steps] & inside[:, base + 4:base + 4 + steps]
        allowed &= centres[None, :] <= length[:, None] + 1e-6
        ssd_m = np.where(allowed, ssd, np.float32(np.inf))
        best = np.argmin(ssd_m, axis=1)
        rows = np.arange(n)
        best_err = ssd_m[rows, best].astype(np.float64)
        for k in (-1, 0, 1):  # the second best lies at least 2 steps from the best
            ssd[rows, np.clip(best + k, 0, steps - 1)] = np.inf
        second_err = np.where(allowed, ssd, np.float32(np.inf)).min(axis=1).astype(np.float64)
        best_pos = best.astype(np.float64)
        did_sub = np.zeros(n, bool)
        if self.subpixel and n:
            # the SSD is exactly quadratic between two neighbouring samples (linear interpolation)
            # the windows at best - 1, best and best + 1 (those beyond the segment are never used below)
            cols = np.clip(base + best[:, None] - 1 + np.arange(7), 0, samples.shape[1] - 1)
            slab = np.take_along_axis(samples, cols, 1).astype(np.float64)
            w_prev, w_this, w_next = slab[:, 0:5], slab[:, 1:6], slab[:, 2:7]
            d64 = desc.astype(np.float64)
            r_this, r_prev = w_this - d64, w_prev - d64
            b_pre, b_post = w_this - w_prev, w_next - w_this
            g_pre_pre = np.sum(r_prev * b_pre, 1)    # dE/ds at best-1, towards best (x 1/2)
            g_pre_this = np.sum(r_this * b_pre, 1)   # dE/ds at best, from the left
            g_post_this = np.sum(r_this * b_post, 1)
            g_post_post = np.sum((w_next - d64) * b_post, 1)
            has_prev = best >= 1
            nxt = np.clip(best + 1, 0, steps - 1)
            has_next = (best + 1 < steps) & allowed[rows, nxt]
            left = has_prev & (g_pre_pre < 0) & (g_pre_this > 0)
            right = has_next & (g_post_this < 0) & (g_post_post > 0)
            with np.errstate(divide="ignore", invalid="ignore"):
                s_left = g_pre_pre / (g_pre_pre - g_pre_this)
                s_right = g_post_this / (g_post_this - g_post_post)
            e_left = np.where(left, np.sum((r_prev + s_left[:, None] * b_pre) ** 2, 1), np.inf)
            e_right = np.where(right, np.sum((r_this + s_right[:, None] * b_post) ** 2, 1), np.inf)
            use_left = left & (e_left <= e_right) & (e_left < best_err)
            use_right = right & ~use_left & (e_right < best_err)
            best_pos = np.where(use_left, best - 1 + s_left, np.where(use_right, best + s_right, best_pos))
            best_err = np.where(use_left, e_left, np.where(use_right, e_right, best_err))
            did_sub = use_left | use_right
        return best_pos, best_err, second_err, did_sub

    # --- one mapping update from a tracked frame ---------------------------------------------------
    def update(self, frame: Frame, pose_fk: np.ndarray, track_residual: float = 0.0) -> dict:
        """Observe depth along epipolar lines in ``frame``, fuse, fill holes and regularise."""
        cand = self.usable & ((self.valid) | (self.blacklist >= MIN_BLACKLIST))
        ys, xs = np.nonzero(cand)
        is_valid = self.valid[ys, xs]
        d_s = self.idepth_s[ys, xs]
        sv = np.sqrt(np.maximum(self.var_s[ys, xs], 0.0))
        use_s = is_valid & self.valid_s[ys, xs]
        prior = np.where(use_s, d_s, np.where(is_valid, self.idepth[ys, xs], 1.0))
        sv = np.where(use_s, sv, np.sqrt(np.maximum(self.var[ys, xs], 0.0)))
        guess = is_valid & self.unobserved[ys, xs]  # random starts: searched like new pixels
        ranged = is_valid & ~guess
        prior = np.where(guess, 1.0, prior)
        lo = np.where(ranged, np.maximum(prior - STEREO_EPL_VAR_FAC * sv, 0.0), 0.0)
        hi = np.where(ranged, np.minimum(prior + STEREO_EPL_VAR_FAC * sv, MAX_IDEPTH), MAX_IDEPTH)
        prior = np.clip(prior, 1e-3, MAX_IDEPTH)
        res = self.line_stereo(frame, pose_fk, ys, xs, lo, prior, hi, track_residual)
        stats = {"candidates": len(xs), "stereo_ok": int(res.ok.sum())}
        # new hypotheses for invalid pixels
        new = ~is_valid & res.ok & (res.var <= MAX_VAR) & (res.idepth > 0)
        ny, nx = ys[new], xs[new]
        self.valid[ny, nx] = True
        self.idepth[ny, nx] = res.idepth[new]
        self.var[ny, nx] = res.var[new]
        self.validity[ny, nx] = VALIDITY_COUNTER_INITIAL_OBSERVE
        self.support[ny, nx] = 1
        self.unobserved[ny, nx] = False
        # a confirmed random start: the match replaces the guess (its validity counter stays)
        conf = guess & res.ok & (res.var <= MAX_VAR) & (res.idepth > 0)
        gy_, gx_ = ys[conf], xs[conf]
        self.idepth[gy_, gx_] = res.idepth[conf]
        self.var[gy_, gx_] = res.var[conf]
        self.unobserved[gy_, gx_] = False
        self.support[gy_, gx_] = 1
        # failed searches leave a guess as it is; the rest is LSD's update of ranged hypotheses
        fail_create = ~is_valid & ((res.code == -2) | (res.code == -3) | (res.code == -5))
        self.blacklist[ys[fail_create], xs[fail_create]] -= 1
        # ambiguous matches, and matches failing the occlusion test, of existing hypotheses lose validity
        # and gain variance (LSD-SLAM's -2 handling): a hypothesis whose +-2 sigma segment holds no
        # consistent match eventually dies and is searched afresh over the full range
        amb = ranged & ((res.code == -2) | (res.code == -5))
        ay, ax = ys[amb], xs[amb]
        self.validity[ay, ax] = np.maximum(self.validity[ay, ax] - VALIDITY_COUNTER_DEC, 0.0)
        self.var[ay, ax] *= FAIL_VAR_INC_FAC
        self.support[ay, ax] -= SUPPORT_FAIL_COST
        gone = self.var[ay, ax] > MAX_VAR
        self.valid[ay[gone], ax[gone]] = False
        self.blacklist[ay[gone], ax[gone]] -= 1
        # EKF fusion, or a variance increase if inconsistent
        obs = ranged & res.ok
        oy, ox = ys[obs], xs[obs]
        d_obs, v_obs = res.idepth[obs], res.var[obs]
        sm = self.valid_s[oy, ox]
        diff = d_obs - np.where(sm, self.idepth_s[oy, ox], self.idepth[oy, ox])
        incons = diff * diff > v_obs + np.where(sm, self.var_s[oy, ox], self.var[oy, ox])
        iy, ix = oy[incons], ox[incons]
        self.var[iy, ix] *= FAIL_VAR_INC_FAC
        self.support[iy, ix] -= SUPPORT_FAIL_COST
        self.valid[iy[self.var[iy, ix] > MAX_VAR], ix[self.var[iy, ix] > MAX_VAR]] = False
        cons = ~incons
        cy_, cx_ = oy[cons], ox[cons]
        vp = self.var[cy_, cx_] * SUCC_VAR_INC_FAC
        wgt = v_obs[cons] / (v_obs[cons] + vp)
        self.idepth[cy_, cx_] = np.maximum((1.0 - wgt) * d_obs[cons] + wgt * self.idepth[cy_, cx_], 1e-6)
        self.var[cy_, cx_] = np.minimum(self.var[cy_, cx_], wgt * vp)
        self.support[cy_, cx_] += 1
        self.validity[cy_, cx_] = np.minimum(self.validity[cy_, cx_] + VALIDITY_COUNTER_INC,
                                             self.max_validity[cy_, cx_])
        stats.update(created=int(new.sum()), fused=int(cons.sum()), inconsistent=int(incons.sum()))
        self.fill_holes()
        self.regularize(remove_occlusions=False, validity_th=VAL_SUM_MIN_FOR_KEEP)
        self.version += 1
        return stats

    # --- regularisation and hole filling -------------------------------------------------------------
    def fill_holes(self) -> None:
        """Invalid usable pixels with enough valid neighbours get their inverse-variance mean.

        LSD-SLAM fills from every valid pixel of the 5x5 window. With ``edge_aware_fill`` only
        neighbours of similar keyframe intensity count (a cross-bilateral fill: a leaf pixel does not
        take the backdrop's depth across the leaf's outline), and those more certain than a random
        start (variance < VAR_RANDOM_INIT_INITIAL) must agree within FILL_MAX_IDEPTH_RATIO (testing
        random-start hypotheses too stops the monocular map from converging). Does nothing when the map
        was made with ``fill=False``.
        """
        if not self.fill:
            return
        if self.edge_aware_fill:
            self._fill_holes_edge_aware()
            return
        v = self.valid
        val = np.where(v, self.validity, 0.0).astype(np.float32)
        val_sum = cv2.boxFilter(val, -1, (5, 5), normalize=False, borderType=cv2.BORDER_CONSTANT)
        iv = np.where(v, 1.0 / np.maximum(self.var, 1e-12), 0.0).astype(np.float32)
        div = cv2.boxFilter((iv * np.where(v, self.idepth, 0.0)).astype(np.float32), -1, (5, 5), normalize=False,
                            borderType=cv2.BORDER_CONSTANT)
        ivs = cv2.boxFilter(iv, -1, (5, 5), normalize=False, borderType=cv2.BORDER_CONSTANT)
        th = np.where(self.blacklist < MIN_BLACKLIST, VAL_SUM_MIN_FOR_UNBLACKLIST, VAL_SUM_MIN_FOR_CREATE)
        fill = ~v & self.usable & (val_sum > th) & (ivs > 0)
        self._set_filled(fill, div, ivs)

    def _fill_holes_edge_aware(self) -> None:
        rad = 2
        h, w = self.shape
        v = self.valid
        val = np.where(v, self.validity, 0.0).astype(np.float32)
        th = np.where(self.blacklist < MIN_BLACKLIST, VAL_SUM_MIN_FOR_UNBLACKLIST, VAL_SUM_MIN_FOR_CREATE)
        # the full 5x5 validity sum bounds the similar-grey one: only those holes are examined further
        val_all = cv2.boxFilter(val, -1, (5, 5), normalize=False, borderType=cv2.BORDER_CONSTANT)
        ys, xs = np.nonzero(~v & self.usable & (val_all > th))
        if len(ys) == 0:
            return
        wp = w + 2 * rad
        flat = (ys + rad) * wp + (xs + rad)
        pad = ((rad, rad), (rad, rad))
        pv = np.pad(v, pad).ravel()
        pd = np.pad(np.where(v, self.idepth, 0.0), pad).ravel()
        piv = np.pad(np.where(v, 1.0 / np.maximum(self.var, 1e-12), 0.0), pad).ravel()
        psure = np.pad(v & (self.var < VAR_RANDOM_INIT_INITIAL), pad).ravel()
        pval = np.pad(val, pad).ravel()
        pg = np.pad(self.keyframe.images[0], pad, mode="edge").ravel()
        g0 = pg[flat]
        n = len(flat)
        val_sum, div, ivs = np.zeros(n), np.zeros(n), np.zeros(n)
        hi, lo = np.zeros(n), np.full(n, np.inf)
        for dy in range(-rad, rad + 1):
            for dx in range(-rad, rad + 1):
                k = flat + dy * wp + dx
                m = pv[k] & (np.abs(pg[k] - g0) <= FILL_MAX_GREY_DIFF)
                d = pd[k]
                val_sum += np.where(m, pval[k], 0.0)
                div += np.where(m, piv[k] * d, 0.0)
                ivs += np.where(m, piv[k], 0.0)
                sure = m & psure[k]  # the agreement test: hypotheses more certain than a random start
                hi = np.where(sure & (d > hi), d, hi)
                lo = np.where(sure & (d < lo), d, lo)
        ok = (val_sum > th[ys, xs]) & (ivs > 0) & (~np.isfinite(lo) | (hi <= FILL_MAX_IDEPTH_RATIO * lo))
        fill = np.zeros(self.shape, bool)
        fill[ys[ok], xs[ok]] = True
        full_div = np.zeros(self.shape)
        full_ivs = np.ones(self.shape)
        full_div[ys[ok], xs[ok]] = div[ok]
        full_ivs[ys[ok], xs[ok]] = ivs[ok]
        self._set_filled(fill, full_div, full_ivs)

    def _set_filled(self, fill: np.ndarray, div: np.ndarray, ivs: np.ndarray) -> None:
        self.idepth[fill] = div[fill] / ivs[fill]
        self.var[fill] = VAR_RANDOM_INIT_INITIAL
        self.validity[fill] = 0.0
        self.support[fill] = 0
        self.valid[fill] = True
        self.unobserved[fill] = False

    def regularize(self, remove_occlusions: bool, validity_th: float) -> None:
        """Radius-2 smoothing over consistent neighbours; drop pixels without enough consistent support.

        Writes the smoothed map used for tracking (``idepth_s``, ``var_s``, ``valid_s``). With
        ``remove_occlusions`` (on keyframe creation) unsupported pixels are also invalidated in the map.
        """
        rad = 2
        h, w = self.shape
        v = self.valid
        ys, xs = np.nonzero(v)
        wp = w + 2 * rad
        flat = (ys + rad) * wp + (xs + rad)
        pd = np.zeros((h + 2 * rad) * wp, np.float32)
        pv = np.full((h + 2 * rad) * wp, np.inf, np.float32)
        pval = np.zeros((h + 2 * rad) * wp, np.float32)
        pd[flat] = self.idepth[ys, xs]
        pv[flat] = self.var[ys, xs]
        pval[flat] = self.validity[ys, xs]
        d0, v0 = pd[flat], pv[flat]
        wsum = np.zeros(len(flat), np.float32)
        dsum = np.zeros(len(flat), np.float32)
        val_sum = np.zeros(len(flat), np.float32)
        for dy in range(-rad, rad + 1):
            for dx in range(-rad, rad + 1):
                k = flat + dy * wp + dx
                dn, vn = pd[k], pv[k]
                diff = dn - d0
                cons = diff * diff <= vn + v0  # false for invalid neighbours (vn = inf)
                wt = np.where(cons, 1.0 / (vn + (dy * dy + dx * dx) * self.reg_dist_var), 0.0)
                wsum += wt
                dsum += wt * dn
                val_sum += np.where(cons, pval[k], 0.0)
        ok = (val_sum >= validity_th) & (wsum > 0)
        keep = np.zeros(self.shape, bool)
        keep[ys[ok], xs[ok]] = True
        self.idepth_s = np.zeros(self.shape)
        self.var_s = np.zeros(self.shape)
        self.idepth_s[ys[ok], xs[ok]] = dsum[ok] / wsum[ok]
        self.var_s[ys[ok], xs[ok]] = 1.0 / wsum[ok]
        self.valid_s = keep
        if remove_occlusions:
            dropped = v & ~keep
            self.valid[dropped] = False
            self.blacklist[dropped] -= 1

    # --- keyframe change ---------------------------------------------------------------------------------
    def propagate_to(self, new_keyframe: Frame, pose_new_old: np.ndarray) -> tuple[DepthMap, float]:
        """Forward-warp this map into ``new_keyframe`` and rescale it to mean inverse depth 1.

        Returns the new map and the factor mu (mean inverse depth before rescaling, in this map's units):
        the new keyframe's Sim(3) scale is this keyframe's scale divided by mu.
        """
        new = DepthMap(new_keyframe, self.min_use_grad, self.var_i**0.5, self.border, self.subpixel,
                       self.reg_dist_var / REG_DIST_VAR, self.edge_aware_fill, self.shifted_windows, self.fill,
                       self.prop_max_diff)
        cam = self.keyframe.camera
        h, w = self.shape
        ys, xs = np.nonzero(self.valid)
        d = self.idepth[ys, xs]
        ok = d > 1e-6
        ys, xs, d = ys[ok], xs[ok], d[ok]
        p = np.stack([(xs - cam.cx) / cam.fx / d, (ys - cam.cy) / cam.fy / d, 1.0 / d], 1)
        p = p @ pose_new_old[:3, :3].T + pose_new_old[:3, 3]
        z = p[:, 2]
        front = z > 1e-6
        zs = np.where(front, z, 1.0)
        u = cam.fx * p[:, 0] / zs + cam.cx
        v = cam.fy * p[:, 1] / zs + cam.cy
        ui, vi = np.rint(u).astype(int), np.rint(v).astype(int)
        b = self.border
        inside = front & (ui >= b) & (vi >= b) & (ui < w - b) & (vi < h - b)
        d_new = 1.0 / zs
        # photometric consistency of the warp (drops occluded / moved points), as LSD-SLAM: the squared grey
        # difference at the warped position must stay below C^2 + (0.5 |grad|)^2 (half-difference gradient)
        old_col = self.keyframe.images[0][ys, xs]
        s3 = interpolate_fast(new_keyframe.stacked(0), u, v).astype(np.float64)
        new_col, grad = s3[:, 0], np.hypot(s3[:, 1], s3[:, 2])
        photo_ok = (new_col - old_col) ** 2 < self.prop_max_diff**2 + (MAX_DIFF_GRAD_MULT * grad) ** 2
        keep = inside & photo_ok
        ui, vi, d_new = ui[keep], vi[keep], d_new[keep]
        var_new = self.var[ys[keep], xs[keep]] * (d_new / d[keep]) ** 4
        validity = self.validity[ys[keep], xs[keep]]
        support = self.support[ys[keep], xs[keep]]
        unobserved = self.unobserved[ys[keep], xs[keep]]
        # collisions: nearest wins (assign in order of increasing inverse depth)
        order = np.argsort(d_new)
        ui, vi, d_new, var_new, validity = ui[order], vi[order], d_new[order], var_new[order], validity[order]
        new.idepth[vi, ui] = d_new
        new.var[vi, ui] = var_new
        new.validity[vi, ui] = validity
        new.support[vi, ui] = support[order]
        new.unobserved[vi, ui] = unobserved[order]  # a still unconfirmed random start stays one
        new.valid[vi, ui] = True
        new.valid &= new.usable | new.valid  # propagated depth is kept even off the gradient mask
        new.regularize(remove_occlusions=True, validity_th=VAL_SUM_MIN_FOR_KEEP)
        new.fill_holes()
        new.regularize(remove_occlusions=False, validity_th=VAL_SUM_MIN_FOR_KEEP)
        mu = float(np.mean(new.idepth_s[new.valid_s])) if new.valid_s.any() else 1.0
        if not np.isfinite(mu) or mu <= 1e-6:
            mu = 1.0
        new.idepth /= mu
        new.var /= mu * mu
        new.idepth_s /= mu
        new.var_s /= mu * mu
        return new, mu

    def published_mask(self, min_support: int = 0, max_rel_std: float = 0.0, edge_ratio: float = 0.0,
                       edge_radius_px: int = 2) -> np.ndarray:
        """The pixels a keyframe message carries: the regularised map, filtered (not in LSD-SLAM).

        ``min_support``: only pixels whose hypothesis had at least this many more consistent than failed
        stereo observations (``support``); ``max_rel_std``: only pixels whose regularised inverse-depth
        standard deviation is at most this fraction of the inverse depth; ``edge_ratio``: only pixels whose
        (2 ``edge_radius_px`` + 1)^2 neighbourhood of regularised inverse depths spans at most this ratio. 0
        switches a test off (0, 0, 0 publishes every valid pixel, as LSD-SLAM). A hypothesis made from one or
        two line-stereo matches is often wrong where a descriptor straddles an occluding outline; requiring
        repeated consistent observations and a small variance leaves those out without touching what mapping
        and tracking use. Next to an occluding outline the background pixels whose descriptors straddle it
        take the occluder's depth (edge fattening) however often they are observed: where the map has depth
        on both sides of the outline, the depth jump marks them.
        """
        m = self.valid_s
        if min_support > 0:
            m = m & (self.support >= min_support)
        if max_rel_std > 0:
            m = m & (self.var_s <= (max_rel_std * self.idepth_s) ** 2)
        if edge_ratio > 0:
            m = m & ~depth_edges(self.idepth_s, self.valid_s, edge_ratio, edge_radius_px)
        return m

    def density(self) -> float:
        return float(self.valid_s.mean())
