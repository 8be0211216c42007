"""What every harvest state shares: the HarvestState base (moves, pausing, the scan geometry) and the fruit's depth.

:mod:`~eyeinhand.harvest.states` (the paper's states) and :mod:`~eyeinhand.harvest.look_and_move` (the open-loop
baseline) both build on this module; :mod:`~eyeinhand.harvest.machine` maps the labels to them.
"""
from __future__ import annotations

import math

import numpy as np

from eyeinhand.fsm import State
from eyeinhand.geometry import check_quaternion, pose_matrix
from eyeinhand.harvest import geometry
from eyeinhand.harvest.ports import Features, HarvestFault, HarvestPorts, MoveOutcome

PREEMPTED = "preempted"


def apparent_radius_px(size_px: int, bbox=(0, 0, 0, 0)) -> float:
    """The fruit's apparent radius, px: the larger of the area-equivalent radius and half the blob's extent.

    The area-equivalent radius assumes the whole fruit is visible; a fruit partly behind a leaf shows a
    sliver whose area underestimates its size (and overestimates the depth derived from it) several
    fold, while the sliver's longer side still spans (nearly) a full chord of the fruit. Occlusion and
    clipping at the image border only shrink both measures, so the larger is the better one.
    """
    radius_px = math.sqrt(max(int(size_px), 1) / math.pi)
    if bbox is not None and len(bbox) == 4:
        radius_px = max(radius_px, 0.5 * float(max(bbox[2], bbox[3])))
    return radius_px


def depth_from_size(radius_m: float, radius_px: float, fx: float) -> float:
    """Distance of a sphere's centre seen with apparent radius ``radius_px`` (tangent rays), m."""
    return math.sqrt((fx * radius_m / radius_px) ** 2 + radius_m ** 2)


class HarvestState(State):
    """Common helpers: pre-emptable, pausable moves, preemption-aware waiting, the scan poses, the fruit's depth."""

    def __init__(self, ports: HarvestPorts, cfg: dict, outcomes, input_keys=(), output_keys=()):
        super().__init__(outcomes, input_keys, output_keys)
        self.ports = ports
        self.cfg = cfg

    def stopping(self) -> bool:
        return self.preempt_requested() or self.ports.shutdown_requested()

    def wait_while_paused(self) -> bool:
        """Block while paused (the arm holds); returns False if preempted meanwhile."""
        while self.ports.paused():
            if self.stopping():
                return False
            self.ports.sleep(self.cfg["poll_period_s"])
        return True

    def move(self, target: np.ndarray, what: str, on_tick=None, until_s: float | None = None) -> MoveOutcome:
        """Move the end effector to ``target``; pause cancels and resumes the goal; preempt or a fault cancels it;
        so does the clock passing ``until_s`` (robot clock, s; None = no limit): not reached."""
        period = 1.0 / self.cfg["feature_rate_hz"]
        handle = self.ports.move_to(target)
        deadline = self.ports.now() + self.cfg["move_timeout_s"]
        try:
            while True:
                if self.stopping():
                    handle.cancel()
                    return MoveOutcome(False, f"{what}: preempted", preempted=True)
                if self.ports.paused():
                    handle.cancel()
                    self.ports.log("info", f"{what}: paused, the arm holds")
                    if not self.wait_while_paused():
                        return MoveOutcome(False, f"{what}: preempted", preempted=True)
                    self.ports.log("info", f"{what}: resumed")
                    handle = self.ports.move_to(target)
                    deadline = self.ports.now() + self.cfg["move_timeout_s"]
                if on_tick is not None:
                    on_tick()
                if handle.done():
                    result = handle.outcome()
                    if on_tick is not None:
                        on_tick()
                    return result
                if until_s is not None and self.ports.now() >= until_s:
                    handle.cancel()
                    return MoveOutcome(False, f"{what}: stopped at the time limit")
                if self.ports.now() > deadline:
                    raise HarvestFault(f"{what}: MoveArm gave no result within {self.cfg['move_timeout_s']:.0f} s "
                                       "(is robot_control_right_arm alive?)")
                self.ports.sleep(period)
        except HarvestFault:
            handle.cancel()  # a fault (on_tick's too) leaves no move in flight that nobody follows
            raise

    def scan_cameras(self, angles=None) -> list[np.ndarray]:
        """Camera poses of the scan waypoints (angle 0 = home), from the plant position or home_pose.

        ``angles``: entries like ``scan_angles_deg``'s (the default)."""
        cfg = self.cfg
        angles = cfg["scan_angles_deg"] if angles is None else angles
        plant = cfg["plant_position_m"][:2]
        home = self.home_camera()
        origin = home[:2, 3]
        radius = float(np.linalg.norm(np.asarray(plant, float) - origin))
        cameras = geometry.scan_camera_poses(plant, float(home[2, 3]), origin, radius, angles)
        return [home if max(abs(a) for a in geometry.scan_angle_pair(entry)) < 1e-9 else cam
                for entry, cam in zip(angles, cameras)]

    def home_camera(self) -> np.ndarray:
        cfg = self.cfg
        if cfg["home_pose"]:
            values = [float(v) for v in cfg["home_pose"]]
            if len(values) != 7:
                raise HarvestFault(f"home_pose needs 7 numbers [x y z qx qy qz qw], got {len(values)}")
            return pose_matrix(values[:3], check_quaternion(values[3:], "home_pose orientation")) \
                @ self.ports.hand_eye()
        return geometry.scan_camera_poses(cfg["plant_position_m"][:2], cfg["scan_height_m"],
                                          cfg["approach_origin_m"][:2], cfg["home_distance_m"], [0.0])[0]

    def home_tip_pose(self) -> np.ndarray:
        return geometry.tip_for_camera(self.home_camera(), self.ports.hand_eye())

    def depth_estimate(self, features: Features, camera_fx: float) -> tuple[float, str]:
        """Depth of the fruit centre, m, and its source: metric depth when published, else from its apparent size."""
        depth = self.ports.fruit_depth()
        if depth is not None and math.isfinite(depth) and depth > 0.0:
            return depth, "metric"
        return depth_from_size(self.cfg["nominal_fruit_radius_m"],
                               apparent_radius_px(features.size_px, features.bbox), camera_fx), "size"


class FrameFeed:
    """The feature frames as they arrive: each new one once, and how long the feed has been silent."""

    def __init__(self, ports: HarvestPorts):
        self.ports = ports
        self.stamp: float | None = None  # stamp of the last frame taken
        self.arrival = ports.now()  # when it arrived, robot clock, s
        self.latest: Features | None = None  # the newest frame read, new or not

    def take(self) -> Features | None:
        """The newest frame if it was not taken yet, else None."""
        features = self.latest = self.ports.latest_features()
        if features is None or features.stamp_s == self.stamp:
            return None
        self.stamp, self.arrival = features.stamp_s, self.ports.now()
        return features

    def restart(self) -> None:
        """Count the silence from now (after a pause)."""
        self.arrival = self.ports.now()

    def silent_s(self) -> float:
        """Time since the last new frame arrived, s."""
        return self.ports.now() - self.arrival

    def check_alive(self, what: str, timeout_s: float) -> None:
        """HarvestFault when no new frame arrived for more than ``timeout_s``: naming the camera node when the camera
        went silent too, else the detection node."""
        if self.silent_s() > timeout_s:
            camera = self.ports.camera_silent_s()
            if camera is not None and camera > timeout_s:
                raise HarvestFault(f"{what}: no fruit features for {self.silent_s():.1f} s and no camera images for "
                                   f"{camera:.1f} s (is image_acquisition_node alive?)")
            raise HarvestFault(f"{what}: no fruit features for {self.silent_s():.1f} s "
                               "(is fruit_detection_node alive?)")
