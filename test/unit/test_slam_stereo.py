"""Epipolar line stereo and the depth filter recover known depths on synthetic textured planes."""
import numpy as np
import pytest

from eyeinhand.camera.model import PinholeCamera
from eyeinhand.slam.depthmap import DepthMap
from eyeinhand.slam.frame import Frame
from eyeinhand.slam.geometry import inv, se3_exp
from eyeinhand.slam.synthetic import PlaneScene

CAMERA = PinholeCamera(640, 480, 517.0, 517.0, 320.0, 240.0).scaled(160, 120)
UNIT_M = 0.4  # keyframe units: inverse depth 1 = 0.4 m


def frame_at(scene, pose, i):
    grey, depth = scene.render(CAMERA, pose)
    return Frame(i, 0.05 * i, grey, CAMERA), depth


def pose_fk(pose_wk, pose_wf):
    t = inv(pose_wf) @ pose_wk
    t[:3, 3] /= UNIT_M
    return t


@pytest.mark.parametrize("motion", [[0.01, 0.0, 0.0, 0, 0, 0], [0.016, 0.008, 0.004, 0.0, 0.01, 0.0]])
def test_line_stereo_single_observation_on_a_plane(motion):
    scene = PlaneScene.fronto_parallel(depth_m=0.45, seed=5)
    kf, truth = frame_at(scene, np.eye(4), 0)
    moved = se3_exp(np.array(motion))
    other, _ = frame_at(scene, moved, 1)
    dm = DepthMap(kf, min_use_grad=9.0, pixel_noise=5.0)
    ys, xs = np.nonzero(dm.usable)
    n = len(xs)
    res = dm.line_stereo(other, pose_fk(np.eye(4), moved), ys, xs, np.zeros(n), np.ones(n), np.full(n, 20.0))
    ok = res.ok & (res.idepth > 0)
    assert ok.mean() > 0.5
    depth = UNIT_M / res.idepth[ok]
    rel = np.abs(depth - truth[ys, xs][ok]) / truth[ys, xs][ok]
    assert np.median(rel) < 0.02
    assert np.all(np.isfinite(res.var[res.ok])) and np.all(res.var[res.ok] > 0)


def test_depth_filter_converges_on_two_planes():
    scene = PlaneScene.two_planes(seed=6)
    kf, truth = frame_at(scene, np.eye(4), 0)
    dm = DepthMap(kf, min_use_grad=9.0, pixel_noise=5.0)
    errors = []
    for i in range(1, 7):
        pose = se3_exp(np.array([0.003 * i, 0.001 * i, 0.0005 * i, 0.0, 0.001 * i, 0.0]))
        frame, _ = frame_at(scene, pose, i)
        dm.update(frame, pose_fk(np.eye(4), pose))
        ok = dm.valid_s & (truth > 0)
        rel = np.abs(UNIT_M / dm.idepth_s[ok] - truth[ok]) / truth[ok]
        errors.append(rel.mean())
    assert dm.density() > 0.5
    assert errors[-1] < 0.03
    assert errors[-1] <= errors[0] + 1e-3
    assert np.isfinite(dm.idepth_s).all() and np.isfinite(dm.var_s).all()


def test_propagation_keeps_depth_and_rescales_to_mean_one():
    scene = PlaneScene.fronto_parallel(depth_m=0.5, seed=7)
    kf, truth = frame_at(scene, np.eye(4), 0)
    dm = DepthMap(kf, min_use_grad=9.0, pixel_noise=5.0)
    valid = truth > 0
    dm.initialize_from(UNIT_M / np.maximum(truth, 1e-6), np.full(truth.shape, 1e-4), valid)
    moved = se3_exp(np.array([0.01, 0.0, 0.02, 0.0, 0.0, 0.0]))
    frame, truth2 = frame_at(scene, moved, 1)
    new, mu = dm.propagate_to(frame, pose_fk(np.eye(4), moved))
    assert np.isclose(new.idepth_s[new.valid_s].mean(), 1.0, rtol=1e-6)
    depth = UNIT_M / (mu * new.idepth_s[new.valid_s])  # back to metres
    rel = np.abs(depth - truth2[new.valid_s]) / truth2[new.valid_s]
    assert new.density() > 0.5 and np.median(rel) < 0.01
