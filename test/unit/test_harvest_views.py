"""PlanView and MoveToSee (eyeinhand.harvest.views) in the kinematic fake world of test_harvest, with a broad leaf
5 cm in front of the fruit that hides it from home and from the scan waypoints, and synthetic depth frames of that
leaf and fruit (test_viewplan.render) as the map's source."""
from __future__ import annotations

import numpy as np
from test_harvest import FakeWorld, config, run_cycle
from test_viewplan import leaf_hides, render

from eyeinhand.harvest import views
from eyeinhand.harvest.machine import build_machine

FRUIT = (1.10, -0.50, 0.20)


class LeafWorld(FakeWorld):
    """The fruit behind a leaf; depth frames at ``frame_hz`` until ``frames_until`` (sim time)."""

    def __init__(self, **kwargs):
        super().__init__(fruit=FRUIT, **kwargs)
        self.hidden = lambda w: leaf_hides((w.pose @ w.tip_T_cam)[:3, 3], w.fruit)
        self.frames = []
        self.frame_hz = 2.0
        self.frames_until = float("inf")
        self.next_depth = 0.0
        self.reach = lambda target: target[0, 3] <= self.reach_x
        self.state = ""

    def _step(self, dt):
        super()._step(dt)
        if self.t >= self.next_depth and self.t < self.frames_until:
            self.next_depth = self.t + 1.0 / self.frame_hz
            self.frames.append(render(self.pose @ self.tip_T_cam, fruit_c=self.fruit, stamp=self.t))

    def depth_frames(self, since_s):
        return [f for f in self.frames if f.stamp_s > since_s]

    def reachable(self, target):
        self.reach_checks += 1
        return self.reach(target)


def views_config(**overrides):
    return config(transitions_file="transitions_views.yaml", **overrides)


def run(world, cfg, on_state=None) -> dict:
    """One cycle; {state label: sim time it was first entered}; ``on_state(label)`` on every entry."""
    machine = build_machine(world, cfg)
    times = {}

    def on_start(label, ud):
        times.setdefault(label, world.t)
        world.state = label
        if on_state is not None:
            on_state(label)
        if label == "Ready" and "MoveToHome" in times:
            world.stop = True

    machine.register_start_cb(on_start)
    machine.execute()
    return times


def test_the_fixed_scan_does_not_see_the_fruit_behind_the_leaf():
    world = LeafWorld()
    _, trace, _ = run_cycle(world)
    assert "VisualServo" not in trace
    assert any("no fruit seen" in m for _, m in world.logs)


def test_plan_view_finds_the_fruit_and_the_servo_reaches_it():
    world = LeafWorld()
    machine, trace, _ = run_cycle(world, views_config())
    assert trace[trace.index("PlanView") + 1] == "VisualServo"
    assert "Error" not in trace
    views = [m for _, m in world.logs if m.startswith("PlanView: view ")]
    assert 1 <= len(views) <= 6
    search = machine.userdata.get("view_search")
    assert search["views"] == len(views) and search["outcome"] == "fruit found" and 0 < search["time_s"] < 15
    assert world.stop_distance_m() < 0.06 and world.lateral_error_m() < 0.01


def test_no_depth_frames_is_no_map_with_one_line():
    world = LeafWorld()
    world.frames_until = 0.0   # no depth source
    _, trace, _ = run_cycle(world, views_config())
    assert trace[trace.index("PlanView") + 1] == "Error"
    lines = [m for _, m in world.logs if "no depth frame" in m]
    assert len(lines) == 2 and "lsd_slam" in lines[0]   # PlanView's warning, then Error's line


def test_a_map_without_new_frames_after_a_view_is_stale():
    world = LeafWorld()

    def stop_frames(label):
        if label == "PlanView":
            world.frames_until = world.t   # the depth source dies as the search starts: the scan's frames only

    times = run(world, views_config(), stop_frames)
    assert "Error" in times and "VisualServo" not in times
    assert any("the map is stale" in m for _, m in world.logs)


def test_ik_failing_for_every_view_ends_with_the_reason_within_20_s():
    world = LeafWorld()
    world.reach = lambda target: False
    _, trace, _ = run_cycle(world, views_config())
    assert trace[trace.index("PlanView") + 1] == "Error"
    assert any("IK failed for every" in m for _, m in world.logs)


def test_no_reachable_view_ends_with_the_reason_within_20_s():
    world = LeafWorld()
    # only views near straight on are reachable (the fruit at the reach limit), and the leaf hides it from all
    world.reach = lambda target: float(np.max(np.abs(target[1:3, 3] - np.array(FRUIT)[1:]))) < 0.06
    times = run(world, views_config())
    assert times["Error"] - times["PlanView"] < 20.0
    assert "VisualServo" not in times
    assert any(m.startswith("PlanView: fruit not found") for _, m in world.logs)


def test_the_search_stops_at_its_time_limit_even_during_a_move(monkeypatch):
    original = views.settings
    limit = 1.2   # shorter than the fake world's first move and look (2.8 s), longer than the estimates (0 s)
    monkeypatch.setattr(views, "settings", lambda: {**original(), "max_time_s": limit, "view_overhead_s": 0.0,
                                                    "move_s_per_m": 0.0, "move_s_per_rad": 0.0})
    world = LeafWorld()
    machine, trace, _ = run_cycle(world, views_config())
    assert trace[trace.index("PlanView") + 1] == "Error"
    assert any("stopped at the time limit" in m for _, m in world.logs)
    assert any("time limit of" in m and m.startswith("PlanView: fruit not found") for _, m in world.logs)
    search = machine.userdata.get("view_search")
    assert limit <= search["time_s"] <= limit + 0.2   # the move was stopped at the limit, not run to its end


def test_a_fruit_that_moves_between_views_is_servoed_from_the_newest_view(monkeypatch):
    original = views.settings
    monkeypatch.setattr(views, "settings", lambda: {**original(), "good_area_px": 10_000_000})  # keep planning
    world = LeafWorld()
    step = world._step

    def push_once_seen(dt):   # lift the fruit above the leaf as the planner leaves for its second view
        step(dt)
        if not world.pushed and any(m.startswith("PlanView: view 2") for _, m in world.logs):
            world.pushed = True
            world.fruit = world.fruit + np.array([0.0, 0.0, 0.08])

    world.pushed = False
    world._step = push_once_seen
    times = run(world, views_config())
    assert world.pushed and "VisualServo" in times and "Error" not in times
    assert any("the fruit moved" in m for _, m in world.logs)


def test_move_to_see_ends_in_a_clear_state():
    world = LeafWorld()
    _, trace, _ = run_cycle(world, config(transitions_file="transitions_mts.yaml"))
    nxt = trace[trace.index("MoveToSee") + 1]
    assert nxt in ("VisualServo", "Error")
    if nxt == "Error":
        assert any(m.startswith("MoveToSee: fruit not found") for _, m in world.logs)
    probes = sum(1 for _, m in world.logs if "MoveToSee probe" in m and "preempted" in m)
    assert probes == 0


def test_a_fruit_the_scan_saw_well_goes_straight_to_the_servo():
    world = LeafWorld()
    world.hidden = lambda w: False   # no leaf in the way
    machine, trace, _ = run_cycle(world, views_config())
    assert trace[trace.index("PlanView") + 1] == "VisualServo" and "Error" not in trace
    assert machine.userdata.get("view_search")["views"] == 0
    assert any("no views needed" in m for _, m in world.logs)


def test_a_search_that_never_sees_the_fruit_ends_at_the_unseen_limit(monkeypatch):
    original = views.settings
    monkeypatch.setattr(views, "settings", lambda: {**original(), "max_time_s": 60.0, "unseen_time_s": 8.0})
    world = LeafWorld()
    world.hidden = lambda w: True   # no view sees past the leaves
    machine, trace, _ = run_cycle(world, views_config())
    assert trace[trace.index("PlanView") + 1] == "Error"
    reason = [m for _, m in world.logs if m.startswith("PlanView: fruit not found")]
    assert len(reason) == 1 and "8 s limit for a search that has not seen the fruit" in reason[0]
    search = machine.userdata.get("view_search")
    assert search["views"] >= 1 and search["time_s"] <= 8.0   # no view started that its estimate put past the limit


def test_once_a_view_has_seen_the_fruit_the_search_may_go_on_to_the_hard_limit(monkeypatch):
    original = views.settings
    unseen = 3.0   # about one view of the fake world: the views after the sighting end past it
    monkeypatch.setattr(views, "settings", lambda: {**original(), "good_area_px": 10_000_000, "unseen_time_s": unseen,
                                                    "max_time_s": 30.0, "view_overhead_s": 0.0,
                                                    "move_s_per_m": 0.0, "move_s_per_rad": 0.0})
    world = LeafWorld()
    machine, trace, _ = run_cycle(world, views_config())
    assert trace[trace.index("PlanView") + 1] == "VisualServo"
    search = machine.userdata.get("view_search")
    assert search["outcome"] == "fruit found" and unseen < search["time_s"] <= 30.0 and search["views"] >= 2


def test_a_fruit_estimate_outside_the_region_moves_along_its_ray_into_it():
    world = LeafWorld()
    state = views.PlanView(world, config())
    centre = np.array(FRUIT)
    camera = np.eye(4)
    camera[:3, 3] = centre + np.array([-0.4, 0.1, 0.0])
    far = camera[:3, 3] + 3.0 * (centre - camera[:3, 3])     # on the ray, far behind the fruit (depth from a part)
    moved = state.in_region(far, camera, centre)
    assert np.linalg.norm(moved - centre) < 1e-9            # the ray passes through the centre
    near = centre + np.array([0.02, 0.0, 0.0])
    assert np.allclose(state.in_region(near, camera, centre), near)   # within the region: kept


def test_a_fruit_seen_only_in_part_is_not_handed_to_the_servo(monkeypatch):
    original = views.settings
    # every sighting of the fake world is under min_seen_px: a glimpse that steers the planner only
    monkeypatch.setattr(views, "settings", lambda: {**original(), "min_seen_px": 9_000_000,
                                                    "good_area_px": 10_000_000})
    world = LeafWorld()
    _, trace, _ = run_cycle(world, views_config())
    assert trace[trace.index("PlanView") + 1] == "Error" and "VisualServo" not in trace
    assert any(m.startswith("PlanView: fruit not found (seen only in part") for _, m in world.logs)
    _, trace, _ = run_cycle(LeafWorld(), config(transitions_file="transitions_mts.yaml"))
    assert "VisualServo" not in trace


def test_the_servo_starts_from_the_view_as_seen_when_the_turned_view_is_out_of_reach():
    from types import SimpleNamespace

    from eyeinhand.harvest import geometry

    world = LeafWorld()
    state = views.PlanView(world, config())
    camera = geometry.camera_looking_at(np.array(FRUIT) + np.array([-0.3, 0.1, 0.0]), np.array(FRUIT))
    seen = views.Seen(5000, camera, np.array(FRUIT) + np.array([0.0, -0.05, 0.0]))   # off the view's axis
    ud = SimpleNamespace()
    state.hand_off(ud, seen, "test")
    turned = ud.best_pose
    assert not np.allclose(turned, geometry.tip_for_camera(camera, world.tip_T_cam))
    world.reachable = lambda target: False
    state.hand_off(ud, seen, "test")
    assert np.allclose(ud.best_pose, geometry.tip_for_camera(camera, world.tip_T_cam))
    assert "out of reach" in world.logs[-1][1]
