"""The world model's fusion against synthetic cameras: every expected value comes from the known 3D scene.

A synthetic camera (the hand camera's intrinsics) looks at spherical fruits from poses on a circle
around the plant; a detection is the projection of a fruit's centre (plus Gaussian pixel noise of a
fixed seed), its area the projected disc's.
"""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from eyeinhand.camera.model import PinholeCamera
from eyeinhand.errors import InputError
from eyeinhand.harvest.geometry import camera_looking_at
from eyeinhand.world.model import Detection, View, WorldModel

CAMERA = PinholeCamera(640, 480, 517.0, 517.0, 320.0, 240.0, name="eih_camera_optical")
PLANT = np.array([1.0, -0.5, 0.2])
RADIUS = 0.04


def camera_pose(angle_deg: float, distance_m: float = 0.35, elevation_deg: float = 0.0, target=PLANT):
    """base_T_camera on a circle around ``target``, facing it (angle 0: from -x)."""
    a, e = math.radians(angle_deg), math.radians(elevation_deg)
    position = np.asarray(target) + distance_m * np.array([-math.cos(a) * math.cos(e), math.sin(a) * math.cos(e),
                                                           math.sin(e)])
    return camera_looking_at(position, target)


def detect(base_T_camera, centre, radius=RADIUS, noise_px=0.0, rng=None, ripeness="ripe", depth=False):
    """The detection of a sphere at ``centre`` (base) in a camera at ``base_T_camera``; None if not in view."""
    in_camera = np.linalg.inv(base_T_camera) @ np.append(centre, 1.0)
    if in_camera[2] <= 0.0:
        return None
    u, v = CAMERA.project(in_camera[:3])[0]
    if rng is not None:
        u, v = (u, v) + rng.normal(0.0, noise_px, 2)
    if not (0 <= u <= CAMERA.width and 0 <= v <= CAMERA.height):
        return None
    distance = float(np.linalg.norm(in_camera[:3]))
    radius_px = CAMERA.fx * math.tan(math.asin(radius / distance))
    x, y = max(u - radius_px, 0.0), max(v - radius_px, 0.0)
    w, h = min(u + radius_px, CAMERA.width) - x, min(v + radius_px, CAMERA.height) - y
    # the visible surface on the centre ray, as optical z
    surface_z = in_camera[2] * (distance - radius) / distance if depth else None
    return Detection((u, v), min(math.pi * radius_px**2, w * h), (x, y, w, h), ripeness, surface_z)


def view(base_T_camera, stamp=0.0):
    return View(stamp, base_T_camera, CAMERA)


def exact_noise_settings(noise_px):
    """Fusion settings whose pixel-noise model is the synthetic noise itself."""
    return {"centre_sigma_px": max(noise_px, 0.01), "centre_sigma_fraction": 0.0}


def fuse(model, fruits, angles, noise_px=0.0, rng=None, depth=False):
    for k, angle in enumerate(angles):
        pose = camera_pose(angle)
        detections = [d for d in (detect(pose, f, noise_px=noise_px, rng=rng, depth=depth) for f in fruits) if d]
        model.update(view(pose, float(k)), detections)


def triangulation_errors(views: int, noise_px: float, trials: int = 100, seed: int = 1):
    """Position errors (m) and normalised squared errors of one fruit over ``trials`` random placements."""
    rng = np.random.default_rng(seed)
    errors, nees = [], []
    for _ in range(trials):
        fruit = PLANT + rng.uniform(-0.05, 0.05, 3)
        model = WorldModel(exact_noise_settings(noise_px))
        fuse(model, [fruit], np.linspace(-30.0, 30.0, views), noise_px, rng)
        (hypothesis,) = model.fruits()
        error = hypothesis.position - fruit
        errors.append(float(np.linalg.norm(error)))
        nees.append(float(error @ np.linalg.solve(hypothesis.covariance, error)))
    return np.array(errors), np.array(nees)


@pytest.mark.parametrize("views, noise_px, median_mm", [(2, 1.0, 2.0), (3, 1.0, 1.5), (5, 2.0, 2.5)])
def test_triangulation_accuracy_and_consistent_covariance(views, noise_px, median_mm):
    errors, nees = triangulation_errors(views, noise_px)
    assert np.median(errors) * 1000 < median_mm
    # the covariance comes from the ray geometry and the pixel noise: its NEES averages 3 (3 dof)
    assert 2.4 < nees.mean() < 3.6


def test_more_views_and_less_noise_give_smaller_errors():
    e2, _ = triangulation_errors(2, 2.0, trials=60)
    e5, _ = triangulation_errors(5, 2.0, trials=60)
    e5_quiet, _ = triangulation_errors(5, 0.5, trials=60)
    assert np.median(e5) < np.median(e2)
    assert np.median(e5_quiet) < np.median(e5)


def test_noise_free_views_triangulate_exactly():
    model = WorldModel()
    fuse(model, [PLANT], [-20.0, 25.0])
    (fruit,) = model.fruits()
    assert np.linalg.norm(fruit.position - PLANT) < 1e-6
    assert fruit.radius_m == pytest.approx(RADIUS, rel=1e-3)


def test_one_view_size_based_depth_has_large_along_ray_variance():
    model = WorldModel({"nominal_radius_m": 0.05})   # the fruit is smaller than nominal: placed too far
    pose = camera_pose(0.0)
    model.update(view(pose), [detect(pose, PLANT)])
    (fruit,) = model.fruits()
    ray = PLANT - pose[:3, 3]
    ray /= np.linalg.norm(ray)
    along = float(ray @ fruit.covariance @ ray)
    lateral = np.linalg.eigvalsh(fruit.covariance)[:2]
    assert math.sqrt(along) > 0.05 and np.all(np.sqrt(lateral) < 0.1 * math.sqrt(along))
    error = fruit.position - PLANT
    assert abs(error @ ray) == pytest.approx(0.35 * (0.05 / RADIUS - 1.0), rel=0.05)  # the size-based depth
    assert np.linalg.norm(error - (error @ ray) * ray) < 1e-6                        # on the ray


def test_one_view_with_metric_depth_is_accurate():
    model = WorldModel()
    pose = camera_pose(10.0)
    model.update(view(pose), [detect(pose, PLANT, depth=True)])
    (fruit,) = model.fruits()
    assert np.linalg.norm(fruit.position - PLANT) < 0.002
    assert fruit.sigma_m < 0.02


def test_association_across_views_one_hypothesis_per_fruit():
    fruits = [PLANT + d for d in ([0, 0, 0], [0, 0.09, 0.05], [0.03, -0.08, -0.06], [0, 0.0, 0.12])]
    rng = np.random.default_rng(3)
    model = WorldModel()
    fuse(model, fruits, [-30, -15, 0, 15, 30], noise_px=1.0, rng=rng)
    found = model.fruits()
    assert len(found) == 4
    for fruit in found:
        nearest = min(np.linalg.norm(fruit.position - f) for f in fruits)
        assert nearest < 0.005
        assert fruit.times_seen == 5 and len(fruit.views) == 5


def test_one_detection_per_fruit_per_frame_touching_fruits_stay_two():
    pair = [PLANT, PLANT + [0, 2 * RADIUS, 0]]  # a cluster of two touching fruits
    model = WorldModel({"association_gate": 50.0})  # even a gate that would take both rays
    fuse(model, pair, [0.0, 20.0])
    found = model.fruits()
    assert len(found) == 2
    assert sorted(np.linalg.norm(f.position - p) < 0.002 for f in found for p in pair).count(True) == 2


def test_duplicates_are_merged():
    # a gate too tight to associate the second view's ray makes a duplicate; the merge joins the two
    model = WorldModel({"association_gate": 0.1, "merge_gate": 3.0})
    fuse(model, [PLANT], [0.0])
    second = camera_pose(40.0)
    update = model.update(view(second, 1.0), [detect(second, PLANT)])
    assert update.created == (2,) and update.merged == ((1, 2),)
    (fruit,) = model.fruits()
    assert fruit.id == 1 and fruit.times_seen == 2 and len(fruit.views) == 2
    assert np.linalg.norm(fruit.position - PLANT) < 1e-3  # now triangulated from both rays


def test_hypothesis_not_seen_again_is_dropped_unless_harvested_or_hidden():
    ghost, real = PLANT + [0, 0.06, 0], PLANT
    model = WorldModel({"drop_after_misses": 3})
    fuse(model, [ghost, real], [0.0, 20.0])
    ghost_id = min(model.fruits(), key=lambda f: np.linalg.norm(f.position - ghost)).id
    for k, angle in enumerate([-20.0, -10.0]):  # the ghost is gone: two misses
        pose = camera_pose(angle)
        assert model.update(view(pose, 10.0 + k), [detect(pose, real)]).dropped == ()
    pose = camera_pose(10.0)
    assert model.update(view(pose, 12.0), [detect(pose, real)]).dropped == (ghost_id,)
    assert len(model.fruits()) == 1

    harvested = WorldModel({"drop_after_misses": 1})
    fuse(harvested, [ghost], [0.0, 20.0])
    harvested.set_status(1, "harvested")
    pose = camera_pose(-10.0)
    assert harvested.update(view(pose, 5.0), []).dropped == ()

    hidden = WorldModel({"drop_after_misses": 1})
    behind = PLANT + [0.15, 0.0, 0.0]   # right behind the plant's fruit seen from angle 0
    fuse(hidden, [PLANT, behind], [-25.0, 25.0])
    assert len(hidden.fruits()) == 2
    pose = camera_pose(0.0)
    update = hidden.update(view(pose, 5.0), [detect(pose, PLANT)])
    assert update.dropped == () and len(hidden.fruits()) == 2

    outside = WorldModel({"drop_after_misses": 1})
    fuse(outside, [PLANT], [0.0, 20.0])
    away = camera_pose(0.0, target=PLANT + [0, 0.5, 0])  # looks 0.5 m beside the fruit
    assert outside.update(view(away, 5.0), []).dropped == ()


def test_statuses():
    model = WorldModel()
    fuse(model, [PLANT], [0.0])
    with pytest.raises(InputError, match="reason"):
        model.set_status(1, "failed")
    with pytest.raises(InputError, match="unknown status"):
        model.set_status(1, "eaten")
    with pytest.raises(InputError, match="no fruit 7"):
        model.set_status(7, "harvested")
    assert model.set_status(1, "failed", "IK found no solution", 3.0).reason == "IK found no solution"
    assert [f.id for f in model.fruits(["failed"])] == [1] and model.fruits(["harvested"]) == []


def test_restored_map_is_a_prior_for_the_next_visit():
    first = WorldModel()
    fuse(first, [PLANT, PLANT + [0, 0.1, 0]], [-20.0, 20.0])
    first.set_status(1, "harvested")
    second = WorldModel({"revisit_sigma_m": 0.01})
    second.restore(first.fruits(), first.stems())
    assert np.allclose(second.fruit(2).covariance, first.fruit(2).covariance + 1e-4 * np.eye(3))
    pose = camera_pose(5.0)
    update = second.update(view(pose, 100.0), [detect(pose, PLANT + [0, 0.1, 0])])
    assert update.assigned == (2,) and update.created == ()  # the stored fruit, not a new one
    assert second.fruit(1).status == "harvested"             # harvested stays, takes part in nothing
    broken = replace(first.fruit(2), covariance=np.zeros((3, 3)))
    with pytest.raises(InputError, match="positive definite"):
        WorldModel({"revisit_sigma_m": 0.0}).restore([broken], [])


def test_stems_are_obstacles():
    model = WorldModel()
    stem = model.add_stem(PLANT - [0, 0, 0.3], PLANT + [0, 0, 0.3], 0.008)
    assert model.stems() == [stem]
    with pytest.raises(InputError, match="radius"):
        model.add_stem(PLANT, PLANT + [0, 0, 0.1], -0.01)
    with pytest.raises(InputError, match="coincide"):
        model.add_stem(PLANT, PLANT, 0.01)


def _not_rigid():
    pose = camera_pose(0.0)
    pose[:3, :3] *= 1.01
    return pose


def _reflected():
    pose = camera_pose(0.0)
    pose[:3, 0] *= -1
    return pose


@pytest.mark.parametrize("make, match", [
    (lambda d: (view(camera_pose(0.0)), [Detection((math.nan, 240.0), d.area_px, d.bbox, "ripe")]), "finite"),
    (lambda d: (view(camera_pose(0.0)), [Detection(d.centre_px, -5.0, d.bbox, "ripe")]), "area"),
    (lambda d: (view(camera_pose(0.0)), [Detection(d.centre_px, 1e6, d.bbox, "ripe")]), "area"),
    (lambda d: (view(camera_pose(0.0)), [Detection(d.centre_px, d.area_px, (0, 0, -3, 10), "ripe")]), "box"),
    (lambda d: (view(camera_pose(0.0)), [Detection((900.0, 240.0), d.area_px, d.bbox, "ripe")]), "outside"),
    (lambda d: (view(camera_pose(0.0)), [Detection(d.centre_px, d.area_px, d.bbox, "")]), "ripeness"),
    (lambda d: (view(camera_pose(0.0)), [Detection(d.centre_px, d.area_px, d.bbox, "ripe", math.nan)]), "depth"),
    (lambda d: (view(camera_pose(0.0)), [Detection(d.centre_px, d.area_px, d.bbox, "ripe", -0.3)]), "depth"),
    (lambda d: (view(_not_rigid()), [d]), "rigid"),
    (lambda d: (view(_reflected()), [d]), "rigid"),
    (lambda d: (View(0.0, np.full((4, 4), np.nan), CAMERA), [d]), "finite"),
    (lambda d: (View(math.inf, camera_pose(0.0), CAMERA), [d]), "stamp"),
])
def test_bad_input_is_one_error_and_leaves_the_model_unchanged(make, match):
    model = WorldModel()
    fuse(model, [PLANT], [-20.0, 20.0])
    before = model.fruits()
    good = detect(camera_pose(0.0), PLANT)
    bad_view, detections = make(good)
    with pytest.raises(InputError, match=match):
        model.update(bad_view, [good, *detections])
    after = model.fruits()
    assert len(after) == len(before) == 1 and after[0] == before[0] or (
        after[0].times_seen == before[0].times_seen and np.array_equal(after[0].position, before[0].position))
    # and it keeps working
    assert model.update(view(camera_pose(0.0), 9.0), [good]).assigned == (1,)


def cut_by_border(pose, centre):
    """The detection of a fruit that the image's border cuts: its box, area and centre are the visible part's."""
    full = detect(pose, centre)
    x, y, w, h = full.bbox
    radius_px = math.sqrt(full.area_px / math.pi)
    assert min(w, h) < 2 * radius_px - 1.0   # the border cuts it
    return Detection((x + 0.5 * w, y + 0.5 * h), 0.7 * w * h, full.bbox, full.ripeness)


def looking_beside(pose, right_m, down_m=0.0):
    """The camera at ``pose``'s position, turned to look ``right_m`` right of (and ``down_m`` below) PLANT."""
    return camera_looking_at(pose[:3, 3], PLANT + right_m * pose[:3, 0] + down_m * pose[:3, 1])


def test_a_region_cut_by_one_border_is_completed_to_a_bearing_and_one_cut_by_two_only_keeps_its_fruit_seen():
    model = WorldModel()
    fuse(model, [PLANT], [-20.0, 0.0, 20.0])
    (before,) = model.fruits()
    for k, angle in enumerate((-10.0, 10.0)):   # the left border cuts it: its visible part's centre is 10 px off
        pose = looking_beside(camera_pose(angle), 0.19)
        assert model.update(view(pose, 5.0 + k), [cut_by_border(pose, PLANT)]).assigned == (1,)
    (after,) = model.fruits()
    assert after.times_seen == before.times_seen + 2 and after.radius_m == before.radius_m   # not sized by it
    assert np.linalg.norm(after.position - PLANT) < 0.002
    alone = WorldModel()   # completed regions of a fruit that is always cut locate it
    for k, angle in enumerate((-20.0, 0.0, 20.0)):
        pose = looking_beside(camera_pose(angle), 0.19)
        alone.update(view(pose, float(k)), [cut_by_border(pose, PLANT)])
    assert np.linalg.norm(alone.fruits()[0].position - PLANT) < 0.005
    corner = looking_beside(camera_pose(0.0), 0.19, 0.14)   # the left and the top border
    x, y, w, h = detect(corner, PLANT).bbox
    assert x == 0.0 and y == 0.0
    empty = WorldModel()
    update = empty.update(view(corner, 0.0), [cut_by_border(corner, PLANT)])
    assert update.assigned == (0,) and update.created == () and empty.fruits() == []
    position = after.position
    assert model.update(view(corner, 9.0), [cut_by_border(corner, PLANT)]).assigned == (1,)
    assert np.array_equal(model.fruits()[0].position, position)


def test_a_hypothesis_is_confirmed_by_its_evidence_only():
    model = WorldModel({"confirm_min_seen": 4})
    fuse(model, [PLANT], [-20.0, 0.0, 20.0])
    assert not model.fruits()[0].confirmed                   # seen 3 times
    fuse(model, [PLANT], [10.0])
    assert model.fruits()[0].confirmed and model.fruit(1).confirmed
    far = WorldModel({"confirm_min_seen": 4, "plant_position_m": [PLANT[0] + 0.4, PLANT[1]]})
    fuse(far, [PLANT], [-20.0, 0.0, 20.0, 10.0])
    assert not far.fruits()[0].confirmed                     # red beyond the plant
    assert not WorldModel({"confirm_min_seen": 1, "confirm_radius_range_m": [0.05, 0.08]}).confirms(
        model.fruits()[0])                                   # too small for a fruit


def test_one_fruit_split_into_two_regions_of_one_frame_merges_and_its_old_id_still_answers():
    model = WorldModel()
    halves = (PLANT + [0.0, 0.006, 0.0], PLANT - [0.0, 0.006, 0.0])   # two regions of one fruit in every frame
    fuse(model, halves, [-20.0, 0.0, 20.0])
    (fruit,) = model.fruits()
    assert np.linalg.norm(fruit.position - PLANT) < 0.012   # within the spread of the two parts
    absorbed = 3 - fruit.id   # ids 1 and 2; the lower one is kept
    assert model.set_status(absorbed, "attempted").id == fruit.id and model.fruit(fruit.id).status == "attempted"
    touching = WorldModel()   # two touching fruits (centres a diameter apart) stay two
    fuse(touching, [PLANT, PLANT + [0.0, 2 * RADIUS, 0.0]], [-20.0, 0.0, 20.0])
    assert len(touching.fruits()) == 2


def test_a_harvested_fruit_spot_does_not_come_back_as_a_ghost():
    model = WorldModel({"confirm_min_seen": 2, "association_gate": 0.5})
    fuse(model, [PLANT], [-20.0, 0.0, 20.0])
    model.set_status(1, "harvested")
    assert [(f.id, f.status) for f in model.fruits()] == [(1, "harvested")]
    # whatever is seen at the spot afterwards is absorbed as soon as it is located: it is never confirmed
    for k, angle in enumerate(np.linspace(-30.0, 30.0, 12)):
        pose = camera_pose(angle)
        model.update(view(pose, 10.0 + k), [detect(pose, PLANT + [0.003, 0.0, 0.0])])
        assert not any(f.confirmed for f in model.fruits() if f.status != "harvested")
    neighbour = PLANT + [0.0, 2.5 * RADIUS, 0.0]   # a fruit beside the spot is mapped as usual
    fuse(model, [neighbour], [-20.0, 0.0, 20.0])
    assert [f.confirmed for f in model.fruits(["seen"]) if np.linalg.norm(f.position - neighbour) < 0.01] == [True]


def partly_hidden(detection: Detection, shift_fraction: float = 0.15, visible: float = 0.5) -> Detection:
    """The region of a fruit a leaf hides in part: smaller, its centre moved towards the visible side."""
    radius_px = math.sqrt(detection.area_px / math.pi)
    u, v = detection.centre_px
    return replace(detection, centre_px=(u + shift_fraction * radius_px, v), area_px=visible * detection.area_px)


def test_a_region_smaller_than_its_fruit_counts_for_less():
    errors = {}
    for fraction in (0.0, 1.0):
        model = WorldModel({"hidden_sigma_fraction": fraction})
        for k, angle in enumerate(np.linspace(-30.0, 30.0, 9)):
            pose = camera_pose(angle)
            detection = detect(pose, PLANT)
            model.update(view(pose, float(k)), [partly_hidden(detection) if k % 3 == 1 else detection])
        (fruit,) = model.fruits()
        errors[fraction] = float(np.linalg.norm(fruit.position - PLANT))
    assert errors[1.0] < 0.5 * errors[0.0]
