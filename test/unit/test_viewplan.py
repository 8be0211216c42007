"""The occupancy grid, the next-best-view planner and the Move-To-See baseline (eyeinhand.viewplan), on synthetic
depth frames: a leaf (a flat blade) hanging in front of a fruit (a sphere), seen by a pinhole camera."""
from __future__ import annotations

import numpy as np
import pytest

from eyeinhand.errors import InputError
from eyeinhand.harvest import geometry
from eyeinhand.viewplan.grid import FREE, FRUIT, OCCUPIED, UNKNOWN, DepthFrame, OccupancyGrid
from eyeinhand.viewplan.planner import MoveToSee, PlanSettings, ViewPlanner

FX, CX, CY, W, H = 80.0, 40.0, 30.0, 80, 60
FRUIT_C = np.array([1.0, 0.0, 0.3])
FRUIT_R = 0.045
STRAIGHT_ON = np.array([-1.0, 0.0, 0.0])     # from the fruit towards the robot
LEAF_GAP = 0.05                               # a blade 5 cm in front of the fruit's surface, facing the robot (-x)
LEAF_X = FRUIT_C[0] - FRUIT_R - LEAF_GAP
LEAF_HALF = (0.12, 0.07)                      # half extents along y and z, m


def leaf_hides(camera_position, fruit=FRUIT_C) -> bool:
    """Whether the blade in front of ``fruit`` crosses the line from the camera to the fruit centre."""
    o = np.asarray(camera_position, float)
    x = fruit[0] - FRUIT_R - LEAF_GAP
    if o[0] >= x:
        return False
    p = o + (x - o[0]) / (fruit[0] - o[0]) * (fruit - o)
    return abs(p[1] - fruit[1]) < LEAF_HALF[0] and abs(p[2] - fruit[2]) < LEAF_HALF[1]


def render(camera: np.ndarray, leaf: bool = True, fruit_c=FRUIT_C, stamp: float = 0.0) -> DepthFrame:
    """Depth and fruit mask of the blade (a plane LEAF_GAP in front of the fruit) and the fruit sphere seen
    from ``camera``."""
    fruit_c = np.asarray(fruit_c, float)
    leaf_x = fruit_c[0] - FRUIT_R - LEAF_GAP
    v, u = np.mgrid[0:H, 0:W].astype(float)
    rays = np.stack([(u - CX) / FX, (v - CY) / FX, np.ones_like(u)], -1) @ camera[:3, :3].T
    o = camera[:3, 3]
    depth = np.full((H, W), np.inf)
    fruit = np.zeros((H, W), bool)
    # sphere: |o + t r - c|^2 = R^2 (t along the ray with unit optical z: t is the depth)
    oc = o - fruit_c
    a = (rays * rays).sum(-1)
    b = 2 * (rays @ oc)
    c = oc @ oc - FRUIT_R ** 2
    disc = b * b - 4 * a * c
    t_s = np.where(disc >= 0, (-b - np.sqrt(np.maximum(disc, 0))) / (2 * a), np.inf)
    t_s = np.where(t_s > 0, t_s, np.inf)
    if leaf:
        with np.errstate(divide="ignore", invalid="ignore"):
            t_l = (leaf_x - o[0]) / rays[..., 0]
        p = o + t_l[..., None] * rays
        on = (t_l > 0) & (np.abs(p[..., 1] - fruit_c[1]) < LEAF_HALF[0]) \
            & (np.abs(p[..., 2] - fruit_c[2]) < LEAF_HALF[1])
        t_l = np.where(on, t_l, np.inf)
    else:
        t_l = np.full((H, W), np.inf)
    depth = np.minimum(t_s, t_l)
    fruit = np.isfinite(t_s) & (t_s <= t_l)
    depth = np.where(np.isfinite(depth), depth, np.inf)
    return DepthFrame(stamp, depth, camera, FX, FX, CX, CY, fruit)


def camera_at(azimuth_deg: float, elevation_deg: float, distance: float = 0.3) -> np.ndarray:
    from eyeinhand.viewplan.planner import view_direction

    return geometry.camera_looking_at(FRUIT_C + distance * view_direction(STRAIGHT_ON, azimuth_deg, elevation_deg),
                                      FRUIT_C)


def home_grid() -> OccupancyGrid:
    grid = OccupancyGrid(FRUIT_C, 0.6, 0.01)
    grid.integrate(render(camera_at(0, 0, 0.4)), max_range_m=1.0)
    return grid


def test_grid_marks_free_space_the_leaf_and_leaves_its_shadow_unknown():
    grid = home_grid()
    cam = camera_at(0, 0, 0.4)[:3, 3]
    assert grid.state_at([[cam[0] + 0.1, 0.0, 0.3]])[0] == FREE              # between camera and leaf
    assert grid.state_at([[LEAF_X + 0.002, 0.0, 0.3]])[0] == OCCUPIED        # on the blade
    assert grid.state_at([[FRUIT_C[0], 0.0, 0.3]])[0] == UNKNOWN             # the fruit, behind the blade
    assert grid.counts()["fruit"] == 0
    assert grid.frames == 1


def test_grid_labels_fruit_cells_from_the_mask():
    grid = OccupancyGrid(FRUIT_C, 0.6, 0.01)
    grid.integrate(render(camera_at(0, 0, 0.4), leaf=False))
    assert grid.state_at([FRUIT_C - [FRUIT_R - 0.003, 0, 0]])[0] == FRUIT
    assert grid.counts()["fruit"] > 10


def test_pixels_without_depth_say_nothing():
    frame = render(camera_at(0, 0, 0.4))
    empty = DepthFrame(0.0, np.full((H, W), np.nan), frame.base_T_cam, FX, FX, CX, CY)
    grid = OccupancyGrid(FRUIT_C, 0.6, 0.01)
    grid.integrate(empty)
    assert grid.counts()["unknown"] == grid.n ** 3


def test_bad_frames_are_input_errors():
    grid = OccupancyGrid(FRUIT_C, 0.6, 0.01)
    with pytest.raises(InputError, match="HxW"):
        grid.integrate(DepthFrame(0.0, np.zeros(5), np.eye(4), FX, FX, CX, CY))
    with pytest.raises(InputError, match="4x4"):
        grid.integrate(DepthFrame(0.0, np.zeros((2, 2)), np.full((4, 4), np.nan), FX, FX, CX, CY))
    with pytest.raises(InputError, match="resolution"):
        OccupancyGrid(FRUIT_C, 0.1, 0.2)


def test_visibility_is_blocked_by_the_leaf_and_attenuated_by_unknown_space():
    grid = home_grid()
    front = FRUIT_C - [FRUIT_R + 0.015, 0, 0]
    straight = grid.visibility(camera_at(0, 0, 0.4)[:3, 3], [front], 0.05)[0]
    above = grid.visibility(camera_at(0, 70, 0.3)[:3, 3], [FRUIT_C + [0, 0, FRUIT_R + 0.015]], 0.05)[0]
    assert straight == 0.0
    assert 0.0 < above < 1.0


def reach_all(camera) -> bool:
    return True


def test_planner_without_a_fruit_looks_behind_the_leaf():
    grid = home_grid()
    planner = ViewPlanner(grid, FRUIT_C, STRAIGHT_ON, reach_all, settings=PlanSettings(roi_radius_m=0.06))
    view, why = planner.next_view(camera_at(0, 0, 0.4))
    assert why == ""
    assert view.gain > 0.2
    assert abs(view.azimuth_deg) >= 45 or abs(view.elevation_deg) >= 45   # round the blade, not through it


def test_before_a_sighting_views_near_in_direction_to_a_camera_that_looked_are_skipped():
    home = camera_at(0, 0, 0.4)[:3, 3]
    planner = ViewPlanner(home_grid(), FRUIT_C, STRAIGHT_ON, reach_all, looked=[home])
    kept = {(c.azimuth_deg, c.elevation_deg) for c in planner.candidates()}
    limit = planner.settings.revisit_angle_deg
    assert limit > 15 and (0, 0) not in kept and (15, 0) not in kept and (0, 15) not in kept
    assert (30, 0) in kept and (0, 30) in kept   # farther than the limit from the home camera's direction
    planner.set_fruit(FRUIT_C, FRUIT_R)          # a glimpse placed the hypothesis: still skipped
    assert (0, 0) not in {(c.azimuth_deg, c.elevation_deg) for c in planner.candidates()}
    planner.sighted = True                       # once the fruit is seen, views near a look are wanted again
    assert (0, 0) in {(c.azimuth_deg, c.elevation_deg) for c in planner.candidates()}


def test_planner_with_a_fruit_hypothesis_prefers_unseen_surface_and_the_view_finds_the_fruit():
    grid = home_grid()
    planner = ViewPlanner(grid, FRUIT_C, STRAIGHT_ON, reach_all)
    planner.set_fruit(FRUIT_C, FRUIT_R)
    ranked = planner.scored(camera_at(0, 0, 0.4))
    straight = next(c for c in ranked if c.azimuth_deg == 0 and c.elevation_deg == 0)
    assert straight.gain == 0.0
    best = ranked[0]
    frame = render(best.camera)
    assert frame.fruit.sum() > 100          # the chosen view really sees the fruit


def test_planner_skips_unreachable_views_and_views_at_the_stem():
    grid = home_grid()
    asked = []

    def reach_from_above_only(camera) -> bool:
        asked.append(camera)
        return camera[2, 3] > FRUIT_C[2] + 0.05 or np.linalg.norm(camera[:3, 3] - FRUIT_C) < 0.1

    stem = ((FRUIT_C[0] + 0.065, 0.0, -0.9), (FRUIT_C[0] + 0.065, 0.0, 1.0), 0.008)
    planner = ViewPlanner(grid, FRUIT_C, STRAIGHT_ON, reach_from_above_only, stems=[stem])
    planner.set_fruit(FRUIT_C, FRUIT_R)
    view, why = planner.next_view(camera_at(0, 0, 0.4))
    assert why == "" and view.elevation_deg > 0
    for c in planner.candidates():   # no candidate's approach line passes the stem
        assert abs(c.azimuth_deg) < 90


def test_planner_says_why_it_stops():
    grid = home_grid()
    never = ViewPlanner(grid, FRUIT_C, STRAIGHT_ON, lambda camera: False)
    never.set_fruit(FRUIT_C, FRUIT_R)
    view, why = never.next_view(None)
    assert view is None and "IK failed for every" in why
    greedy = ViewPlanner(grid, FRUIT_C, STRAIGHT_ON, reach_all, settings=PlanSettings(min_gain=0.99))
    greedy.set_fruit(FRUIT_C, FRUIT_R)
    assert "below" in greedy.next_view(None)[1]
    spent = ViewPlanner(grid, FRUIT_C, STRAIGHT_ON, reach_all, settings=PlanSettings(max_views=1))
    spent.mark_visited(camera_at(0, 0, 0.4))
    assert "budget" in spent.next_view(None)[1]
    boxed = ViewPlanner(grid, FRUIT_C, STRAIGHT_ON, reach_all, stems=[((1.0, 0, -1), (1.0, 0, 1), 0.5)])
    assert "no candidate" in boxed.next_view(None)[1]


def test_planner_starts_no_view_that_would_overrun_the_time_left():
    grid = home_grid()
    planner = ViewPlanner(grid, FRUIT_C, STRAIGHT_ON, reach_all)
    planner.set_fruit(FRUIT_C, FRUIT_R)
    here = camera_at(0, 0, 0.4)
    unlimited, _ = planner.next_view(here)
    cost = planner.view_time_s(unlimited, here)
    s = planner.settings
    assert cost > s.view_overhead_s and planner.view_time_s(unlimited, unlimited.camera) == s.view_overhead_s
    limited, _ = planner.next_view(here, cost - 0.01)   # the best view no longer fits: a nearer one, or none
    assert limited is None or planner.view_time_s(limited, here) <= cost - 0.01
    view, why = planner.next_view(here, s.view_overhead_s - 0.01)
    assert view is None and "fits in the" in why and "time budget" in why
    _, named = planner.next_view(here, s.view_overhead_s - 0.01, "12 s limit")
    assert named.endswith("left of the 12 s limit")


def test_visited_views_are_observed_and_not_proposed_again():
    grid = home_grid()
    planner = ViewPlanner(grid, FRUIT_C, STRAIGHT_ON, reach_all)
    planner.set_fruit(FRUIT_C, FRUIT_R)
    first, _ = planner.next_view(None)
    grid.integrate(render(first.camera))
    planner.mark_visited(first.camera)
    assert planner.observed.sum() > 20
    second, _ = planner.next_view(first.camera)
    assert np.linalg.norm(second.camera[:3, 3] - first.camera[:3, 3]) > 0.05


def test_move_to_see_climbs_to_the_area_peak():
    mts = MoveToSee(step_deg=15, min_improvement_px=10, max_views=40)
    peak = (45.0, 30.0)

    def area(offset):
        return max(0.0, 3000.0 - 40.0 * np.hypot(offset[0] - peak[0], offset[1] - peak[1]))

    mts.record((0.0, 0.0), area((0.0, 0.0)))
    while True:
        probe, why = mts.next_probe()
        if probe is None:
            break
        mts.record(probe, area(probe))
    assert mts.best()[0] == peak and "local maximum" in why


def test_move_to_see_stops_without_a_gradient():
    mts = MoveToSee(step_deg=15, min_improvement_px=10, max_views=40)
    mts.record((0.0, 0.0), 0.0)
    probes = 0
    while True:
        probe, why = mts.next_probe()
        if probe is None:
            break
        probes += 1
        mts.record(probe, 0.0)
    assert probes == 4 and "no gradient" in why
    limited = MoveToSee(step_deg=15, min_improvement_px=10, max_views=2)
    limited.record((0.0, 0.0), 100.0)
    for _ in range(2):
        probe, _ = limited.next_probe()
        limited.record(probe, 50.0)
    assert "budget" in limited.next_probe()[1]


def test_a_kinematic_keyframe_becomes_a_metric_depth_frame_with_the_fruit_box():
    from eyeinhand.slam.geometry import Sim3
    from eyeinhand.slam.messages import make_keyframe
    from eyeinhand.viewplan.frames import fruit_depth_m, keyframe_depth_frame

    camera = camera_at(0, 0, 0.4)
    frame = render(camera, leaf=False)
    idepth = np.where(np.isfinite(frame.depth_m), 1.0 / frame.depth_m, -1.0)
    pose = Sim3(camera[:3, :3], camera[:3, 3], 1.0)
    kf = make_keyframe(3, 12.5, pose, (FX, FX, CX, CY), idepth, np.full((H, W), 1e-4), np.zeros((H, W)))
    ys, xs = np.nonzero(frame.fruit)
    box = (xs.min() * 8, ys.min() * 8, (xs.max() - xs.min() + 1) * 8, (ys.max() - ys.min() + 1) * 8)  # 640x480 px
    out = keyframe_depth_frame(kf, box)
    assert out.stamp_s == 12.5 and np.allclose(out.base_T_cam, camera, atol=1e-6)
    assert np.allclose(out.depth_m[frame.fruit], frame.depth_m[frame.fruit], rtol=1e-5)
    assert np.isnan(out.depth_m[~np.isfinite(frame.depth_m)]).all()   # no depth stays no depth
    assert out.fruit.sum() >= 0.9 * frame.fruit.sum()
    assert 0.4 - FRUIT_R < fruit_depth_m(out) < 0.4   # the median fruit pixel: between its nearest point and centre
    assert keyframe_depth_frame(kf).fruit is None


def test_cells_lists_the_occupied_and_fruit_cells_for_the_viewer():
    grid = OccupancyGrid(FRUIT_C, 0.6, 0.01)
    grid.integrate(render(camera_at(0, 0, 0.4), leaf=False))
    fruit = grid.cells(FRUIT)
    assert len(fruit) == grid.counts()["fruit"] > 0
    assert np.all(np.linalg.norm(fruit - FRUIT_C, axis=1) < FRUIT_R + 0.02)
    assert len(grid.cells(OCCUPIED)) == grid.counts()["occupied"]
