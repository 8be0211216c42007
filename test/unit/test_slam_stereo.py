"""Epipolar line stereo and the depth filter recover known depths on synthetic textured planes."""
import numpy as np
import pytest

from eyeinhand.camera.model import PinholeCamera
from eyeinhand.geometry import invert, se3_exp
from eyeinhand.slam.depthmap import DepthMap
from eyeinhand.slam.frame import Frame
from eyeinhand.slam.synthetic import PlaneScene

CAMERA = PinholeCamera(640, 480, 517.0, 517.0, 320.0, 240.0).scaled(160, 120)
UNIT_M = 0.4  # keyframe units: inverse depth 1 = 0.4 m


def frame_at(scene, pose, i):
    grey, depth = scene.render(CAMERA, pose)
    return Frame(i, 0.05 * i, grey, CAMERA), depth


def pose_fk(pose_wk, pose_wf):
    t = invert(pose_wf) @ pose_wk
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


@pytest.mark.parametrize("unit_m", [1.35, 0.15])
def test_existing_hypothesis_far_from_the_mean_depth_is_observed_again(unit_m):
    # a hypothesis at inverse depth 3 (or 1/3) keyframe units, searched within +- 0.1 of the truth: the
    # descriptor rescale factor is z_frame / z_keyframe (about 1 here), not z_frame in keyframe units
    scene = PlaneScene.fronto_parallel(depth_m=0.45, seed=11)
    kf, truth = frame_at(scene, np.eye(4), 0)
    moved = se3_exp(np.array([0.02, 0.004, 0.0, 0.0, 0.0, 0.0]))
    other, _ = frame_at(scene, moved, 1)
    dm = DepthMap(kf, min_use_grad=9.0, pixel_noise=5.0)
    ys, xs = np.nonzero(dm.usable & (truth > 0))
    d = unit_m / truth[ys, xs]
    t = invert(moved)
    t[:3, 3] /= unit_m
    res = dm.line_stereo(other, t, ys, xs, 0.97 * d, d, 1.03 * d)
    assert res.ok.mean() > 0.5
    rel = np.abs(unit_m / res.idepth[res.ok] - truth[ys, xs][res.ok]) / truth[ys, xs][res.ok]
    assert np.median(rel) < 0.02


def test_random_start_far_from_the_truth_is_searched_over_the_full_range():
    # a plane at inverse depth 4 (keyframe units): outside every random guess's +- 2 sigma segment
    unit_m = 1.8
    scene = PlaneScene.fronto_parallel(depth_m=0.45, seed=8)
    kf, truth = frame_at(scene, np.eye(4), 0)
    dm = DepthMap(kf, min_use_grad=9.0, pixel_noise=5.0)
    dm.initialize_random(np.random.default_rng(0))
    assert dm.unobserved[dm.valid].all()
    for i in range(1, 6):
        pose = se3_exp(np.array([0.005 * i, 0.001 * i, 0.0, 0.0, 0.0, 0.0]))
        frame, _ = frame_at(scene, pose, i)
        t = invert(pose)
        t[:3, 3] /= unit_m
        dm.update(frame, t)
    confirmed = dm.valid_s & ~dm.unobserved
    assert confirmed.sum() > 0.5 * dm.valid.sum()
    rel = np.abs(unit_m / dm.idepth_s[confirmed] - truth[confirmed]) / truth[confirmed]
    assert np.median(rel) < 0.05


def occluded_view(pose_wc, near_m=0.3, far_m=0.6):
    """A near plane covering x < 0 (world) in front of a far plane: grey, depth with an occluding outline."""
    grey_far, depth_far = PlaneScene.fronto_parallel(depth_m=far_m, seed=3, texel_m=0.0016).render(CAMERA, pose_wc)
    grey_near, depth_near = PlaneScene.fronto_parallel(depth_m=near_m, seed=4, texel_m=0.0008).render(CAMERA, pose_wc)
    u = np.arange(CAMERA.width)[None, :].repeat(CAMERA.height, 0)
    ray_x = (u - CAMERA.cx) / CAMERA.fx  # rotation-free poses: world ray = camera ray (z = 1)
    x_world = pose_wc[0, 3] + (near_m - pose_wc[2, 3]) * ray_x
    near = x_world < 0.0
    return np.where(near, grey_near, grey_far).astype(np.float32), np.where(near, depth_near, depth_far)


def test_shifted_windows_reduce_edge_fattening_at_an_occluding_outline():
    # moving sideways, far-plane pixels just right of the near plane's outline must not take its depth
    grey, truth = occluded_view(np.eye(4))
    kf = Frame(0, 0.0, grey, CAMERA)
    moved = se3_exp(np.array([0.01, 0.0, 0.0, 0.0, 0.0, 0.0]))
    other = Frame(1, 0.05, occluded_view(moved)[0], CAMERA)
    edge_col = int(np.argmax(truth[60] > 0.45))
    fattened = {}
    for shifted in (False, True):
        dm = DepthMap(kf, min_use_grad=9.0, pixel_noise=5.0, shifted_windows=shifted)
        ys, xs = np.nonzero(dm.usable)
        n = len(xs)
        res = dm.line_stereo(other, pose_fk(np.eye(4), moved), ys, xs, np.zeros(n), np.ones(n), np.full(n, 20.0))
        sel = res.ok & (xs >= edge_col) & (xs < edge_col + 3)  # far-plane pixels next to the outline
        depth = UNIT_M / np.maximum(res.idepth[sel], 1e-6)
        fattened[shifted] = (int(np.sum(depth < 0.45)), int(sel.sum()))
    assert fattened[True][1] > 30
    assert fattened[True][0] / fattened[True][1] < 0.5 * fattened[False][0] / max(fattened[False][1], 1)


def test_propagation_drops_points_whose_grey_changed():
    scene = PlaneScene.fronto_parallel(depth_m=0.5, seed=9)
    kf, truth = frame_at(scene, np.eye(4), 0)
    moved = se3_exp(np.array([0.005, 0.0, 0.0, 0.0, 0.0, 0.0]))
    frame_grey, _ = scene.render(CAMERA, moved)
    frame_grey[:, :80] += 30.0  # the left half now looks different (another surface, lighting)
    frame = Frame(1, 0.05, frame_grey, CAMERA)
    kept = {}
    for tol in (5.0, 40.0):
        dm = DepthMap(kf, min_use_grad=9.0, pixel_noise=5.0, prop_max_diff=tol)
        dm.initialize_from(UNIT_M / np.maximum(truth, 1e-6), np.full(truth.shape, 1e-4), truth > 0)
        new, _ = dm.propagate_to(frame, pose_fk(np.eye(4), moved))
        kept[tol] = (new.valid[:, 10:75].mean(), new.valid[:, 85:150].mean())
    assert kept[5.0][0] < 0.5 * kept[5.0][1]      # the changed half loses most of its points
    assert kept[40.0][0] > 0.9 * kept[40.0][1]    # LSD-SLAM's tolerance keeps them
    assert kept[5.0][1] > 0.8 * kept[40.0][1]


def test_support_counts_consistent_observations_and_survives_propagation():
    scene = PlaneScene.fronto_parallel(depth_m=0.45, seed=10)
    kf, truth = frame_at(scene, np.eye(4), 0)
    dm = DepthMap(kf, min_use_grad=9.0, pixel_noise=5.0, fill=False)
    for i in range(1, 5):
        pose = se3_exp(np.array([0.003 * i, 0.0, 0.0, 0.0, 0.0, 0.0]))
        dm.update(frame_at(scene, pose, i)[0], pose_fk(np.eye(4), pose))
    assert dm.support.max() <= 4 and np.median(dm.support[dm.valid]) >= 3
    assert (dm.published_mask(4) == (dm.valid_s & (dm.support >= 4))).all()
    assert (dm.published_mask(0) == dm.valid_s).all()
    moved = se3_exp(np.array([0.012, 0.0, 0.0, 0.0, 0.0, 0.0]))
    new, _ = dm.propagate_to(frame_at(scene, moved, 5)[0], pose_fk(np.eye(4), moved))
    assert np.median(new.support[new.valid]) >= 3  # a propagated hypothesis keeps its observations


def outline_scan_map():
    """A depth map after a few sideways frames over an occluding outline, and the keyframe's true depth."""
    grey, truth = occluded_view(np.eye(4))
    dm = DepthMap(Frame(0, 0.0, grey, CAMERA), min_use_grad=9.0, pixel_noise=5.0, shifted_windows=True, fill=False)
    for i in range(1, 9):
        pose = se3_exp(np.array([0.002 * i, 0.0005 * i, 0.0, 0.0, 0.0, 0.0]))
        dm.update(Frame(i, 0.05 * i, occluded_view(pose)[0], CAMERA), pose_fk(np.eye(4), pose))
    return dm, truth


def test_published_mask_leaves_out_edge_fattened_pixels_at_an_occluding_outline():
    # a few sideways frames over an occluding outline: pixels with repeated consistent observations and a
    # small variance are far more accurate than all valid pixels, and enough of them remain
    dm, truth = outline_scan_map()

    def wrong(mask):  # published pixels more than 10 % off, and the published fraction of the image
        m = mask & (truth > 0)
        return int(np.sum(np.abs(UNIT_M / dm.idepth_s[m] - truth[m]) > 0.1 * truth[m])), float(m.mean())

    wrong_all, dens_all = wrong(dm.published_mask(0, 0.0))
    wrong_pub, dens_pub = wrong(dm.published_mask(6, 0.08))
    assert wrong_all >= 5 and wrong_pub <= 0.2 * wrong_all
    assert dens_pub > 0.5 * dens_all


def test_published_mask_edge_test_drops_pixels_beside_depth_jumps():
    # the same outline scan: the edge test leaves out every published pixel within its radius of a jump in the
    # regularised inverse depth and keeps the rest; the pixels it keeps are fewer wrong than those it drops
    dm, truth = outline_scan_map()
    plain = dm.published_mask(0, 0.0)
    edged = dm.published_mask(0, 0.0, 1.1, 2)
    d = np.where(dm.valid_s, dm.idepth_s, 0.0)
    ys, xs = np.nonzero(edged)
    for y, x in zip(ys, xs):  # every kept pixel's valid 5x5 neighbourhood spans at most the ratio
        win = d[max(y - 2, 0):y + 3, max(x - 2, 0):x + 3]
        win = win[win > 0]
        assert win.max() <= 1.1 * win.min() + 1e-9
    dropped = plain & ~edged & (truth > 0)
    kept = edged & (truth > 0)
    assert dropped.sum() >= 5 and edged.sum() > 0.5 * plain.sum()

    def wrong_fraction(m):
        return float(np.mean(np.abs(UNIT_M / dm.idepth_s[m] - truth[m]) > 0.1 * truth[m]))
    assert wrong_fraction(kept) < wrong_fraction(dropped)
