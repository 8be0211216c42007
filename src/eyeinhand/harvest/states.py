"""The application's states (paper Fig. 7) plus the recovery the paper left open.

Every state gets the :class:`~eyeinhand.harvest.ports.HarvestPorts` and the checked settings.
Userdata keys shared by the states:

* ``best_pose``: base_T_tip of the scan pose that saw the largest fruit area;
* ``best_area_px``: that area;
* ``last_seen_pose``: base_T_tip when the fruit was last seen during servoing;
* ``recovery_attempts``: recoveries used in this cycle;
* ``error_cause``: why the machine went to Error;
* ``servo_result``: a dict describing how VisualServo ended (reason, pixel error, coverage, ...).
"""
from __future__ import annotations

import math

import numpy as np

from eyeinhand.arm import servo
from eyeinhand.fsm import State
from eyeinhand.geometry import check_quaternion, pose_matrix
from eyeinhand.harvest import geometry
from eyeinhand.harvest.ports import Features, HarvestFault, HarvestPorts, MoveOutcome

PREEMPTED = "preempted"
APPROACH_STEP_M = 0.02  # choose_view: how far back along an unreachable approach the next IK check goes
APPROACH_STEPS = 5  # ... and how many checks (stand-off, then up to 80 mm short of it)
LEVEL_TILT_DEG = 10.0  # choose_view: a view whose optical axis is within this of horizontal is a level (paper) view


def rotation_as_translation(velocity: np.ndarray, features: Features, fx: float, centre, depth_m: float) -> np.ndarray:
    """Realise the IBVS law's camera rotation by the translation that moves the image point alike.

    For a point at (x, y) and depth Z, x' = -vx/Z - (1 + x^2) wy + ... and y' = -vy/Z + (1 + y^2) wx + ...,
    so vx += Z (1 + x^2) wy and vy -= Z (1 + y^2) wx give the same first-order image motion with the
    approach orientation kept (the fruit hangs near the arm's reach, where a turned gripper cannot go).
    """
    x = (features.cog_x - centre[0]) / fx
    y = (features.cog_y - centre[1]) / fx
    out = np.asarray(velocity, dtype=float).copy()
    out[0] += depth_m * (1.0 + x * x) * out[4]
    out[1] -= depth_m * (1.0 + y * y) * out[3]
    out[3:] = 0.0
    return out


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
    """Common helpers: pre-emptable, pausable moves and preemption-aware sleeping."""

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
            self.ports.sleep(0.05)
        return True

    def move(self, target: np.ndarray, what: str, on_tick=None) -> MoveOutcome:
        """Move the end effector to ``target``; pause cancels and resumes the goal; preempt cancels it."""
        period = 1.0 / self.cfg["feature_rate_hz"]
        handle = self.ports.move_to(target)
        deadline = self.ports.now() + self.cfg["move_timeout_s"]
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
            if self.ports.now() > deadline:
                handle.cancel()
                raise HarvestFault(f"{what}: MoveArm gave no result within {self.cfg['move_timeout_s']:.0f} s "
                                   "(is robot_control_right_arm alive?)")
            self.ports.sleep(period)

    def scan_cameras(self) -> list[np.ndarray]:
        """Camera poses of the scan waypoints (angle 0 = home), from the plant position or home_pose."""
        cfg = self.cfg
        plant = cfg["plant_position_m"][:2]
        home = self.home_camera()
        origin = home[:2, 3]
        radius = float(np.linalg.norm(np.asarray(plant, float) - origin))
        cameras = geometry.scan_camera_poses(plant, float(home[2, 3]), origin, radius, cfg["scan_angles_deg"])
        return [home if max(abs(a) for a in geometry.scan_angle_pair(entry)) < 1e-9 else cam
                for entry, cam in zip(cfg["scan_angles_deg"], cameras)]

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


class ColdBoot(HarvestState):
    """Waits for every required node, topic and service; names what is still missing at the timeout."""

    def __init__(self, ports, cfg):
        super().__init__(ports, cfg, ["ready", "not ready", PREEMPTED], output_keys=["error_cause"])

    def execute(self, ud) -> str:
        deadline = self.ports.now() + self.cfg["coldboot_timeout_s"]
        announced: list[str] = []
        while True:
            missing = self.ports.missing_requirements()
            if not missing:
                self.ports.log("info", "ColdBoot: every required node, topic and service is up")
                return "ready"
            if missing != announced:
                self.ports.log("info", f"ColdBoot: waiting for {', '.join(missing)}")
                announced = missing
            if self.stopping():
                return PREEMPTED
            if self.ports.now() > deadline:
                ud.error_cause = (f"ColdBoot: still missing after {self.cfg['coldboot_timeout_s']:.0f} s: "
                                  f"{', '.join(missing)}")
                return "not ready"
            self.ports.sleep(0.2)


class Ready(HarvestState):
    """Waits for a start request (or starts at once with auto_start)."""

    def __init__(self, ports, cfg):
        super().__init__(ports, cfg, ["start", "shutdown"], output_keys=["recovery_attempts"])
        self._auto_pending = bool(cfg["auto_start"])

    def execute(self, ud) -> str:
        while True:
            if self.stopping():
                return "shutdown"
            request = self.ports.take_start_request()
            if request is not None or self._auto_pending:
                self._auto_pending = False
                ud.recovery_attempts = 0
                self.ports.log("info", f"Ready: start ({request or 'auto_start'})")
                return "start"
            self.ports.sleep(0.05)


class MoveToHome(HarvestState):
    """Moves the camera 0.40 m in front of the plant, looking at it."""

    def __init__(self, ports, cfg):
        super().__init__(ports, cfg, ["goal reached", "goal not reached", PREEMPTED], output_keys=["error_cause"])

    def execute(self, ud) -> str:
        result = self.move(self.home_tip_pose(), "MoveToHome")
        if result.preempted:
            return PREEMPTED
        if not result.reached:
            ud.error_cause = f"MoveToHome: {result.message or 'home pose not reached'}"
            return "goal not reached"
        return "goal reached"


class ScanPlant(HarvestState):
    """Moves along the scan waypoints taking features at 20 Hz; keeps the pose with the largest fruit area."""

    def __init__(self, ports, cfg):
        super().__init__(ports, cfg, ["fruit found", "no fruit", "goal not reached", PREEMPTED],
                         output_keys=["best_pose", "best_area_px", "error_cause"])

    def execute(self, ud) -> str:
        views: list[tuple[int, float, float, np.ndarray, float]] = []  # (area, cog_x, cog_y, base_T_tip, radius_px)
        last = {"stamp": None, "arrival": self.ports.now()}
        timeout = self.cfg["feature_timeout_s"]

        def on_tick():
            features = self.ports.latest_features()
            now = self.ports.now()
            if features is None or features.stamp_s == last["stamp"]:
                if now - last["arrival"] > max(timeout, 0.0):
                    raise HarvestFault(f"ScanPlant: no fruit features for {now - last['arrival']:.1f} s "
                                       "(is fruit_detection_node alive?)")
                return
            last["stamp"], last["arrival"] = features.stamp_s, now
            if features.found and features.size_px >= self.cfg["min_fruit_area_px"]:
                pose = self.ports.endpoint_at(features.stamp_s)
                if pose is not None:
                    views.append((features.size_px, features.cog_x, features.cog_y, pose,
                                  apparent_radius_px(features.size_px, features.bbox)))

        reached_any = False
        reasons = []
        cameras = self.scan_cameras()
        tip_T_cam = self.ports.hand_eye()
        for index, camera in enumerate(cameras):
            result = self.move(geometry.tip_for_camera(camera, tip_T_cam), f"ScanPlant waypoint {index + 1}",
                               on_tick)
            if result.preempted:
                return PREEMPTED
            if result.reached:
                reached_any = True
            else:
                reasons.append(result.message)
                self.ports.log("warn", f"ScanPlant: waypoint {index + 1} skipped: {result.message}")
        if not reached_any:
            ud.error_cause = "ScanPlant: no waypoint reached: " + "; ".join(reasons)
            return "goal not reached"
        if not views:
            self.ports.log("info", "ScanPlant: no fruit seen from any waypoint")
            return "no fruit"
        area, pose = self.choose_view(views, tip_T_cam)
        self.ports.log("info", f"ScanPlant: servo start pose with fruit area {area} px "
                               f"(largest seen {max(v[0] for v in views)} px, {len(views)} views)")
        ud.best_pose = pose
        ud.best_area_px = area
        return "fruit found"

    def choose_view(self, views, tip_T_cam) -> tuple[int, np.ndarray]:
        """The view with the largest fruit area whose straight approach to the fruit is reachable.

        Beyond the paper (which kept the largest area): the fruit is near the arm's reach, so a side
        view may leave it unreachable. The fruit's position is triangulated from all views (the rays through
        their centres of gravity, weighted by area; with the views too alike in direction, each view's own
        estimate: the ray with the depth from the apparent size of a nominal fruit, which a partly hidden
        fruit biases); the end pose at the stand-off on the line from the view to it is checked with the
        robot's IK. With no view reaching the stand-off, the view whose approach reaches nearest to it
        (checked in ``APPROACH_STEP_M`` steps back along the line) wins; with none of these reachable
        either, the most frontal view, else the largest. Level views (the
        paper's horizontal scan) are tried before tilted ones (an elevated waypoint, the moves to it).
        """
        radius = self.cfg["nominal_fruit_radius_m"]
        ordered = sorted(views, key=lambda v: -v[0])
        common = self._fruit_triangulated(views, tip_T_cam)
        # the paper's level views first: a tilted one (an elevated waypoint) only when no level approach reaches
        level = [v for v in ordered if abs(float((v[3] @ tip_T_cam)[2, 2])) < math.sin(math.radians(LEVEL_TILT_DEG))]
        tilted = [v for v in ordered if not any(v is w for w in level)]
        standoff = radius + self.cfg["standoff_m"]
        unreached = []  # (area, fruit estimate, start camera) of the views whose stand-off is out of reach
        for area, u, v, pose, radius_px, rejected in self._candidates(level, tilted, tip_T_cam):
            camera = pose @ tip_T_cam
            fruit = common if common is not None else self._fruit_estimate(camera, radius_px, u, v)
            # aim the camera at the estimated fruit: the (translation-only) servo then approaches on that line
            start_camera = geometry.camera_looking_at(camera[:3, 3], fruit)
            if self._approach_reaches(fruit, start_camera, standoff, tip_T_cam):
                return area, geometry.tip_for_camera(start_camera, tip_T_cam)
            rejected.append(camera[:3, 3])
            unreached.append((area, fruit, start_camera))
            self.ports.log("info", f"ScanPlant: view with area {area} px skipped: its approach is out of reach")
        # none reaches the stand-off (checked first, one IK call per view): how near does each approach get?
        nearest = None  # (shortfall beyond the stand-off, m; area; start tip pose)
        for area, fruit, start_camera in unreached:
            for step in range(1, APPROACH_STEPS):
                shortfall = step * APPROACH_STEP_M
                if nearest is not None and shortfall >= nearest[0]:
                    break
                if self._approach_reaches(fruit, start_camera, standoff + shortfall, tip_T_cam):
                    nearest = (shortfall, area, geometry.tip_for_camera(start_camera, tip_T_cam))
                    break
        if nearest is not None:
            self.ports.log("info", f"ScanPlant: no approach reaches the stand-off; the view with area {nearest[1]} px "
                                   f"gets nearest (about {nearest[0] * 1000:.0f} mm short)")
            return nearest[1], nearest[2]
        # nothing verified: the most frontal views (approach along the home axis) are the likeliest to reach
        home_axis = self.home_camera()[:3, 2]
        frontal = [v for v in ordered if float(np.dot((v[3] @ tip_T_cam)[:3, 2], home_axis)) > math.cos(
            math.radians(15.0))]
        area, u, v, pose, radius_px = frontal[0] if frontal else ordered[0]
        camera = pose @ tip_T_cam
        fruit = common if common is not None else self._fruit_estimate(camera, radius_px, u, v)
        return area, geometry.tip_for_camera(geometry.camera_looking_at(camera[:3, 3], fruit), tip_T_cam)

    def _approach_reaches(self, fruit, start_camera, distance_m: float, tip_T_cam) -> bool:
        """Whether the robot's IK reaches the camera ``distance_m`` before ``fruit`` on the start camera's axis."""
        end_camera = geometry.camera_looking_at(fruit - distance_m * start_camera[:3, 2], fruit)
        return self.ports.reachable(geometry.tip_for_camera(end_camera, tip_T_cam))

    @staticmethod
    def _candidates(level, tilted, tip_T_cam):
        """Up to 6 distinct views (cameras >= 0.06 m apart) per group, largest first, with the group's rejected
        camera positions (the caller appends to it when a view's approach does not reach)."""
        for group in (level, tilted):
            rejected: list[np.ndarray] = []
            for view in group[:200]:
                position = (view[3] @ tip_T_cam)[:3, 3]
                if any(np.linalg.norm(position - r) < 0.06 for r in rejected):
                    continue
                if len(rejected) >= 6:
                    break
                yield (*view, rejected)

    def _fruit_triangulated(self, views, tip_T_cam) -> np.ndarray | None:
        """The fruit centre from every view's ray through its centre of gravity (weighted by area), or None when
        the views are too few or too alike in direction (then each view's size-based estimate is used)."""
        fx, cx, cy = self.ports.camera_intrinsics()
        origins, directions = [], []
        for _, u, v, pose, _ in views:
            camera = pose @ tip_T_cam
            origins.append(camera[:3, 3])
            directions.append(camera[:3, :3] @ np.array([(u - cx) / fx, (v - cy) / fx, 1.0]))
        return geometry.triangulate(origins, directions, [v[0] for v in views]) if views else None

    def _fruit_estimate(self, camera: np.ndarray, radius_px: float, u: float, v: float) -> np.ndarray:
        """The fruit centre in base seen from ``camera``: the ray through (u, v), depth from the apparent radius
        (:func:`apparent_radius_px`, so that a partly occluded fruit is not placed far behind the real one)."""
        fx, cx, cy = self.ports.camera_intrinsics()
        depth = depth_from_size(self.cfg["nominal_fruit_radius_m"], radius_px, fx)
        ray = camera[:3, :3] @ np.array([(u - cx) / fx, (v - cy) / fx, 1.0])
        return camera[:3, 3] + depth * ray / np.linalg.norm(ray)


class VisualServo(HarvestState):
    """Moves to the best scan pose, then servos at 20 Hz with forward motion until the fruit is reached."""

    def __init__(self, ports, cfg):
        super().__init__(ports, cfg, ["goal reached", "fruit lost", "goal not reached", PREEMPTED],
                         input_keys=["best_pose", "last_seen_pose", "resume_from_current"],
                         output_keys=["last_seen_pose", "servo_result", "error_cause", "resume_from_current"])

    def execute(self, ud) -> str:
        if not ud.get("resume_from_current", False):
            result = self.move(ud.best_pose, "VisualServo start pose")
            if result.preempted:
                return PREEMPTED
            if not result.reached:
                ud.error_cause = f"VisualServo: start pose not reached: {result.message}"
                return "goal not reached"
        ud.resume_from_current = False
        return self._servo(ud)

    def depth_estimate(self, features: Features, camera_fx: float) -> tuple[float, str]:
        """Depth of the fruit centre, m: metric depth when published, else from its apparent size."""
        depth = self.ports.fruit_depth()
        if depth is not None and math.isfinite(depth) and depth > 0.0:
            return depth, "metric"
        return depth_from_size(self.cfg["nominal_fruit_radius_m"],
                               apparent_radius_px(features.size_px, features.bbox), camera_fx), "size"

    def _servo(self, ud) -> str:
        cfg = self.cfg
        ports = self.ports
        period = 1.0 / cfg["servo_rate_hz"]
        ports.servo_initialize()
        tip_T_cam = ports.hand_eye()
        start_pose = ports.endpoint()
        if start_pose is None:
            raise HarvestFault("VisualServo: no endpoint state")
        goal = start_pose.copy()
        start_cam = start_pose @ tip_T_cam
        t_start = ports.now()
        last_stamp = None
        last_arrival = t_start
        lost_since = None
        velocity = np.zeros(6)
        progress: list[tuple[float, float, float]] = []  # (time, travelled, commanded travel) along the axis
        commanded = 0.0
        ik_failed_since = None
        fx, cx, cy = ports.camera_intrinsics()
        centre = (cx, cy)
        while True:
            if self.stopping():
                return PREEMPTED
            if ports.paused():
                ports.log("info", "VisualServo: paused, the arm holds")
                held = ports.endpoint()
                if held is not None:
                    ports.send_servo_goal(held)
                if not self.wait_while_paused():
                    return PREEMPTED
                ports.log("info", "VisualServo: resumed")
                goal = ports.endpoint()
                last_arrival = ports.now()
                progress.clear()
            now = ports.now()
            measured = ports.endpoint()
            features = ports.latest_features()
            if features is not None and features.stamp_s != last_stamp:
                last_stamp, last_arrival = features.stamp_s, now
                seen = features.found and features.size_px >= cfg["min_fruit_area_px"]
                if seen:
                    lost_since = None
                    ud.last_seen_pose = ports.endpoint_at(features.stamp_s)
                    err_px = math.hypot(features.cog_x - centre[0], features.cog_y - centre[1])
                    depth, source = self.depth_estimate(features, fx)
                    at_standoff = features.coverage >= cfg["stop_coverage"] or (
                        source == "metric" and depth - cfg["nominal_fruit_radius_m"] <= cfg["standoff_m"])
                    if err_px <= cfg["centre_tolerance_px"] and at_standoff:
                        return self._finish(ud, "fruit reached: centred at the stand-off", features, err_px,
                                            depth, source, t_start)
                    velocity = np.asarray(ports.servo_velocity(features, depth), dtype=float)
                    if cfg["translation_only"]:
                        velocity = rotation_as_translation(velocity, features, fx, centre, depth)
                    gate = min(max(1.0 - err_px / cfg["forward_gate_px"], 0.0), 1.0)
                    velocity[2] += cfg["forward_speed_mps"] * gate
                    velocity = servo.saturate_twist(velocity, cfg["max_linear_speed_mps"],
                                                    cfg["max_angular_speed_radps"])
                else:
                    velocity = np.zeros(6)
                    lost_since = lost_since if lost_since is not None else now
                    if now - lost_since >= cfg["lost_timeout_s"]:
                        ports.log("warn", f"VisualServo: fruit out of view for {now - lost_since:.1f} s")
                        return "fruit lost"
            elif now - last_arrival > cfg["feature_timeout_s"]:
                raise HarvestFault(f"VisualServo: no fruit features for {now - last_arrival:.1f} s "
                                   "(is fruit_detection_node alive?)")
            if measured is not None:
                cam = measured @ tip_T_cam
                travelled = float(np.dot(cam[:3, 3] - start_cam[:3, 3], start_cam[:3, 2]))
                progress.append((now, travelled, commanded))
                while progress and now - progress[0][0] > cfg["extension_window_s"]:
                    progress.pop(0)
                status = ports.servo_status()
                if status.startswith("ik_failed"):
                    ik_failed_since = ik_failed_since if ik_failed_since is not None else now
                else:
                    ik_failed_since = None
                # fully extended: the arm makes well under half the forward progress it is asked for
                asked = commanded - progress[0][2]
                stalled = (now - progress[0][0] >= 0.9 * cfg["extension_window_s"]
                           and asked > 2.0 * cfg["extension_min_progress_m"]
                           and travelled - progress[0][1] < max(cfg["extension_min_progress_m"], 0.4 * asked))
                if (ik_failed_since is not None and now - ik_failed_since > 0.5) or stalled:
                    feats = features if features is not None else Features(now, False)
                    err_px = math.hypot(feats.cog_x - centre[0], feats.cog_y - centre[1]) if feats.found else -1.0
                    return self._finish(ud, "arm fully extended", feats, err_px, float("nan"), "none", t_start)
                if travelled > cfg["max_approach_m"]:
                    feats = features if features is not None else Features(now, False)
                    err_px = math.hypot(feats.cog_x - centre[0], feats.cog_y - centre[1]) if feats.found else -1.0
                    return self._finish(ud, f"maximum approach of {cfg['max_approach_m']:.2f} m travelled", feats,
                                        err_px, float("nan"), "none", t_start)
                commanded += float(velocity[2]) * period
                goal = servo.camera_twist_to_ee_pose(goal, tip_T_cam, velocity, period)
                goal = servo.clamp_lead(goal, measured, cfg["max_goal_lead_m"])
                ports.send_servo_goal(goal)
            if now - t_start > cfg["max_servo_time_s"]:
                ud.error_cause = f"VisualServo: not converged within {cfg['max_servo_time_s']:.0f} s"
                return "goal not reached"
            ports.sleep(period)

    def _finish(self, ud, reason, features, err_px, depth, source, t_start) -> str:
        ud.servo_result = {"reason": reason, "pixel_error_px": err_px, "coverage": features.coverage,
                           "depth_m": depth, "depth_source": source, "servo_time_s": self.ports.now() - t_start}
        self.ports.log("info", f"VisualServo: {reason} (pixel error {err_px:.1f} px, coverage "
                               f"{features.coverage:.2f})")
        return "goal reached"


class RecoverView(HarvestState):
    """Beyond the paper: return to the last pose that saw the fruit; if still lost, scan again (bounded)."""

    def __init__(self, ports, cfg):
        super().__init__(ports, cfg, ["fruit seen", "still lost", "retries exhausted", PREEMPTED],
                         input_keys=["last_seen_pose", "recovery_attempts"],
                         output_keys=["recovery_attempts", "error_cause", "resume_from_current"])

    def execute(self, ud) -> str:
        attempts = int(ud.get("recovery_attempts", 0) or 0)
        if attempts >= self.cfg["max_recoveries"]:
            ud.error_cause = f"RecoverView: fruit lost again after {attempts} recovery attempt(s)"
            return "retries exhausted"
        ud.recovery_attempts = attempts + 1
        pose = ud.get("last_seen_pose")
        if pose is None:
            return "still lost"
        result = self.move(pose, "RecoverView")
        if result.preempted:
            return PREEMPTED
        if not result.reached:
            self.ports.log("warn", f"RecoverView: last view not reached: {result.message}")
            return "still lost"
        deadline = self.ports.now() + self.cfg["recover_look_s"]
        last_stamp = None
        while self.ports.now() < deadline:
            if self.stopping():
                return PREEMPTED
            features = self.ports.latest_features()
            if features is not None and features.stamp_s != last_stamp:
                last_stamp = features.stamp_s
                if features.found and features.size_px >= self.cfg["min_fruit_area_px"]:
                    self.ports.log("info", f"RecoverView: fruit seen again (attempt {attempts + 1})")
                    ud.resume_from_current = True
                    return "fruit seen"
            self.ports.sleep(1.0 / self.cfg["feature_rate_hz"])
        self.ports.log("info", "RecoverView: fruit still lost; scanning again")
        return "still lost"


class ErrorState(HarvestState):
    """Logs the cause and returns to Ready (the arm holds: no goal is active any more)."""

    def __init__(self, ports, cfg):
        super().__init__(ports, cfg, ["recovered"], input_keys=["error_cause"], output_keys=["error_cause"])
        self.causes: list[str] = []

    def execute(self, ud) -> str:
        cause = ud.get("error_cause") or "unknown cause"
        self.causes.append(cause)
        self.ports.log("error", f"Error: {cause}")
        ud.error_cause = ""
        return "recovered"


def all_states(ports: HarvestPorts, cfg: dict) -> dict[str, State]:
    """The states by their labels in config/transitions*.yaml."""
    from eyeinhand.harvest.look_and_move import LookAndMove  # imports this module

    return {
        "ColdBoot": ColdBoot(ports, cfg),
        "Ready": Ready(ports, cfg),
        "MoveToHome": MoveToHome(ports, cfg),
        "ScanPlant": ScanPlant(ports, cfg),
        "VisualServo": VisualServo(ports, cfg),
        "RecoverView": RecoverView(ports, cfg),
        "LookAndMove": LookAndMove(ports, cfg),
        "Error": ErrorState(ports, cfg),
    }
