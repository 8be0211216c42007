"""Trajectory and depth accuracy: ATE after Sim(3)/SE(3) alignment, RPE, depth abs-rel and deltas."""
from __future__ import annotations

import numpy as np

from eyeinhand.slam.geometry import Sim3, umeyama


def path_length(positions: np.ndarray) -> float:
    """Total length of a polyline (N, 3), in its units."""
    positions = np.asarray(positions, float)
    if len(positions) < 2:
        return 0.0
    return float(np.sum(np.linalg.norm(np.diff(positions, axis=0), axis=1)))


def ate(estimate: np.ndarray, truth: np.ndarray, with_scale: bool = True) -> dict:
    """Absolute trajectory error of camera positions (N, 3) after Umeyama alignment of the estimate.

    Returns ate_rmse_m (in the units of ``truth``), ate_pct_path (RMSE / ground-truth path length x
    100), the alignment and the aligned estimate.
    """
    estimate = np.asarray(estimate, float)
    truth = np.asarray(truth, float)
    if len(estimate) < 3:
        return {"ate_rmse_m": float("nan"), "ate_pct_path": float("nan"), "alignment": None, "aligned": estimate}
    align = umeyama(estimate, truth, with_scale=with_scale)
    aligned = align.apply(estimate)
    err = np.linalg.norm(aligned - truth, axis=1)
    rmse = float(np.sqrt(np.mean(err**2)))
    length = path_length(truth)
    return {"ate_rmse_m": rmse, "ate_pct_path": 100.0 * rmse / length if length > 0 else float("nan"),
            "ate_max_m": float(err.max()), "alignment": align, "aligned": aligned, "path_length_m": length}


def rpe_translation(estimate_poses: list[np.ndarray], truth_poses: list[np.ndarray], scale: float = 1.0,
                    delta: int = 1) -> float:
    """RMSE of the relative translation error over ``delta`` frames (estimate scaled by ``scale``)."""
    errs = []
    for i in range(len(truth_poses) - delta):
        e = np.linalg.inv(estimate_poses[i]) @ estimate_poses[i + delta]
        g = np.linalg.inv(truth_poses[i]) @ truth_poses[i + delta]
        errs.append(np.linalg.norm(scale * e[:3, 3] - g[:3, 3]))
    return float(np.sqrt(np.mean(np.square(errs)))) if errs else float("nan")


def depth_errors(estimate: np.ndarray, truth: np.ndarray, median_scaling: bool) -> dict | None:
    """Depth errors on pixels valid (> 0, finite) in both maps; None if there are none.

    ``median_scaling`` multiplies the estimate by median(truth / estimate) first (monocular).
    """
    est = np.asarray(estimate, float)
    gt = np.asarray(truth, float)
    ok = np.isfinite(est) & np.isfinite(gt) & (est > 0) & (gt > 0)
    if not ok.any():
        return None
    e, g = est[ok], gt[ok]
    scale = float(np.median(g / e)) if median_scaling else 1.0
    e = e * scale
    ratio = np.maximum(e / g, g / e)
    return {
        "n": int(ok.sum()),
        "scale": scale,
        "abs_rel": float(np.mean(np.abs(e - g) / g)),
        "rmse_m": float(np.sqrt(np.mean((e - g) ** 2))),
        "delta_1_25": float(np.mean(ratio < 1.25)),
        "delta_1_25_2": float(np.mean(ratio < 1.25**2)),
        "delta_1_25_3": float(np.mean(ratio < 1.25**3)),
        "within_10pct": float(np.mean(np.abs(e - g) / g < 0.10)),
    }


__all__ = ["Sim3", "ate", "depth_errors", "path_length", "rpe_translation"]
