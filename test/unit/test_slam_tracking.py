"""Direct SE(3) tracking recovers a known camera motion on exactly rendered textured planes."""
import numpy as np
import pytest

from eyeinhand.camera.model import PinholeCamera
from eyeinhand.geometry import se3_exp, se3_log
from eyeinhand.slam.frame import Frame
from eyeinhand.slam.synthetic import PlaneScene
from eyeinhand.slam.tracker import Tracker, TrackingReference, depth_edges

CAMERA = PinholeCamera(640, 480, 517.0, 517.0, 320.0, 240.0).scaled(160, 120)


@pytest.fixture(scope="module")
def scene():
    return PlaneScene.two_planes(seed=2)


def reference(scene, pose_wc):
    grey, depth = scene.render(CAMERA, pose_wc)
    frame = Frame(0, 0.0, grey, CAMERA)
    valid = (depth > 0) & (frame.max_grad >= 9)
    idepth = np.where(valid, 1.0 / np.maximum(depth, 1e-6), 0.0)
    return TrackingReference(frame, idepth, np.full(depth.shape, 1e-4), valid)


@pytest.mark.parametrize("xi", [
    [0.01, -0.005, 0.008, 0.01, -0.02, 0.005],
    [-0.008, 0.004, -0.006, -0.006, 0.008, -0.004],
])
def test_tracking_recovers_known_small_motion(scene, xi):
    ref = reference(scene, np.eye(4))
    moved = se3_exp(np.array(xi))
    grey, _ = scene.render(CAMERA, moved)
    result = Tracker(pixel_noise=5.0, min_level=0, max_level=4).track(ref, Frame(1, 0.05, grey, CAMERA), np.eye(4))
    assert result.ok, result.reason
    err = se3_log(result.pose_fk @ moved)  # pose_fk should be inv(moved)
    assert np.linalg.norm(err[:3]) < 0.5e-3      # m
    assert np.linalg.norm(err[3:]) < 1e-3        # rad
    assert 0.7 < result.usage <= 1.0


def test_textureless_keyframe_fails_and_flat_frame_gives_finite_pose(scene):
    flat = Frame(1, 0.05, np.full((CAMERA.height, CAMERA.width), 128.0, np.float32), CAMERA)
    no_depth = np.zeros((CAMERA.height, CAMERA.width), bool)
    empty = TrackingReference(flat, np.zeros(no_depth.shape), np.zeros(no_depth.shape), no_depth)
    grey, _ = scene.render(CAMERA, np.eye(4))
    result = Tracker(pixel_noise=5.0, min_level=0).track(empty, Frame(2, 0.1, grey, CAMERA), np.eye(4))
    assert not result.ok and result.reason
    # a featureless frame against a good keyframe: whatever the verdict, the pose stays finite
    result = Tracker(pixel_noise=5.0, min_level=0).track(reference(scene, np.eye(4)), flat, np.eye(4))
    assert np.isfinite(result.pose_fk).all() and np.isfinite(result.residual)


def test_a_diverging_coarse_level_does_not_spoil_the_result(scene):
    ref = reference(scene, np.eye(4))
    rng = np.random.default_rng(0)
    for level in (3, 4):  # coarse levels whose grey is garbage pull the pose anywhere
        lp = ref.levels[level]
        lp.colour = rng.uniform(0, 255, lp.colour.shape)
    moved = se3_exp(np.array([0.004, -0.002, 0.002, 0.004, -0.006, 0.002]))
    grey, _ = scene.render(CAMERA, moved)
    result = Tracker(pixel_noise=5.0, min_level=0, max_level=4).track(ref, Frame(1, 0.05, grey, CAMERA), np.eye(4))
    err = se3_log(result.pose_fk @ moved)
    assert np.linalg.norm(err[:3]) < 1e-3 and np.linalg.norm(err[3:]) < 2e-3


def test_tracking_reference_leaves_out_points_at_depth_jumps(scene):
    grey, _ = scene.render(CAMERA, np.eye(4))
    frame = Frame(0, 0.0, grey, CAMERA)
    idepth = np.where(np.arange(CAMERA.width)[None, :] < 80, 3.0, 1.0) * np.ones((CAMERA.height, 1))
    valid = np.ones(idepth.shape, bool)
    var = np.full(idepth.shape, 1e-4)
    assert depth_edges(idepth, valid, 1.25, 1)[:, 79:81].all() and depth_edges(idepth, valid, 1.25, 1).sum() == 2 * 120
    full = TrackingReference(frame, idepth, var, valid)
    cut = TrackingReference(frame, idepth, var, valid, edge_ratio=1.25, edge_radius_px=1)
    assert len(full.levels[0].points) - len(cut.levels[0].points) == 2 * CAMERA.height
    assert len(cut.levels[0].points) == np.sum(~depth_edges(idepth, valid, 1.25, 1))
