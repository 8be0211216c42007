"""The harvest states against a kinematic fake world: no ROS, a simulated clock, a projected fruit.

The fake arm moves its end effector in straight lines at a bounded speed, refuses poses beyond its
reach like Baxter's IK, and carries the URDF's eye-in-hand camera; the fake camera projects a
spherical fruit; the fake servo node evaluates the IBVS law. Everything the states decide comes from
these images, never from the fruit's true position.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation, Slerp

from eyeinhand.arm import poses
from eyeinhand.geometry import invert, pose_matrix
from eyeinhand.harvest import settings
from eyeinhand.harvest.machine import build_machine
from eyeinhand.harvest.ports import Features, HarvestFault, HarvestPorts, MoveHandle, MoveOutcome
from eyeinhand.servo.ibvs import interaction_matrix

FX, CX, CY, W, H = 517.0, 320.0, 240.0, 640, 480


def urdf_hand_eye() -> np.ndarray:
    """right_gripper -> eih_camera_optical as in urdf/baxter.urdf (rpy = extrinsic xyz)."""
    mount = np.eye(4)
    mount[:3, :3] = Rotation.from_euler("xyz", [0, -math.pi / 2, 0]).as_matrix()
    mount[:3, 3] = [-0.05, 0, 0]
    optical = np.eye(4)
    optical[:3, :3] = Rotation.from_euler("xyz", [-math.pi / 2, 0, -math.pi / 2]).as_matrix()
    return mount @ optical


class FakeMove(MoveHandle):
    def __init__(self, world, target):
        self.world = world
        self.start = world.pose.copy()
        self.target = target
        self.t0 = world.t
        dist = poses.position_distance(self.start, target)
        self.duration = max(dist / world.move_speed, 0.2)
        rots = Rotation.from_matrix([self.start[:3, :3], target[:3, :3]])
        self.slerp = Slerp([0.0, 1.0], rots)
        self.reachable = target[0, 3] <= world.reach_x
        self.cancelled = False
        self.finished = not self.reachable

    def step(self):
        if self.finished or self.cancelled:
            return
        s = min((self.world.t - self.t0) / self.duration, 1.0)
        pose = np.eye(4)
        pose[:3, :3] = self.slerp([s]).as_matrix()[0]
        pose[:3, 3] = self.start[:3, 3] + s * (self.target[:3, 3] - self.start[:3, 3])
        self.world.pose = pose
        self.finished = s >= 1.0

    def done(self):
        return self.finished or self.cancelled

    def outcome(self):
        if not self.reachable:
            return MoveOutcome(False, "IK found no solution")
        if self.cancelled:
            return MoveOutcome(False, "preempted", preempted=True)
        return MoveOutcome(True)

    def cancel(self):
        self.cancelled = True
        self.world.cancels += 1


class FakeWorld(HarvestPorts):
    def __init__(self, fruit=(1.10, -0.50, 0.20), radius=0.045, reach_x=1.06):
        self.t = 0.0
        self.pose = pose_matrix([0.55, -0.6, 0.1], [0.0, 0.7071068, 0.0, 0.7071068])
        self.fruit = np.array(fruit, float)
        self.radius = radius
        self.reach_x = reach_x
        self.move_speed = 0.25
        self.servo_speed = 0.08
        self.tip_T_cam = urdf_hand_eye()
        self.missing = []
        self.start_requests = ["start"]
        self.stop = False
        self.pause_window = None
        self.detection_dead_after = None
        self.camera_dead_after = None  # no images: no features and no camera_info
        self.detection_frozen = None  # (from, to): no new frames in this window
        self.controller_dead_after = None  # the robot controller stops: no heartbeat, servo goals not followed
        self.hidden = lambda world: False  # occlusion model: True hides the fruit
        self.events = []  # (time, fn)
        self.move = None
        self.servo_goal = None
        self.servo_goals = []
        self.servo_goal_times = []
        self.servo_stops = []  # when the servo stream was stopped (the fake arm stops at once)
        self.features = None
        self.next_frame = 0.0
        self.cancels = 0
        self.logs = []
        self.history = []
        self.ik_failed = False
        self.reach_checks = 0

    # --- clock ----------------------------------------------------------------------------------
    def now(self):
        return self.t

    def sleep(self, seconds):
        end = self.t + max(seconds, 1e-3)
        while self.t < end - 1e-12:
            dt = min(0.01, end - self.t)
            self.t += dt
            self._step(dt)
        if self.t > 600.0:
            raise RuntimeError("fake world ran for 600 s: the machine hangs")

    def _step(self, dt):
        for event in [e for e in self.events if e[0] <= self.t]:
            self.events.remove(event)
            event[1](self)
        if self.controller_dead():
            pass
        elif self.move is not None:
            self.move.step()
        elif self.servo_goal is not None:
            offset = self.servo_goal[:3, 3] - self.pose[:3, 3]
            dist = np.linalg.norm(offset)
            self.ik_failed = self.servo_goal[0, 3] > self.reach_x
            if not self.ik_failed:
                step = min(dist, self.servo_speed * dt)
                pose = self.servo_goal.copy()
                pose[:3, 3] = self.pose[:3, 3] + (offset / dist * step if dist > 0 else 0)
                self.pose = pose
        self.history.append((self.t, self.pose.copy()))
        if self.t >= self.next_frame:
            self.next_frame = self.t + 0.05
            dead = any(after is not None and self.t >= after for after in (self.detection_dead_after,
                                                                            self.camera_dead_after))
            frozen = self.detection_frozen is not None and self.detection_frozen[0] <= self.t < self.detection_frozen[1]
            if not dead and not frozen:
                self.features = self._render()

    def camera_silent_s(self):
        return 0.0 if self.camera_dead_after is None else max(self.t - self.camera_dead_after, 0.0)

    def _render(self) -> Features:
        cam = self.pose @ self.tip_T_cam
        p = invert(cam) @ np.append(self.fruit, 1.0)
        d = float(np.linalg.norm(p[:3]))
        if p[2] <= self.radius or self.hidden(self) or d <= self.radius:
            return Features(self.t, False, image_width=W, image_height=H)
        u, v = FX * p[0] / p[2] + CX, FX * p[1] / p[2] + CY
        r_px = FX * self.radius / math.sqrt(d * d - self.radius ** 2)
        xs, ys = np.meshgrid(np.arange(2, W, 4), np.arange(2, H, 4))
        inside = (xs - u) ** 2 + (ys - v) ** 2 <= r_px ** 2
        area = int(inside.sum()) * 16
        if area == 0:
            return Features(self.t, False, image_width=W, image_height=H)
        return Features(self.t, True, float(xs[inside].mean()), float(ys[inside].mean()), area, (0, 0, 0, 0), W, H)

    # --- ports ----------------------------------------------------------------------------------
    def shutdown_requested(self):
        return self.stop

    def paused(self):
        return self.pause_window is not None and self.pause_window[0] <= self.t < self.pause_window[1]

    def take_start_request(self):
        return self.start_requests.pop(0) if self.start_requests else None

    def missing_requirements(self):
        return list(self.missing)

    def hand_eye(self):
        return self.tip_T_cam

    def endpoint(self):
        return self.pose.copy()

    def endpoint_at(self, stamp_s):
        for t, pose in reversed(self.history):
            if t <= stamp_s + 1e-9:
                return pose.copy()
        return self.pose.copy()

    def move_to(self, target):
        self.servo_goal = None
        self.move = FakeMove(self, target)
        return self.move

    def reachable(self, target):
        self.reach_checks += 1
        return target[0, 3] <= self.reach_x

    def send_servo_goal(self, target):
        self.move = None
        if self.servo_goals:
            prev = self.servo_goals[-1]
            assert np.linalg.norm(target[:3, 3] - prev[:3, 3]) < 0.5
        self.servo_goal = target
        self.servo_goals.append(target.copy())
        self.servo_goal_times.append(self.t)

    def stop_servo(self):
        self.servo_goal = None
        self.servo_stops.append(self.t)

    def servo_status(self):
        return "ik_failed: beyond reach" if self.ik_failed else "tracking"

    def controller_dead(self):
        return self.controller_dead_after is not None and self.t >= self.controller_dead_after

    def controller_heartbeat(self):  # the MoveArm server's status at 5 Hz, until the controller dies
        last = min(self.t, self.controller_dead_after) if self.controller_dead_after is not None else self.t
        return math.floor(last / 0.2 + 1e-9) * 0.2

    def latest_features(self):
        return self.features

    def servo_initialize(self):
        pass

    def servo_velocity(self, features, depth_m):
        x, y = (features.cog_x - CX) / FX, (features.cog_y - CY) / FX
        return -0.3 * np.linalg.pinv(interaction_matrix(x, y, depth_m)) @ np.array([x, y])

    def camera_intrinsics(self):
        return FX, CX, CY

    def fruit_depth(self):
        return None

    def log(self, level, message):
        self.logs.append((level, message))

    # --- measures -------------------------------------------------------------------------------
    def lateral_error_m(self):
        cam = self.pose @ self.tip_T_cam
        p = invert(cam) @ np.append(self.fruit, 1.0)
        return float(math.hypot(p[0], p[1]))

    def stop_distance_m(self):
        cam = self.pose @ self.tip_T_cam
        return float(np.linalg.norm(cam[:3, 3] - self.fruit)) - self.radius


def config(**overrides):
    cfg = settings.merged({"plant_position_m": [1.17, -0.50],
                           "home_pose": [0.70, -0.50, 0.20, 0.0, 0.7071068, 0.0, 0.7071068], **overrides})
    return cfg


def run_cycle(world, cfg=None, cycles=1):
    """Run the machine until it has come back to Ready ``cycles`` times after starting; returns the trace."""
    machine = build_machine(world, cfg or config())
    trace = []
    ready_count = {"n": 0}

    def on_start(label, ud):
        trace.append((label, round(world.t, 2)))
        if label == "Ready":
            ready_count["n"] += 1
            if ready_count["n"] > cycles:
                world.stop = True

    machine.register_start_cb(on_start)
    outcome = machine.execute()
    return machine, [label for label, _ in trace], outcome


def test_settings_defaults_are_valid():
    cfg = settings.defaults()
    assert cfg["forward_speed_mps"] == 0.03 and cfg["servo_rate_hz"] == 20.0 and cfg["home_distance_m"] == 0.40


def test_full_cycle_reaches_the_fruit_centred_at_the_standoff():
    world = FakeWorld()
    machine, states, outcome = run_cycle(world)
    assert outcome == "shutdown"
    assert states == ["ColdBoot", "Ready", "MoveToHome", "ScanPlant", "VisualServo", "Ready"]
    result = machine.userdata["servo_result"]
    assert result["reason"].startswith("fruit reached")
    assert world.lateral_error_m() <= 0.010
    assert 0.0 <= world.stop_distance_m() <= 0.060
    # the streamed goals never ask for more than the configured camera speed (its cap grows with the schedule)
    cfg = config()
    goals = np.array([g[:3, 3] for g in world.servo_goals])
    step = np.linalg.norm(np.diff(goals, axis=0), axis=1)
    lever = 0.06 * cfg["max_angular_speed_radps"]  # gripper displacement from camera rotation (5 cm offset)
    cap = cfg["max_linear_speed_mps"] + cfg["approach_max_speed_mps"] - cfg["forward_speed_mps"]
    assert step.max() <= (cap + lever) / cfg["servo_rate_hz"] + 1e-9


def test_computed_home_is_040_m_in_front_of_the_plant():
    world = FakeWorld()
    cfg = config(home_pose=[])
    from eyeinhand.harvest.states import MoveToHome
    state = MoveToHome(world, cfg)
    camera = state.home_camera()
    plant = np.array([1.17, -0.50, cfg["scan_height_m"]])
    assert np.isclose(np.linalg.norm(plant - camera[:3, 3]), 0.40)
    assert np.isclose(camera[2, 3], cfg["scan_height_m"])
    axis = camera[:3, 2]
    np.testing.assert_allclose(axis, (plant - camera[:3, 3]) / 0.40, atol=1e-12)  # looking at the stem
    assert camera[2, 1] < 0  # image y down


def test_coldboot_names_what_is_missing_then_error_then_ready():
    world = FakeWorld()
    world.missing = ["node /fruit_detection_node", "service /request_right_endpoint_state"]
    world.start_requests = []
    machine, states, _ = run_cycle(world, config(coldboot_timeout_s=1.0), cycles=0)
    assert states[:3] == ["ColdBoot", "Error", "Ready"]
    errors = [m for level, m in world.logs if level == "error"]
    assert "node /fruit_detection_node" in errors[0] and "service /request_right_endpoint_state" in errors[0]


def test_no_fruit_in_any_view_goes_back_to_ready():
    world = FakeWorld()
    world.hidden = lambda w: True
    _, states, _ = run_cycle(world)
    assert states == ["ColdBoot", "Ready", "MoveToHome", "ScanPlant", "Ready"]


def test_scan_keeps_the_pose_with_the_largest_area():
    world = FakeWorld()
    # the fruit is hidden from the frontal view (camera y -0.50) and visible only from the -10 deg waypoint
    # (y -0.42), the one nearer the robot's centre
    world.hidden = lambda w: (w.pose @ w.tip_T_cam)[1, 3] < -0.45
    machine, states, _ = run_cycle(world)
    assert states[:5] == ["ColdBoot", "Ready", "MoveToHome", "ScanPlant", "VisualServo"]
    best = machine.userdata["best_pose"] @ world.tip_T_cam
    assert best[1, 3] >= -0.45


def test_detection_dying_mid_servo_goes_through_error_to_ready():
    world = FakeWorld()
    world.events.append((0.0, lambda w: None))

    def kill_when_servoing(w):
        w.detection_dead_after = w.t

    machine = build_machine(world, config())
    trace = []

    def on_start(label, ud):
        trace.append((label, world.t))
        if label == "VisualServo":
            world.events.append((world.t + 3.0, kill_when_servoing))
        if label == "Ready" and len(trace) > 2:
            world.stop = True

    machine.register_start_cb(on_start)
    machine.execute()
    labels = [label for label, _ in trace]
    assert labels[-3:] == ["VisualServo", "Error", "Ready"]
    t_servo = [t for label, t in trace if label == "VisualServo"][-1]
    t_ready = trace[-1][1]
    assert t_ready - (t_servo + 3.0) < 2.0  # detected within feature_timeout plus a tick
    assert any("fruit_detection_node" in m for level, m in world.logs if level == "error")


def test_a_dead_camera_mid_servo_is_an_error_naming_the_camera_node_not_detection():
    world = FakeWorld()

    def kill(w):
        w.camera_dead_after = w.t

    machine, trace, killed_at = servo_with_event(world, kill)
    assert [label for label, _ in trace][-3:] == ["VisualServo", "Error", "Ready"]
    errors = [m for level, m in world.logs if level == "error"]
    assert len(errors) == 1 and "image_acquisition_node" in errors[0] and "fruit_detection_node" not in errors[0]


def test_fruit_leaving_view_recovers_at_last_pose_then_rescans_bounded():
    world = FakeWorld()
    servo_started = {}

    def hidden(w):
        return "t" in servo_started and w.t > servo_started["t"] + 2.0

    world.hidden = hidden
    machine = build_machine(world, config(max_recoveries=1))
    trace = []

    def on_start(label, ud):
        trace.append(label)
        if label == "VisualServo" and "t" not in servo_started:
            servo_started["t"] = world.t
        if label == "Ready" and len(trace) > 2:
            world.stop = True

    machine.register_start_cb(on_start)
    machine.execute()
    assert trace[:6] == ["ColdBoot", "Ready", "MoveToHome", "ScanPlant", "VisualServo", "RecoverView"]
    assert trace[6] == "ScanPlant"  # still lost: scan again
    assert trace[-1] == "Ready"
    assert trace.count("RecoverView") <= 1 + 1


def test_recovery_finds_fruit_again_and_resumes_servo():
    world = FakeWorld()
    window = {}

    def hidden(w):
        return "t" in window and window["t"] + 2.0 < w.t < window["t"] + 3.5

    world.hidden = hidden
    machine = build_machine(world, config())
    trace = []

    def on_start(label, ud):
        trace.append(label)
        if label == "VisualServo" and "t" not in window:
            window["t"] = world.t
        if label == "Ready" and len(trace) > 2:
            world.stop = True

    machine.register_start_cb(on_start)
    machine.execute()
    assert trace == ["ColdBoot", "Ready", "MoveToHome", "ScanPlant", "VisualServo", "RecoverView", "VisualServo",
                     "Ready"]
    assert world.lateral_error_m() <= 0.010


def test_pushed_fruit_is_followed():
    world = FakeWorld()
    machine = build_machine(world, config())
    pushed = {}

    def on_start(label, ud):
        if label == "VisualServo" and not pushed:
            pushed["t"] = world.t
            # spread over 0.5 s in 20 Hz steps, like the simulator's push: the tracking gate follows it
            step = np.array([0.0, 0.004, 0.002])
            for k in range(10):
                world.events.append((world.t + 2.0 + 0.05 * k, lambda w: w.fruit.__iadd__(step)))
        if label == "Ready" and pushed:
            world.stop = True

    machine.register_start_cb(on_start)
    machine.execute()
    np.testing.assert_allclose(world.fruit, [1.10, -0.46, 0.22])
    assert machine.userdata["servo_result"]["reason"].startswith("fruit reached")
    assert machine.userdata["servo_result"]["refused_jumps"] == 0
    assert not any("refused" in m for _, m in world.logs)
    assert world.lateral_error_m() <= 0.010


def test_pause_during_a_move_holds_and_resumes():
    world = FakeWorld()
    world.pause_window = (1.0, 3.0)
    _, states, _ = run_cycle(world)
    assert states == ["ColdBoot", "Ready", "MoveToHome", "ScanPlant", "VisualServo", "Ready"]
    assert world.cancels >= 1
    held = [pose[:3, 3] for t, pose in world.history if 1.05 <= t <= 2.95]
    assert np.ptp(np.array(held), axis=0).max() < 1e-9


def test_unreachable_waypoint_is_skipped_all_unreachable_is_an_error():
    wide = config(scan_angles_deg=[0.0, 35.0, -35.0])  # side waypoints well apart from home
    world = FakeWorld(reach_x=0.72)  # only the home pose and nothing deeper
    _, states, _ = run_cycle(world, wide)
    assert states[:4] == ["ColdBoot", "Ready", "MoveToHome", "ScanPlant"]
    assert any("skipped" in m for level, m in world.logs if level == "warn")
    world = FakeWorld(reach_x=0.5)
    _, states, _ = run_cycle(world, wide)
    assert states[:4] == ["ColdBoot", "Ready", "MoveToHome", "Error"]


def test_fruit_out_of_reach_stops_at_full_extension():
    world = FakeWorld(fruit=(1.10, -0.50, 0.20), reach_x=0.90)
    machine, states, _ = run_cycle(world)
    assert states[-2:] == ["VisualServo", "Ready"]
    assert machine.userdata["servo_result"]["reason"] == "arm fully extended"


def test_a_state_raising_goes_to_error_not_hang():
    world = FakeWorld()

    def boom(target):
        raise HarvestFault("robot_control_right_arm is gone")

    world.move_to = boom
    _, states, _ = run_cycle(world)
    assert states[:4] == ["ColdBoot", "Ready", "MoveToHome", "Error"]
    assert any("robot_control_right_arm is gone" in m for level, m in world.logs if level == "error")


@pytest.mark.parametrize("bad", [{"scan_angles_deg": [95.0]}, {"home_pose": [1, 2, 3]}])
def test_bad_geometry_is_an_error_with_the_reason(bad):
    world = FakeWorld()
    _, states, _ = run_cycle(world, config(**bad))
    assert "Error" in states


def test_scan_prefers_the_largest_view_whose_approach_is_reachable():
    world = FakeWorld(fruit=(1.10, -0.50, 0.20), reach_x=1.10)
    # the side views (camera y > -0.30) see more fruit than the frontal one, but their approach is out of reach
    reach = world.reach_x

    def reachable(target):  # only a roughly frontal approach (optical axis near base +x) reaches the fruit
        world.reach_checks += 1
        return target[0, 3] <= reach and abs((target @ world.tip_T_cam)[1, 2]) < 0.2

    world.reachable = reachable
    original = world._render

    def render():
        f = original()
        cam_y = (world.pose @ world.tip_T_cam)[1, 3]
        if f.found and cam_y > -0.30:
            return Features(f.stamp_s, True, f.cog_x, f.cog_y, f.size_px * 3, f.bbox, f.image_width, f.image_height)
        return f

    world._render = render
    machine, states, _ = run_cycle(world, config(scan_angles_deg=[0.0, 35.0, -35.0]))
    assert world.reach_checks >= 2
    best = machine.userdata["best_pose"] @ world.tip_T_cam
    assert best[1, 3] < -0.30 and abs(best[1, 2]) < 0.2  # not the larger but unreachable side view
    assert states[-1] == "Ready" and machine.userdata["servo_result"]["reason"].startswith("fruit reached")


def test_rotation_as_translation_moves_the_image_point_alike():
    from eyeinhand.harvest.states import rotation_as_translation
    for u, v in [(330.0, 250.0), (400.0, 200.0), (250.0, 300.0)]:
        features = Features(0.0, True, u, v, 5000)
        x, y = (u - CX) / FX, (v - CY) / FX
        L = interaction_matrix(x, y, 0.3)
        velocity = -0.3 * np.linalg.pinv(L) @ np.array([x, y])
        translated = rotation_as_translation(velocity, features, FX, (CX, CY), 0.3)
        np.testing.assert_allclose(translated[3:], 0.0)
        # same image motion up to the neglected cross terms (x*y*w), small near the centre
        np.testing.assert_allclose(L @ translated, L @ velocity, atol=0.02 * np.abs(L @ velocity).max() + 1e-6)


def test_partly_occluded_fruit_is_not_placed_far_behind_the_real_one():
    """A sliver's area underestimates the fruit's size; its extent does not, so the depth stays near the truth."""
    from eyeinhand.harvest.base import apparent_radius_px, depth_from_size
    radius_m, depth_m = 0.045, 0.35
    true_radius_px = FX * radius_m / math.sqrt(depth_m ** 2 - radius_m ** 2)
    xs, ys = np.meshgrid(np.arange(W) - CX, np.arange(H) - CY)
    disc = xs ** 2 + ys ** 2 <= true_radius_px ** 2
    sliver = disc & (xs > 0.6 * true_radius_px)  # a leaf hides all but a vertical strip at the fruit's right edge
    rows, cols = np.nonzero(sliver)
    bbox = (int(cols.min()), int(rows.min()), int(cols.ptp()) + 1, int(rows.ptp()) + 1)
    area = int(sliver.sum())
    area_only = depth_from_size(radius_m, apparent_radius_px(area), FX)
    with_extent = depth_from_size(radius_m, apparent_radius_px(area, bbox), FX)
    assert area_only > 2.0 * depth_m  # the area-equivalent radius of the sliver places the fruit far behind
    # ~14 % visible (the high-occlusion scenes show 10-37 %): the strip's height is a 1.6 R chord
    assert 0.95 * depth_m <= with_extent < 1.3 * depth_m
    whole_rows, whole_cols = np.nonzero(disc)
    whole_bbox = (0, 0, int(whole_cols.ptp()) + 1, int(whole_rows.ptp()) + 1)
    assert abs(depth_from_size(radius_m, apparent_radius_px(int(disc.sum()), whole_bbox), FX) - depth_m) < 0.02


def test_scan_waypoint_with_elevation_looks_down_at_the_stem_from_the_same_distance():
    from eyeinhand.errors import ConfigError
    from eyeinhand.harvest import geometry
    plant, origin, height, radius = (1.17, -0.50), (0.064, -0.259), 0.25, 0.40
    level, above = geometry.scan_camera_poses(plant, height, origin, radius, [0.0, [0.0, 25.0]])
    stem = np.array([plant[0], plant[1], height])
    assert np.linalg.norm(above[:3, 3] - stem) == pytest.approx(radius)
    assert above[2, 3] - height == pytest.approx(radius * math.sin(math.radians(25.0)))
    assert np.allclose(above[:3, 2], (stem - above[:3, 3]) / radius)  # optical axis on the stem point
    assert np.allclose(above[:2, 3], stem[:2] + math.cos(math.radians(25.0)) * (level[:2, 3] - stem[:2]))
    with pytest.raises(ConfigError):
        geometry.scan_camera_poses(plant, height, origin, radius, [[0.0, 70.0]])


def test_no_approach_reaching_the_standoff_takes_the_view_that_gets_nearest():
    """Two views see the fruit; neither approach reaches the stand-off; the smaller one gets nearer and wins."""
    from eyeinhand.harvest import geometry
    from eyeinhand.harvest.states import ScanPlant, View
    world = FakeWorld(fruit=(1.10, -0.50, 0.20))
    cfg = config()
    tip_T_cam = world.tip_T_cam
    standoff = cfg["nominal_fruit_radius_m"] + cfg["standoff_m"]
    short_m = {"big": 0.065, "small": 0.025}  # how far short of the stand-off each approach ends

    def camera_at(offset):
        return geometry.camera_looking_at(world.fruit + np.asarray(offset, float), world.fruit)

    # neither is frontal (both > 15 deg off the home axis, base +x): the frontal fallback does not decide
    cams = {"big": camera_at([-0.30, 0.20, 0.0]), "small": camera_at([-0.30, -0.12, 0.10])}

    def reachable(tip):
        world.reach_checks += 1
        cam = tip @ tip_T_cam
        name = "big" if cam[1, 3] > world.fruit[1] else "small"
        return np.linalg.norm(cam[:3, 3] - world.fruit) >= standoff + short_m[name] - 1e-6

    world.reachable = reachable
    views = []
    for name, area in (("big", 9000), ("small", 3000)):
        rel = invert(cams[name]) @ np.append(world.fruit, 1.0)
        d = float(np.linalg.norm(rel[:3]))
        r_px = FX * world.radius / math.sqrt(d * d - world.radius ** 2)
        views.append(View(area, (FX * rel[0] / rel[2] + CX, FX * rel[1] / rel[2] + CY),
                          cams[name] @ invert(tip_T_cam), r_px))
    area, start_tip = ScanPlant(world, cfg).choose_view(views, tip_T_cam)
    start = start_tip @ tip_T_cam
    # both reachable: the level view wins over the larger tilted one
    assert world.reach_checks == 2 + 4 + 2  # stand-off of both, then 20 mm steps back (pruned by the best so far)
    short_m.update(big=0.0, small=0.0)
    assert ScanPlant(world, cfg).choose_view([views[0]._replace(area_px=3000), views[1]._replace(area_px=9000)],
                                             tip_T_cam)[0] == 3000
    assert world.reach_checks == 8 + 1  # a view reaching the stand-off costs one IK check
    assert area == 3000 and np.allclose(start[:3, 3], cams["small"][:3, 3], atol=1e-9)
    axis_to_fruit = (world.fruit - start[:3, 3]) / np.linalg.norm(world.fruit - start[:3, 3])
    assert np.allclose(start[:3, 2], axis_to_fruit, atol=1e-6)  # aimed at the (exactly estimated) fruit
    assert any("gets nearest" in message for _, message in world.logs)


def test_triangulation_of_rays_to_a_point_and_its_refusals():
    from eyeinhand.harvest.geometry import triangulate
    point = np.array([1.0, -0.5, 0.2])
    origins = np.array([[0.6, -0.5, 0.2], [0.7, -0.2, 0.25], [0.7, -0.8, 0.2]])
    directions = point - origins
    np.testing.assert_allclose(triangulate(origins, directions, [3.0, 1.0, 1.0], 5.0), point, atol=1e-9)
    # a ray bent by 1 cm at the point moves the answer by much less than that
    bent = directions.copy()
    bent[1] = point + [0.0, 0.0, 0.01] - origins[1]
    assert np.linalg.norm(triangulate(origins, bent, [3.0, 1.0, 1.0], 5.0) - point) < 0.01
    # rays from one place along nearly one direction: no stable point
    assert triangulate(origins[:1].repeat(2, 0), [directions[0], directions[0] + [0, 0.001, 0]], None, 5.0) is None
    assert triangulate(origins[:1], directions[:1], None, 5.0) is None
    assert triangulate(origins, -directions, None, 5.0) is None  # behind the cameras


def test_the_scene_file_places_the_plant_and_home(tmp_path):
    from eyeinhand.config import CONFIG_DIR
    from eyeinhand.errors import ConfigError
    cfg = settings.placed(settings.merged({"scene_file": str(CONFIG_DIR / "scenes" / "paper" / "loc05_medium.yaml")}))
    assert cfg["plant_position_m"] == [1.1105, -0.8056]
    assert cfg["home_pose"] == [0.6944, -0.598, 0.25, 0.1622, 0.6883, -0.1622, 0.6883]
    assert settings.placed(settings.merged({})) == settings.defaults()  # no scene: as configured
    bad = tmp_path / "bad.yaml"
    bad.write_text("plant: {position: [1.0, -0.5]}\n")
    with pytest.raises(ConfigError, match="bad.yaml"):
        settings.placed(settings.merged({"scene_file": str(bad)}))


def servo_with_event(world, event, delay_s=3.0, cfg=None):
    """Run one cycle; ``event(world)`` fires ``delay_s`` into the first VisualServo. Returns (machine, trace, t)."""
    machine = build_machine(world, cfg or config())
    trace = []
    fired = {}

    def on_start(label, ud):
        trace.append((label, world.t))
        if label == "VisualServo" and not fired:
            fired["t"] = world.t + delay_s
            world.events.append((fired["t"], event))
        if label == "Ready" and fired:
            world.stop = True

    machine.register_start_cb(on_start)
    machine.execute()
    return machine, trace, fired["t"]


def test_a_dead_robot_controller_mid_servo_is_an_error_naming_it_not_full_extension():
    """Its latched servo status still says tracking and the arm stops: that is not the arm fully extended."""
    world = FakeWorld()

    def kill(w):
        w.controller_dead_after = w.t

    machine, trace, killed_at = servo_with_event(world, kill)
    labels = [label for label, _ in trace]
    assert labels[-3:] == ["VisualServo", "Error", "Ready"], labels
    assert machine.userdata["servo_result"] is None  # no servo result claims the approach ended
    errors = [m for level, m in world.logs if level == "error"]
    assert len(errors) == 1 and "robot_control_right_arm" in errors[0]
    t_error = next(t for label, t in trace if label == "Error")
    assert t_error - killed_at < 2.0  # within controller_timeout_s plus its heartbeat period


def test_stale_features_hold_the_arm_instead_of_blind_travel_then_the_servo_goes_on():
    """Features frozen for 1 s mid-approach (less than feature_timeout_s): the arm holds, then the fruit is reached."""
    world = FakeWorld()
    cfg = config(approach_gain_per_s=0.0)  # the paper's constant speed: blind travel would be 30 mm in the 1 s
    freeze_s = 1.0

    def freeze(w):
        w.detection_frozen = (w.t, w.t + freeze_s)

    machine, trace, frozen_at = servo_with_event(world, freeze, cfg=cfg)
    assert [label for label, _ in trace][-2:] == ["VisualServo", "Ready"]
    assert machine.userdata["servo_result"]["reason"].startswith("fruit reached")

    def position(t):
        return next(pose[:3, 3] for s, pose in world.history if s >= t - 1e-9)

    # the last frame came at most one frame period before the freeze: the stream stops stale_features_s after it
    # (plus a servo tick), once, and no goal is sent until the features are back; the (fake) arm stops there
    hold_by = frozen_at + cfg["stale_features_s"] + 0.1
    stops = [t for t in world.servo_stops if frozen_at <= t <= frozen_at + freeze_s]
    assert len(stops) == 1 and stops[0] <= hold_by
    assert not [t for t in world.servo_goal_times if stops[0] <= t < frozen_at + freeze_s]
    travel = np.linalg.norm(position(frozen_at + freeze_s) - position(frozen_at))
    assert travel <= cfg["forward_speed_mps"] * (cfg["stale_features_s"] + 0.1) + 1e-3  # blind: 30 mm in the 1 s
    assert np.linalg.norm(position(frozen_at + freeze_s) - position(hold_by)) < 1e-6
    # after the thaw the stream starts again from where the arm stopped
    first = next(g for t, g in zip(world.servo_goal_times, world.servo_goals) if t >= frozen_at + freeze_s)
    assert np.linalg.norm(first[:3, 3] - position(frozen_at + freeze_s)) < 0.005
    assert any("the arm holds" in m for _, m in world.logs)
    assert any("features again, servoing on" in m for _, m in world.logs)


def test_a_controller_dying_at_full_extension_is_an_error_not_a_stall():
    """The controller dies as the arm reaches its limit: the stall test fires at once, but without a sign of life
    from the controller after that, the outcome is the fault, not "arm fully extended"."""
    world = FakeWorld(reach_x=0.90)
    status = world.servo_status

    def dying_status():
        text = status()
        if text.startswith("ik_failed") and world.controller_dead_after is None:
            world.controller_dead_after = world.t  # its last word: the latched status stays ik_failed
        return text

    world.servo_status = dying_status
    machine, states, _ = run_cycle(world, config(ik_failed_grace_s=0.1))  # decided before the controller times out
    assert states[-3:] == ["VisualServo", "Error", "Ready"], states
    assert machine.userdata["servo_result"] is None
    assert any("robot_control_right_arm" in m for level, m in world.logs if level == "error")


def test_approach_speed_is_fast_far_away_the_paper_speed_near_the_standoff_and_never_above_the_cap():
    from eyeinhand.harvest.states import approach_speed
    cfg = config(approach_gain_per_s=1.0, approach_max_speed_mps=0.10, forward_speed_mps=0.03)
    assert approach_speed(0.30, cfg) == pytest.approx(0.10)  # far: the cap
    assert approach_speed(0.06, cfg) == pytest.approx(0.06)  # in between: gain x distance left
    assert approach_speed(0.01, cfg) == pytest.approx(0.03)  # near the stand-off: the paper's speed
    assert approach_speed(-0.02, cfg) == pytest.approx(0.03)  # past it (the stop test ends the servo)
    assert approach_speed(float("nan"), cfg) == pytest.approx(0.03)  # no depth: the slow speed
    assert max(approach_speed(d, cfg) for d in np.linspace(-0.1, 5.0, 200)) <= 0.10


def test_a_gain_of_zero_gives_the_paper_constant_speed_at_any_distance():
    from eyeinhand.harvest.states import approach_speed
    cfg = config(approach_gain_per_s=0.0, approach_max_speed_mps=0.20)
    assert {approach_speed(d, cfg) for d in (0.0, 0.05, 0.3, 2.0)} == {cfg["forward_speed_mps"]}


def test_the_scheduled_approach_is_faster_and_still_stops_centred_at_the_standoff():
    """Fake world: the scheduled approach servoes for less time than the paper's constant speed, same outcome."""
    times = {}
    for name, gain in (("paper", 0.0), ("scheduled", 1.5)):
        world = FakeWorld()
        cfg = config(approach_gain_per_s=gain, approach_max_speed_mps=0.08)
        machine, states, _ = run_cycle(world, cfg)
        result = machine.userdata["servo_result"]
        assert states[-2:] == ["VisualServo", "Ready"] and result["reason"].startswith("fruit reached"), name
        assert world.lateral_error_m() <= 0.010 and 0.0 <= world.stop_distance_m() <= 0.060, name
        goals = np.array([g[:3, 3] for g in world.servo_goals])
        step = np.linalg.norm(np.diff(goals, axis=0), axis=1)
        lever = 0.06 * cfg["max_angular_speed_radps"]
        cap = cfg["max_linear_speed_mps"] + (0.08 - cfg["forward_speed_mps"] if gain else 0.0)
        assert step.max() <= (cap + lever) / cfg["servo_rate_hz"] + 1e-9, name
        times[name] = result["servo_time_s"]
    assert times["scheduled"] < 0.7 * times["paper"], times


def test_a_fault_inside_a_scan_move_cancels_the_move():
    """Detection dies during a ScanPlant move: the Error leaves no MoveArm goal in flight that nobody follows."""
    world = FakeWorld()
    machine = build_machine(world, config(feature_timeout_s=0.2))  # well within the fake scan's first move
    trace = []

    def on_start(label, ud):
        trace.append(label)
        if label == "ScanPlant":
            world.events.append((world.t + 0.1, lambda w: setattr(w, "detection_dead_after", w.t)))
        if label == "Ready" and "Error" in trace:
            world.stop = True

    machine.register_start_cb(on_start)
    machine.execute()
    assert trace[-3:] == ["ScanPlant", "Error", "Ready"], trace
    assert world.cancels == 1 and world.move.cancelled
    assert any("fruit_detection_node" in m for level, m in world.logs if level == "error")
