"""The application's states (paper Fig. 7) plus the recovery the paper left open.

Every state gets the :class:`~eyeinhand.harvest.ports.HarvestPorts` and the checked settings.
Userdata keys shared by the states:

* ``best_pose``: base_T_tip of the scan pose that saw the largest fruit area;
* ``best_area_px``: that area;
* ``last_seen_pose``: base_T_tip when the fruit was last seen during servoing;
* ``last_seen_features``: the features of that frame (RecoverView resumes only on a region matching them);
* ``recovery_attempts``: recoveries used in this cycle;
* ``error_cause``: why the machine went to Error;
* ``servo_result``: a dict describing how VisualServo ended (reason, pixel error, coverage, ...).
"""
from __future__ import annotations

import collections
import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from eyeinhand.arm import servo
from eyeinhand.harvest import geometry, tracking
from eyeinhand.harvest.base import PREEMPTED, FrameFeed, HarvestState, apparent_radius_px, depth_from_size
from eyeinhand.harvest.ports import Features, HarvestFault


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
            self.ports.sleep(self.cfg["coldboot_poll_s"])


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
            self.ports.sleep(self.cfg["poll_period_s"])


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


class View(NamedTuple):
    """One scan frame that showed the fruit."""

    area_px: int
    cog: tuple[float, float]  # the fruit's centre of gravity (u, v), px
    base_T_tip: np.ndarray  # the gripper pose at the frame's stamp
    radius_px: float  # the fruit's apparent radius (apparent_radius_px), px

    def camera(self, tip_T_cam: np.ndarray) -> np.ndarray:
        """base_T_camera of the view."""
        return self.base_T_tip @ tip_T_cam


class ScanPlant(HarvestState):
    """Moves along the scan waypoints taking features at 20 Hz; keeps the pose with the largest fruit area."""

    def __init__(self, ports, cfg):
        super().__init__(ports, cfg, ["fruit found", "no fruit", "goal not reached", PREEMPTED],
                         output_keys=["best_pose", "best_area_px", "error_cause"])

    def execute(self, ud) -> str:
        views: list[View] = []
        feed = FrameFeed(self.ports)

        def on_tick():
            features = feed.take()
            if features is None:
                feed.check_alive("ScanPlant", self.cfg["feature_timeout_s"])
                return
            if features.found and features.size_px >= self.cfg["min_fruit_area_px"]:
                pose = self.ports.endpoint_at(features.stamp_s)
                if pose is not None:
                    views.append(View(features.size_px, (features.cog_x, features.cog_y), pose,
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
                               f"(largest seen {max(v.area_px for v in views)} px, {len(views)} views)")
        ud.best_pose = pose
        ud.best_area_px = area
        return "fruit found"

    def choose_view(self, views: list[View], tip_T_cam) -> tuple[int, np.ndarray]:
        """The view with the largest fruit area whose straight approach to the fruit is reachable.

        Beyond the paper (which kept the largest area): the fruit is near the arm's reach, so a side
        view may leave it unreachable. The fruit's position is triangulated from all views (the rays through
        their centres of gravity, weighted by area; with the views too alike in direction, each view's own
        estimate: the ray with the depth from the apparent size of a nominal fruit, which a partly hidden
        fruit biases); the end pose at the stand-off on the line from the view to it is checked with the
        robot's IK. With no view reaching the stand-off, the view whose approach reaches nearest to it
        (checked in ``approach_step_m`` steps back along the line) wins; with none of these reachable
        either, the most frontal view, else the largest. Level views (the
        paper's horizontal scan) are tried before tilted ones (an elevated waypoint, the moves to it).
        Returns (area, start base_T_tip).
        """
        ordered = sorted(views, key=lambda v: -v.area_px)
        common = self._fruit_triangulated(views, tip_T_cam)
        standoff = self.cfg["nominal_fruit_radius_m"] + self.cfg["standoff_m"]
        unreached = []  # (view, fruit estimate, start camera) of the views whose stand-off is out of reach
        for view, rejected in self._candidates(ordered, tip_T_cam):
            fruit, start_camera = self._aim(view, common, tip_T_cam)
            if self._approach_reaches(fruit, start_camera, standoff, tip_T_cam):
                return view.area_px, geometry.tip_for_camera(start_camera, tip_T_cam)
            rejected.append(view.camera(tip_T_cam)[:3, 3])
            unreached.append((view, fruit, start_camera))
            self.ports.log("info", f"ScanPlant: view with area {view.area_px} px skipped: its approach is out of reach")
        nearest = self._nearest_approach(unreached, standoff, tip_T_cam)
        if nearest is not None:
            shortfall, view, start_camera = nearest
            self.ports.log("info", f"ScanPlant: no approach reaches the stand-off; the view with area {view.area_px} "
                                   f"px gets nearest (about {shortfall * 1000:.0f} mm short)")
            return view.area_px, geometry.tip_for_camera(start_camera, tip_T_cam)
        # nothing verified: the most frontal views (approach along the home axis) are the likeliest to reach
        view = self._frontal_or_largest(ordered, tip_T_cam)
        _, start_camera = self._aim(view, common, tip_T_cam)
        return view.area_px, geometry.tip_for_camera(start_camera, tip_T_cam)

    def _aim(self, view: View, common, tip_T_cam) -> tuple[np.ndarray, np.ndarray]:
        """(fruit estimate, start camera): the view's camera turned to the fruit; the (translation-only) servo then
        approaches on that line. The fruit is the triangulated ``common`` one, else the view's own estimate."""
        camera = view.camera(tip_T_cam)
        fruit = common if common is not None else self._fruit_estimate(camera, view)
        return fruit, geometry.camera_looking_at(camera[:3, 3], fruit)

    def _nearest_approach(self, unreached, standoff: float, tip_T_cam):
        """(shortfall beyond the stand-off, m; view; start camera) of the approach that gets nearest, checked in
        ``approach_step_m`` steps back along each line (``approach_steps`` checks from the stand-off on), or None."""
        step_m = self.cfg["approach_step_m"]
        nearest = None
        for view, fruit, start_camera in unreached:
            for step in range(1, self.cfg["approach_steps"]):
                shortfall = step * step_m
                if nearest is not None and shortfall >= nearest[0]:
                    break
                if self._approach_reaches(fruit, start_camera, standoff + shortfall, tip_T_cam):
                    nearest = (shortfall, view, start_camera)
                    break
        return nearest

    def _frontal_or_largest(self, ordered: list[View], tip_T_cam) -> View:
        """The largest view looking within ``frontal_cone_deg`` of the home camera's axis, else the largest."""
        home_axis = self.home_camera()[:3, 2]
        cone = math.cos(math.radians(self.cfg["frontal_cone_deg"]))
        frontal = [v for v in ordered if float(np.dot(v.camera(tip_T_cam)[:3, 2], home_axis)) > cone]
        return frontal[0] if frontal else ordered[0]

    def _approach_reaches(self, fruit, start_camera, distance_m: float, tip_T_cam) -> bool:
        """Whether the robot's IK reaches the camera ``distance_m`` before ``fruit`` on the start camera's axis."""
        end_camera = geometry.camera_looking_at(fruit - distance_m * start_camera[:3, 2], fruit)
        return self.ports.reachable(geometry.tip_for_camera(end_camera, tip_T_cam))

    def _candidates(self, ordered: list[View], tip_T_cam):
        """(view, rejected) for the distinct views worth an IK check, largest first: the level views (the paper's
        horizontal scan: optical axis within ``level_tilt_deg`` of horizontal) before the tilted ones. Per group, of
        its ``max_views_checked`` largest views, at most ``max_candidates`` whose cameras lie at least
        ``candidate_spacing_m`` from those of the group's views already rejected (the caller appends to
        ``rejected`` when a view's approach does not reach)."""
        cfg = self.cfg
        tilt = math.sin(math.radians(cfg["level_tilt_deg"]))
        level = [v for v in ordered if abs(float(v.camera(tip_T_cam)[2, 2])) < tilt]
        tilted = [v for v in ordered if abs(float(v.camera(tip_T_cam)[2, 2])) >= tilt]
        for group in (level, tilted):
            rejected: list[np.ndarray] = []
            for view in group[:cfg["max_views_checked"]]:
                position = view.camera(tip_T_cam)[:3, 3]
                if any(np.linalg.norm(position - r) < cfg["candidate_spacing_m"] for r in rejected):
                    continue
                if len(rejected) >= cfg["max_candidates"]:
                    break
                yield view, rejected

    def _fruit_triangulated(self, views: list[View], tip_T_cam) -> np.ndarray | None:
        """The fruit centre from every view's ray through its centre of gravity (weighted by area), or None when
        the views are too few or too alike in direction (then each view's size-based estimate is used)."""
        if not views:
            return None
        origins, directions = [], []
        for view in views:
            camera = view.camera(tip_T_cam)
            origins.append(camera[:3, 3])
            directions.append(camera[:3, :3] @ self._ray(view))
        return geometry.triangulate(origins, directions, [v.area_px for v in views],
                                    self.cfg["triangulation_min_spread_deg"])

    def _fruit_estimate(self, camera: np.ndarray, view: View) -> np.ndarray:
        """The fruit centre in base seen from ``camera``: the ray through the view's centre of gravity, depth from
        the apparent radius (:func:`apparent_radius_px`, so that a partly occluded fruit is not placed far behind
        the real one)."""
        fx, _, _ = self.ports.camera_intrinsics()
        depth = depth_from_size(self.cfg["nominal_fruit_radius_m"], view.radius_px, fx)
        ray = camera[:3, :3] @ self._ray(view)
        return camera[:3, 3] + depth * ray / np.linalg.norm(ray)

    def _ray(self, view: View) -> np.ndarray:
        """The ray through the view's centre of gravity in its camera frame (fy = fx)."""
        fx, cx, cy = self.ports.camera_intrinsics()
        return np.array([(view.cog[0] - cx) / fx, (view.cog[1] - cy) / fx, 1.0])


@dataclass
class ServoRun:
    """What one servo run carries from tick to tick."""

    tip_T_cam: np.ndarray  # the hand-eye transform
    fx: float  # the camera's focal length, px
    centre: tuple[float, float]  # its principal point (cx, cy): where the fruit is servoed to, px
    start_cam: np.ndarray  # base_T_camera at the start: its z axis is the approach axis
    goal: np.ndarray  # the streamed base_T_tip goal
    t_start: float
    feed: FrameFeed
    velocity: np.ndarray = field(default_factory=lambda: np.zeros(6))  # camera twist of the last frame
    commanded: float = 0.0  # forward travel commanded so far along the axis, m
    progress: collections.deque = field(default_factory=collections.deque)  # (time, travelled, commanded)
    lost_since: float | None = None  # when the fruit went out of view (or the region jumped off it)
    tracked: Features | None = None  # the last frame accepted as the fruit followed (tracking.jump's reference)
    jumps: int = 0  # frames refused as a jump to another region
    ik_failed_since: float | None = None  # since when the controller reports ik_failed
    extended_since: float | None = None  # since when the arm reads as fully extended (awaiting the controller)
    holding: bool = False  # the stream is stopped: no new features for stale_features_s


def approach_speed(remaining_m: float, cfg: dict) -> float:
    """Forward speed along the camera axis, m/s, with ``remaining_m`` left to the stand-off.

    approach_gain_per_s x remaining, between forward_speed_mps (the paper's constant speed, near the
    stand-off) and approach_max_speed_mps; a gain of 0 gives forward_speed_mps everywhere.
    """
    slow = cfg["forward_speed_mps"]
    scheduled = cfg["approach_gain_per_s"] * remaining_m if math.isfinite(remaining_m) else 0.0
    return max(slow, min(scheduled, cfg["approach_max_speed_mps"]))


class VisualServo(HarvestState):
    """Moves to the best scan pose, then servos at 20 Hz with forward motion until the fruit is reached."""

    def __init__(self, ports, cfg):
        super().__init__(ports, cfg, ["goal reached", "fruit lost", "goal not reached", PREEMPTED],
                         input_keys=["best_pose", "last_seen_pose", "resume_from_current"],
                         output_keys=["last_seen_pose", "last_seen_features", "servo_result", "error_cause",
                                      "resume_from_current"])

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

    def _servo(self, ud) -> str:
        cfg, ports = self.cfg, self.ports
        ports.servo_initialize()
        tip_T_cam = ports.hand_eye()
        fx, cx, cy = ports.camera_intrinsics()
        start_pose = ports.endpoint()
        if start_pose is None:
            raise HarvestFault("VisualServo: no endpoint state")
        run = ServoRun(tip_T_cam, fx, (cx, cy), start_pose @ tip_T_cam, start_pose.copy(), ports.now(),
                       FrameFeed(ports))
        while True:
            if self.stopping():
                return PREEMPTED
            if ports.paused() and not self._hold_while_paused(run):
                return PREEMPTED
            now = ports.now()
            measured = ports.endpoint()
            frame = run.feed.take()
            if frame is not None:
                outcome = self._take_frame(ud, run, frame, now)
                if outcome is not None:
                    return outcome
            else:
                run.feed.check_alive("VisualServo", cfg["feature_timeout_s"])
            self._check_controller(now)
            if measured is not None:
                outcome = self._stop_test(ud, run, measured, run.feed.latest, now)
                if outcome is not None:
                    return outcome
                self._goal_step(run, measured, now)
            if now - run.t_start > cfg["max_servo_time_s"]:
                ud.error_cause = f"VisualServo: not converged within {cfg['max_servo_time_s']:.0f} s"
                return "goal not reached"
            ports.sleep(1.0 / cfg["servo_rate_hz"])

    def _check_controller(self, now: float) -> None:
        """HarvestFault naming robot_control_right_arm when it showed no sign of life for controller_timeout_s.

        Without it a dead controller reads as full extension: the arm stops while the latched servo status
        still says tracking.
        """
        heartbeat = self.ports.controller_heartbeat()
        timeout = self.cfg["controller_timeout_s"]
        if heartbeat is None or now - heartbeat > timeout:
            since = "ever" if heartbeat is None else f"for {now - heartbeat:.1f} s"
            raise HarvestFault("VisualServo: no sign of life from the robot controller robot_control_right_arm "
                               f"{since} (is it alive?)")

    def _hold_while_paused(self, run: ServoRun) -> bool:
        """Hold the measured pose while paused, then servo on from where the arm is; False when preempted."""
        ports = self.ports
        ports.log("info", "VisualServo: paused, the arm holds")
        held = ports.endpoint()
        if held is not None:
            ports.send_servo_goal(held)
        if not self.wait_while_paused():
            return False
        ports.log("info", "VisualServo: resumed")
        run.goal = ports.endpoint()
        run.feed.restart()
        run.progress.clear()
        return True

    def _take_frame(self, ud, run: ServoRun, features: Features, now: float) -> str | None:
        """A new feature frame: the outcome when it ends the servo (reached, lost), else sets the next velocity."""
        cfg = self.cfg
        seen = features.found and features.size_px >= cfg["min_fruit_area_px"]
        jumped = tracking.jump(run.tracked, features, cfg) if seen else None
        if jumped is not None:  # another object became the largest region: never servo towards it
            run.jumps += 1
            self.ports.log("warn", f"VisualServo: region refused as a jump off the fruit followed: {jumped}")
        if not seen or jumped is not None:
            run.velocity = np.zeros(6)
            run.lost_since = run.lost_since if run.lost_since is not None else now
            if now - run.lost_since >= cfg["lost_timeout_s"]:
                what = "off the fruit followed" if jumped is not None else "out of view"
                self.ports.log("warn", f"VisualServo: fruit {what} for {now - run.lost_since:.1f} s")
                return "fruit lost"
            return None
        run.lost_since = None
        run.tracked = features
        ud.last_seen_pose = self.ports.endpoint_at(features.stamp_s)
        ud.last_seen_features = features
        err_px = self._pixel_error(run, features)
        depth, source = self.depth_estimate(features, run.fx)
        if err_px <= cfg["centre_tolerance_px"] and self._at_standoff(features, depth, source):
            return self._finish(ud, run, "fruit reached: centred at the stand-off", features, depth, source)
        velocity = np.asarray(self.ports.servo_velocity(features, depth), dtype=float)
        if cfg["translation_only"]:
            velocity = rotation_as_translation(velocity, features, run.fx, run.centre, depth)
        gate = min(max(1.0 - err_px / cfg["forward_gate_px"], 0.0), 1.0)
        forward = approach_speed(depth - cfg["nominal_fruit_radius_m"] - cfg["standoff_m"], cfg)
        velocity[2] += forward * gate
        # the linear cap holds at the paper's speed and grows by what the schedule adds to it
        cap = cfg["max_linear_speed_mps"] + forward - cfg["forward_speed_mps"]
        run.velocity = servo.saturate_twist(velocity, cap, cfg["max_angular_speed_radps"])
        return None

    def _at_standoff(self, features: Features, depth: float, source: str) -> bool:
        """The stop test's distance half: the fruit covers stop_coverage, or a metric depth says stand-off."""
        cfg = self.cfg
        return features.coverage >= cfg["stop_coverage"] or (
            source == "metric" and depth - cfg["nominal_fruit_radius_m"] <= cfg["standoff_m"])

    def _stop_test(self, ud, run: ServoRun, measured: np.ndarray, features: Features | None,
                   now: float) -> str | None:
        """The outcome when the arm cannot go on (fully extended, or the maximum approach travelled), else None."""
        cfg = self.cfg
        cam = measured @ run.tip_T_cam
        travelled = float(np.dot(cam[:3, 3] - run.start_cam[:3, 3], run.start_cam[:3, 2]))
        run.progress.append((now, travelled, run.commanded))
        while run.progress and now - run.progress[0][0] > cfg["extension_window_s"]:
            run.progress.popleft()
        if self.ports.servo_status().startswith("ik_failed"):
            run.ik_failed_since = run.ik_failed_since if run.ik_failed_since is not None else now
        else:
            run.ik_failed_since = None
        last = features if features is not None else Features(now, False)
        if (run.ik_failed_since is not None and now - run.ik_failed_since > cfg["ik_failed_grace_s"]) \
                or self._stalled(run, travelled, now):
            # a dead controller stops the arm too (its latched status unchanged): only a sign of life from
            # it after the arm stopped makes this full extension; without one _check_controller raises
            run.extended_since = run.extended_since if run.extended_since is not None else now
            heartbeat = self.ports.controller_heartbeat()
            if heartbeat is not None and heartbeat > run.extended_since:
                return self._finish(ud, run, "arm fully extended", last, float("nan"), "none")
        else:
            run.extended_since = None
        if travelled > cfg["max_approach_m"]:
            return self._finish(ud, run, f"maximum approach of {cfg['max_approach_m']:.2f} m travelled", last,
                                float("nan"), "none")
        return None

    def _stalled(self, run: ServoRun, travelled: float, now: float) -> bool:
        """Fully extended: over a (nearly) full extension window the arm made well under the forward progress asked.

        The window counts as full at 0.9 of its length (the ticks are discrete); the test needs at least twice
        extension_min_progress_m asked, and progress below the larger of that and extension_min_ratio of it.
        """
        cfg = self.cfg
        t0, travelled0, commanded0 = run.progress[0]
        asked = run.commanded - commanded0
        return (now - t0 >= 0.9 * cfg["extension_window_s"]
                and asked > 2.0 * cfg["extension_min_progress_m"]
                and travelled - travelled0 < max(cfg["extension_min_progress_m"], cfg["extension_min_ratio"] * asked))

    def _goal_step(self, run: ServoRun, measured: np.ndarray, now: float) -> None:
        """Integrate the last velocity over one period into the streamed goal (kept near the measured pose).

        With no new features for stale_features_s the stream stops (:meth:`HarvestPorts.stop_servo`: the robot
        controller's damped stop from the measured joints; no blind travel) and sends nothing until a new frame
        arrives; then it starts again from the measured pose.
        """
        cfg = self.cfg
        stale = run.feed.silent_s() > cfg["stale_features_s"]
        if stale != run.holding:
            run.holding = stale
            if stale:
                self.ports.stop_servo()
            else:
                run.goal = measured.copy()
            self.ports.log("info", f"VisualServo: no new features for {run.feed.silent_s():.2f} s, the arm holds"
                           if stale else "VisualServo: features again, servoing on")
        if run.holding:
            return
        period = 1.0 / cfg["servo_rate_hz"]
        run.commanded += float(run.velocity[2]) * period
        goal = servo.camera_twist_to_ee_pose(run.goal, run.tip_T_cam, run.velocity, period)
        run.goal = servo.clamp_lead(goal, measured, cfg["max_goal_lead_m"])
        self.ports.send_servo_goal(run.goal)

    @staticmethod
    def _pixel_error(run: ServoRun, features: Features) -> float:
        """Distance of the fruit's centre of gravity from the image centre, px; -1 when no fruit is seen."""
        if not features.found:
            return -1.0
        return math.hypot(features.cog_x - run.centre[0], features.cog_y - run.centre[1])

    def _finish(self, ud, run: ServoRun, reason: str, features: Features, depth: float, source: str) -> str:
        err_px = self._pixel_error(run, features)
        ud.servo_result = {"reason": reason, "pixel_error_px": err_px, "coverage": features.coverage,
                           "depth_m": depth, "depth_source": source, "servo_time_s": self.ports.now() - run.t_start,
                           "refused_jumps": run.jumps}
        self.ports.log("info", f"VisualServo: {reason} (pixel error {err_px:.1f} px, coverage "
                               f"{features.coverage:.2f})")
        return "goal reached"


class RecoverView(HarvestState):
    """Beyond the paper: return to the last pose that saw the fruit; if still lost, scan again (bounded)."""

    def __init__(self, ports, cfg):
        super().__init__(ports, cfg, ["fruit seen", "still lost", "retries exhausted", PREEMPTED],
                         input_keys=["last_seen_pose", "last_seen_features", "recovery_attempts"],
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
                    jumped = tracking.jump(ud.get("last_seen_features"), features, self.cfg)
                    if jumped is None:
                        self.ports.log("info", f"RecoverView: fruit seen again (attempt {attempts + 1})")
                        ud.resume_from_current = True
                        return "fruit seen"
                    self.ports.log("info", f"RecoverView: the region seen is not the fruit last followed: {jumped}")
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
