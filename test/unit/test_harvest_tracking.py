"""Target tracking: the servo refuses a region that jumped off the fruit it follows (harvest/tracking.py)."""
from __future__ import annotations

import numpy as np
import pytest
from test_harvest import FakeWorld, config

from eyeinhand.harvest import tracking
from eyeinhand.harvest.machine import build_machine
from eyeinhand.harvest.ports import Features


def frame(u, v, area, bbox=(0, 0, 0, 0), found=True):
    return Features(0.0, found, u, v, area, bbox)


@pytest.fixture
def cfg():
    return config(track_target=True, track_max_shift=0.6, track_min_shift_px=12.0, track_max_area_ratio=2.0)


def test_the_same_fruit_moving_a_little_is_no_jump(cfg):
    ref = frame(320, 240, 10000)  # apparent radius 56 px: 0.6 x 56 = 34 px allowed
    assert tracking.jump(ref, frame(350, 240, 11000), cfg) is None
    assert tracking.jump(ref, frame(320, 240, 5001), cfg) is None
    assert tracking.jump(ref, frame(320, 240, 19999), cfg) is None


def test_a_centre_far_off_or_another_size_is_a_jump_with_the_reason(cfg):
    ref = frame(320, 240, 10000)
    assert "centre moved 40 px" in tracking.jump(ref, frame(360, 240, 10000), cfg)
    assert "area changed from 10000 to 4000 px" in tracking.jump(ref, frame(320, 240, 4000), cfg)
    assert "area changed" in tracking.jump(ref, frame(320, 240, 25000), cfg)


def test_the_allowed_shift_scales_with_the_fruit_and_has_a_floor(cfg):
    # the bounding box's half extent (100 px) is the radius of a partly hidden fruit: 60 px allowed
    assert tracking.jump(frame(320, 240, 10000, (220, 140, 200, 200)), frame(370, 240, 10000), cfg) is None
    small = frame(100, 100, 200)  # radius 8 px: 0.6 x 8 < the 12 px floor
    assert tracking.jump(small, frame(110, 100, 200), cfg) is None
    assert tracking.jump(small, frame(115, 100, 200), cfg) is not None


def test_no_reference_no_fruit_or_tracking_off_is_never_a_jump(cfg):
    far = frame(600, 400, 300)
    assert tracking.jump(None, far, cfg) is None
    assert tracking.jump(frame(0, 0, 0, found=False), far, cfg) is None
    assert tracking.jump(frame(320, 240, 10000), frame(0, 0, 0, found=False), cfg) is None
    assert tracking.jump(frame(320, 240, 10000), far, dict(cfg, track_target=False)) is None


class DecoyWorld(FakeWorld):
    """While ``decoy`` is set, the camera's largest region is that other fruit (the target hidden behind it)."""

    decoy = None

    def _render(self):
        if self.decoy is None:
            return super()._render()
        real, self.fruit = self.fruit, self.decoy
        try:
            return super()._render()
        finally:
            self.fruit = real


def run_with_decoy(track: bool, window_s=(3.0, 5.0)):
    """One cycle; from window_s[0] into the servo until window_s[1] another fruit 8 cm to the side (+y) is the
    largest region. Returns (world, machine, trace, camera y over the window)."""
    world = DecoyWorld()
    machine = build_machine(world, config(track_target=track))
    trace, window = [], {}

    def show(w):
        w.decoy = w.fruit + np.array([0.0, 0.08, 0.0])

    def hide(w):
        w.decoy = None

    def on_start(label, ud):
        trace.append(label)
        if label == "VisualServo" and not window:
            window["t"] = (world.t + window_s[0], world.t + window_s[1])
            world.events += [(window["t"][0], show), (window["t"][1], hide)]
        if label == "Ready" and window:
            world.stop = True

    machine.register_start_cb(on_start)
    machine.execute()
    t0, t1 = window["t"]
    cam_y = [(pose @ world.tip_T_cam)[1, 3] for t, pose in world.history if t0 <= t <= t1]
    return world, machine, trace, np.array(cam_y)


def test_without_tracking_the_servo_drives_towards_the_other_fruit():
    _, _, _, cam_y = run_with_decoy(track=False)
    assert cam_y.max() - cam_y[0] > 0.02  # the camera swings towards the decoy


def test_with_tracking_the_jump_is_refused_the_arm_holds_and_recovery_resumes_on_the_fruit():
    world, machine, trace, cam_y = run_with_decoy(track=True)
    assert cam_y.max() - cam_y[0] < 0.003  # never towards the decoy
    assert trace == ["ColdBoot", "Ready", "MoveToHome", "ScanPlant", "VisualServo", "RecoverView", "VisualServo",
                     "Ready"], trace
    warnings = [m for level, m in world.logs if level == "warn"]
    assert any("refused as a jump" in m and "centre moved" in m for m in warnings)
    assert any("off the fruit followed for" in m for m in warnings)
    # RecoverView saw the decoy at the last pose first and did not resume on it
    assert any("RecoverView: the region seen is not the fruit last followed" in m for _, m in world.logs)
    assert machine.userdata["servo_result"]["reason"].startswith("fruit reached")
    assert world.lateral_error_m() <= 0.010


def test_a_short_jump_is_waited_out_without_recovery():
    """A jump shorter than lost_timeout_s (0.75 s) holds the arm and the servo goes on with the fruit."""
    world, machine, trace, cam_y = run_with_decoy(track=True, window_s=(3.0, 3.4))
    assert trace == ["ColdBoot", "Ready", "MoveToHome", "ScanPlant", "VisualServo", "Ready"], trace
    assert cam_y.max() - cam_y[0] < 0.003
    assert machine.userdata["servo_result"]["refused_jumps"] >= 6
    assert world.lateral_error_m() <= 0.010


def test_on_the_rendered_decoy_scene_the_gate_refuses_every_frame_whose_largest_region_is_the_other_fruit():
    """config/scenes/decoy.yaml: along the approach a leaf hides the target and a second ripe fruit becomes the
    largest region (eyeinhand.eval.tracking_check renders it, the segmentation buffer says which object it is)."""
    from eyeinhand.config import CONFIG_DIR
    from eyeinhand.detection import default_detector
    from eyeinhand.eval.tracking_check import check
    from eyeinhand.harvest import settings
    from eyeinhand.sim import Scene

    counts = check(Scene.load(CONFIG_DIR / "scenes" / "decoy.yaml"), 30, default_detector(), settings.defaults())
    assert counts["found"] >= 25
    assert counts["wrong"] >= 3 and counts["wrong_labels"] == {"other_fruit": counts["wrong"]}
    assert counts["wrong_refused"] == counts["wrong"]
    assert counts["false_refusals"] <= 3
