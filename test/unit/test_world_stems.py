"""Stems placed in the world model from their image lines in several views (synthetic cameras)."""
import math

import numpy as np
import pytest
from test_world_model import CAMERA, PLANT, camera_pose, view

from eyeinhand.errors import InputError
from eyeinhand.world.model import StemDetection, WorldModel

POLE = (PLANT + [0.05, 0.0, -0.2], PLANT + [0.05, 0.0, 0.15])     # a vertical stem behind the fruit, m
PEDUNCLE = (PLANT + [0.0, -0.03, 0.04], PLANT + [0.05, 0.0, 0.08])  # from a fruit top beside it to the stem
RADIUS = 0.008


def seen(base_T_camera, axis, radius=RADIUS):
    """The stem detection of the 3D segment ``axis`` (clipped to the image) in the camera, or None."""
    camera_T_base = np.linalg.inv(base_T_camera)
    points = [camera_T_base[:3, :3] @ np.asarray(p) + camera_T_base[:3, 3] for p in axis]
    ends = [CAMERA.project(p)[0] for p in points]
    # clip to the image along the line
    (u0, v0), (u1, v1) = ends
    ts = [0.0, 1.0]
    for a, b, high in ((u0, u1, CAMERA.width - 1), (v0, v1, CAMERA.height - 1)):
        if b != a:
            lo, hi = sorted(((0 - a) / (b - a), (high - a) / (b - a)))
            ts = [max(ts[0], lo), min(ts[1], hi)]
    if ts[0] >= ts[1]:
        return None
    start = (u0 + ts[0] * (u1 - u0), v0 + ts[0] * (v1 - v0))
    end = (u0 + ts[1] * (u1 - u0), v0 + ts[1] * (v1 - v0))
    depth = 0.5 * (points[0][2] + points[1][2])
    return StemDetection(start, end, 2 * radius * CAMERA.fx / depth)


def scan(model, axes, angles=(-12, -6, 0, 6, 12)):
    for k, angle in enumerate(angles):
        pose = camera_pose(angle)
        model.update(view(pose, float(k)), [], [d for d in (seen(pose, a) for a in axes) if d is not None])


def distance_to_axis(point, axis):
    a, b = (np.asarray(p) for p in axis)
    t = np.clip((point - a) @ (b - a) / ((b - a) @ (b - a)), 0, 1)
    return float(np.linalg.norm(point - (a + t * (b - a))))


def test_a_stem_seen_from_several_views_is_placed_on_its_axis():
    model = WorldModel()
    scan(model, [POLE, PEDUNCLE])
    stems = model.stems()
    assert len(stems) == 2
    for stem in stems:
        axis = min((POLE, PEDUNCLE), key=lambda a: distance_to_axis(0.5 * (stem.start + stem.end), a))
        assert distance_to_axis(stem.start, axis) < 0.003 and distance_to_axis(stem.end, axis) < 0.003
        assert stem.radius_m == pytest.approx(RADIUS, rel=0.2)
    pole = max(stems, key=lambda s: abs(s.end[2] - s.start[2]))
    assert abs(pole.end[2] - pole.start[2]) > 0.2   # the visible stretch of the pole


def test_a_stem_is_placed_once_three_views_spread_enough():
    model = WorldModel()
    ids = []
    for k, angle in enumerate((0.0, 6.0, 12.0, -6.0)):
        pose = camera_pose(angle)
        ids.append(model.update(view(pose, float(k)), [], [seen(pose, POLE)]).stems[0])
        assert len(model.stems()) == (k >= 2)
    assert ids[:2] == [0, 0] and ids[2] > 0 and ids[3] == ids[2]   # the fourth view joins the mapped stem


def test_a_jump_between_views_starts_a_new_track():
    model = WorldModel()
    for k, angle in enumerate((0.0, 25.0, -25.0)):   # each turn larger than stem_angle_gate_deg
        pose = camera_pose(angle)
        model.update(view(pose, float(k)), [], [seen(pose, POLE)])
    assert model.stems() == []


def test_two_different_stems_in_two_views_are_not_one():
    # view 1 sees only the pole, view 2 only a stem 10 cm to the side: their planes meet, the stretches do not
    model = WorldModel()
    other = (POLE[0] + [0.0, 0.10, 0.25], POLE[1] + [0.0, 0.10, 0.25])
    pose_a, pose_b = camera_pose(-10.0), camera_pose(10.0)
    model.update(view(pose_a), [], [seen(pose_a, POLE)])
    model.update(view(pose_b, 1.0), [], [seen(pose_b, other)])
    for stem in model.stems():
        assert min(distance_to_axis(stem.start, POLE), distance_to_axis(stem.start, other)) < 0.01


@pytest.mark.parametrize("stem, match", [
    (StemDetection((math.nan, 10.0), (20.0, 30.0), 5.0), "finite"),
    (StemDetection((10.0, 10.0), (900.0, 30.0), 5.0), "outside"),
    (StemDetection((10.0, 10.0), (20.0, 30.0), 0.0), "width"),
    (StemDetection((10.0, 10.0), (10.2, 10.1), 5.0), "coincide"),
])
def test_bad_stem_detections_are_refused(stem, match):
    model = WorldModel()
    with pytest.raises(InputError, match=match):
        model.update(view(camera_pose(0.0)), [], [stem])
    assert model.stems() == []
