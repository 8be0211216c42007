"""The rviz snapshot check: the orbit view's projection, and the verdict on synthetic screenshots drawn
with it (a cloud on the plant passes; the same cloud moved 4 cm, a missing fruit marker, or a cloud drawn
away from its own message fail)."""
import math

import numpy as np
import pytest

from eyeinhand.sim import plant as plant_geometry
from eyeinhand.sim.scene import Scene
from eyeinhand.slam import rviz_check
from eyeinhand.world.store import MapStore

W, H = 630, 669


@pytest.fixture(scope="module")
def setup():
    view = rviz_check.RvizView.load()
    scene = Scene.load(None)
    return view, scene, rviz_check.scene_regions(scene, view, W, H)


def plant_points(scene, rng, n=4000):
    """Points on the leaves and fruits of the scene (what a SLAM cloud of the plant holds)."""
    pts = [plant_geometry.leaf_blade(scene.plant, leaf)[0].vertices for leaf in scene.leaves]
    pts += [plant_geometry.pepper(f).vertices + np.asarray(f.position) for f in scene.fruits]
    pts = np.concatenate(pts)
    return pts[rng.choice(len(pts), n)]


def screenshot(view, scene, points, marker=True, seed=0):
    """A 3D-view crop: background, the points in the cloud's ramp (3x3 px each), the fruit's sphere in orange."""
    img = np.zeros((H, W, 3), np.uint8)
    img[:] = view.background
    if marker:
        fruit = scene.fruits[scene.target_index]
        uv, _ = view.project([fruit.position], W, H)
        d = np.linalg.norm(np.asarray(fruit.position) - view.eye())
        r = 0.5 * fruit.diameter_m * 0.5 * H / math.tan(0.5 * rviz_check.FOV_Y_RAD) / d
        yy, xx = np.mgrid[:H, :W]
        img[(xx - uv[0, 0]) ** 2 + (yy - uv[0, 1]) ** 2 <= r * r] = (190, 95, 12)
    uv, front = view.project(points, W, H)
    uv = np.rint(uv[front]).astype(int)
    t = np.random.default_rng(seed).uniform(0, 0.6, len(uv))
    lo, hi = np.array(view.cloud_min), np.array(view.cloud_max)
    for (u, v), ti in zip(uv, t):
        if 1 <= u < W - 1 and 1 <= v < H - 1:
            img[v - 1:v + 2, u - 1:u + 2] = np.rint(lo + ti * (hi - lo))
    return img


def test_the_config_is_an_orbit_view_in_base_that_looks_at_its_focal_point(setup):
    view, _, _ = setup
    assert view.fixed_frame == "base"
    assert np.linalg.norm(view.eye() - view.focal) == pytest.approx(view.distance)
    uv, front = view.project([view.focal, view.focal + [0, 0, 0.1]], W, H)
    assert front.all()
    np.testing.assert_allclose(uv[0], [W / 2, H / 2], atol=1e-9)
    assert uv[1, 1] < H / 2                     # up is up in the image


def test_regions_cover_the_plant_and_the_target_fruit(setup):
    _, scene, regions = setup
    assert regions["plant"].sum() > 5000
    assert (regions["fruit0"] & ~regions["plant"]).sum() == 0
    assert regions["fruit0"].sum() > 500


def test_a_cloud_on_the_plant_with_the_marker_passes(setup):
    view, scene, regions = setup
    points = plant_points(scene, np.random.default_rng(1))
    img = screenshot(view, scene, points)
    counts = rviz_check.analyse(img, view, regions, scene.target_index,
                                drawn_cloud=rviz_check.cloud_mask(points, view, W, H))
    assert rviz_check.verdict(counts) == []
    assert counts["cloud_on_plant_px"] > 0.9 * counts["cloud_px"]
    assert counts["cloud_off_message_px"] == 0


def test_a_cloud_moved_4_cm_is_seen_off_the_plant(setup):
    view, scene, regions = setup
    points = plant_points(scene, np.random.default_rng(2)) + [0.0, 0.0, 0.04]
    counts = rviz_check.analyse(screenshot(view, scene, points), view, regions, scene.target_index)
    assert any("outside the plant" in line for line in rviz_check.verdict(counts))


def test_a_missing_fruit_marker_and_a_cloud_off_its_message_fail(setup):
    view, scene, regions = setup
    points = plant_points(scene, np.random.default_rng(3))
    drawn_elsewhere = rviz_check.cloud_mask(points + [0.0, 0.05, 0.0], view, W, H)
    counts = rviz_check.analyse(screenshot(view, scene, points, marker=False), view, regions, scene.target_index,
                                drawn_cloud=drawn_elsewhere)
    wrong = rviz_check.verdict(counts)
    assert any("fruit marker covers" in line for line in wrong)
    assert any("off the projection of the cloud message" in line for line in wrong)


def test_no_cloud_fails():
    counts = {"cloud_px": 0, "cloud_on_plant_px": 0, "cloud_elsewhere_px": 0, "fruit_visible_px": 500,
              "fruit_marker_px": 400, "fruit_marker_elsewhere_px": 0}
    assert rviz_check.verdict(counts) == ["0 cloud pixels on the plant's region (< 200)"]


def test_the_render_window_is_the_largest_unnamed_one():
    tree = """
     0x200010 "harvest.rviz* - RViz": ("rviz" "rviz")  1010x760+0+0  +0+0
           0x200113 "rviz": ("rviz" "rviz")  342x110+0+22  +0+222
              0x600008 (has no name): ()  342x110+0+0  +0+222
           0x200016 "rviz": ("rviz" "rviz")  630x669+16+0  +364+62
              0x600004 (has no name): ()  630x669+0+0  +364+62
     0x400001 (has no name): ()  1x1+0+0  +0+0
"""
    assert rviz_check.render_rect_from_xwininfo(tree) == (364, 62, 630, 669)
    assert rviz_check.render_rect_from_xwininfo("") is None


def test_the_stored_map_holds_the_target_fruit(tmp_path):
    scene = Scene.load(None)
    rviz_check.store_scene_map(tmp_path / "map.sqlite", scene, "default")
    with MapStore(tmp_path / "map.sqlite") as store:
        fruits, stems = store.load("default")
    assert len(fruits) == 1 and not stems
    np.testing.assert_allclose(fruits[0].position, scene.fruits[scene.target_index].position)
    assert fruits[0].status == "seen"
