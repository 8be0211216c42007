"""Active perception (issue 15): the states that choose views after ScanPlant when the fruit is unseen or seen
only in part, then hand the best reachable view to VisualServo.

* :class:`PlanView` (config/transitions_views.yaml): builds an occupancy grid of the canopy around the
  region where the fruit is expected from the depth frames (:meth:`HarvestPorts.depth_frames`: the
  kinematic SLAM keyframes with the detector's fruit region), asks the next-best-view planner
  (:class:`~eyeinhand.viewplan.planner.ViewPlanner`) for a view, moves there, adds the view's frames to
  the map, re-plans; once the detector sees the fruit, the planner scores the fruit hypothesis' unseen
  surface. Hands off when the fruit covers ``good_area_px`` or no view promises more.
* :class:`MoveToSee` (config/transitions_mts.yaml): the mapless baseline, gradient ascent of the
  detector's fruit area over the view's azimuth and elevation around the same region.

Both end in a named outcome with one log line: ``fruit found`` (best_pose set for VisualServo), ``no
view`` (no candidate, every candidate out of reach, gain below the threshold, views or time spent, the
fruit never seen) or ``no map`` (PlanView: no depth frame, or none new after a view: a stale map). A fruit
whose estimate moves more than ``fruit_moved_m`` between views is handed to VisualServo from the newest
view (the servo closes the loop on where it is now). Settings: config/views.yaml.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from eyeinhand import config
from eyeinhand.config import Param
from eyeinhand.harvest import geometry
from eyeinhand.harvest.base import PREEMPTED, HarvestState, apparent_radius_px, depth_from_size
from eyeinhand.harvest.ports import Features
from eyeinhand.viewplan.frames import fruit_depth_m
from eyeinhand.viewplan.grid import OccupancyGrid
from eyeinhand.viewplan.planner import MoveToSee as GradientAscent
from eyeinhand.viewplan.planner import ViewPlanner, plan_settings, search_region, stem_segments, view_direction

SPEC = [
    Param("roi_front_m", float, "the region of interest's centre lies this far in front of the stem, m", -0.5, 0.5),
    Param("roi_radius_m", float, "radius of the region of interest, m", 0.01, 1.0),
    Param("grid_size_m", float, "edge of the occupancy grid's cube, m", 0.05, 5.0),
    Param("grid_resolution_m", float, "cell edge of the occupancy grid, m", 0.002, 0.2),
    Param("grid_max_range_m", float, "depths beyond this carve free space only, m", 0.05, 10.0),
    Param("grid_stride_px", int, "every this-th pixel of a depth frame is integrated", 1, 64),
    Param("view_distances_m", list, "candidate camera distances from the target, m"),
    Param("view_azimuths_deg", list, "candidate azimuth offsets from the straight-on approach, deg"),
    Param("view_elevations_deg", list, "candidate elevation offsets (> 0: from above), deg"),
    Param("unknown_decay_m", float, "unknown space that attenuates a ray to 1/e, m", 0.001, 10.0),
    Param("motion_cost_per_m", float, "score penalty per metre of camera travel, 1/m", 0.0, 100.0),
    Param("min_gain", float, "planning stops below this expected gain", 0.0, 1.0),
    Param("max_views", int, "views per cycle", 1, 100),
    Param("max_time_s", float, "the view search's hard time limit (moves, settling, looking), s", 1.0, 600.0),
    Param("unseen_time_s", float, "while no view has seen the fruit, no view starts that would end after this, s",
          1.0, 600.0),
    Param("move_s_per_m", float, "planner's move time estimate per metre of camera travel, s/m", 0.0, 1000.0),
    Param("move_s_per_rad", float, "planner's move time estimate per radian of camera turn, s/rad", 0.0, 1000.0),
    Param("view_overhead_s", float, "planner's estimate of settling, looking and mapping at a view, s", 0.0, 600.0),
    Param("stem_clearance_m", float, "cameras and approach lines keep this from the stem surface, m", 0.0, 1.0),
    Param("stem_radius_m", float, "stem radius, m", 0.0, 0.2),
    Param("revisit_spacing_m", float, "candidates this near a visited camera are skipped, m", 0.0, 1.0),
    Param("revisit_angle_deg", float, "before a sighting, candidates this near in direction to a camera that looked "
          "(the scan's, the views') are skipped, deg", 0.0, 90.0),
    Param("surface_points", int, "fruit surface points scored", 10, 10000),
    Param("roi_targets", int, "unknown ROI cells scored", 10, 100000),
    Param("good_area_px", int, "fruit area that hands the view to VisualServo at once, px", 1, 10_000_000),
    Param("min_seen_px", int, "least fruit area of a view handed to VisualServo (less steers the planner only), px",
          1, 10_000_000),
    Param("look_s", float, "time spent taking features and depth frames at each view, s", 0.05, 30.0),
    Param("map_timeout_s", float, "no (new) depth frame this long = no map, s", 0.1, 60.0),
    Param("fruit_moved_m", float, "the fruit estimate moving more than this between views = moved, m", 0.001, 1.0),
    Param("mts_step_deg", float, "MoveToSee: azimuth / elevation step of the probes, deg", 1.0, 60.0),
    Param("mts_min_improvement_px", float, "MoveToSee: least area gain of a step, px", 0.0, 1e6),
    Param("depth_frames_kept", int, "ROS: depth frames kept from lsd_slam/keyframes", 1, 100000),
    Param("features_kept", int, "ROS: feature messages kept to mark a keyframe's fruit", 1, 100000),
    Param("keyframe_feature_gap_s", float, "ROS: features this near a keyframe's stamp mark its fruit, s", 0.0, 5.0),
]


def settings() -> dict:
    """config/views.yaml, checked."""
    return config.check(SPEC, config.defaults("views"), where="config/views.yaml")


@dataclass
class Seen:
    """A view at which the detector saw the fruit."""

    area_px: int
    camera: np.ndarray   # base_T_camera at the frame's stamp
    fruit: np.ndarray    # fruit centre estimate in base


class ViewSearch(HarvestState):
    """What PlanView and MoveToSee share: the region of interest, looking from a view, the hand-off."""

    def __init__(self, ports, cfg):
        super().__init__(ports, cfg, ["fruit found", "no view", "no map", "goal not reached", PREEMPTED],
                         input_keys=["best_pose", "best_area_px"],
                         output_keys=["best_pose", "best_area_px", "error_cause", "view_search"])
        self.views_cfg = settings()

    def region(self) -> tuple[np.ndarray, np.ndarray]:
        """(ROI centre, straight-on unit vector from it towards the home camera), base."""
        return search_region(self.cfg["plant_position_m"][:2], self.home_camera()[:3, 3], self.views_cfg["roi_front_m"])

    def camera_reachable(self, camera: np.ndarray) -> bool:
        return self.ports.reachable(geometry.tip_for_camera(camera, self.ports.hand_eye()))

    def look(self, camera: np.ndarray, what: str, until_s: float):
        """Move the camera to ``camera`` and look for ``look_s``: (reached, largest fruit features or None, the
        camera pose at their stamp, the move's message). Preemption gives reached None. The clock passing
        ``until_s`` (the search's time limit) stops the move (not reached) or cuts the look short."""
        tip_T_cam = self.ports.hand_eye()
        self.views_taken += 1
        result = self.move(geometry.tip_for_camera(camera, tip_T_cam), what, until_s=until_s)
        if result.preempted:
            return None, None, None, result.message
        if not result.reached:
            return False, None, None, result.message
        arrival = self.ports.now()
        best, best_camera = None, None
        while self.ports.now() - arrival < self.views_cfg["look_s"] and self.ports.now() < until_s:
            if self.stopping():
                return None, None, None, "preempted"
            features = self.ports.latest_features()
            if (features is not None and features.stamp_s > arrival and features.found
                    and features.size_px >= self.cfg["min_fruit_area_px"]
                    and (best is None or features.size_px > best.size_px)):
                pose = self.ports.endpoint_at(features.stamp_s)
                if pose is not None:
                    best, best_camera = features, pose @ tip_T_cam
            self.ports.sleep(1.0 / self.cfg["feature_rate_hz"])
        return True, best, best_camera, ""

    def fruit_estimate(self, features: Features, camera: np.ndarray, depth_m: float | None) -> np.ndarray:
        """The fruit centre: the ray through the centre of gravity, at the metric surface depth plus a radius
        when known, else at the depth from the apparent size."""
        fx, cx, cy = self.ports.camera_intrinsics()
        ray = np.array([(features.cog_x - cx) / fx, (features.cog_y - cy) / fx, 1.0])
        radius = self.cfg["nominal_fruit_radius_m"]
        if depth_m is not None:
            centre = depth_m * ray + radius * ray / np.linalg.norm(ray)
        else:
            distance = depth_from_size(radius, apparent_radius_px(features.size_px, features.bbox), fx)
            centre = distance * ray / np.linalg.norm(ray)
        return camera[:3, :3] @ centre + camera[:3, 3]

    def in_region(self, fruit: np.ndarray, camera: np.ndarray, centre: np.ndarray) -> np.ndarray:
        """``fruit``, or, when it lies more than roi_radius_m from the region's ``centre``, the point of the camera's
        ray through it nearest that centre: a fruit seen in part looks small, so its depth from the apparent size
        comes out too far, and views planned around it miss the fruit (or none is reachable)."""
        if np.linalg.norm(fruit - centre) <= self.views_cfg["roi_radius_m"]:
            return fruit
        origin = camera[:3, 3]
        ray = (fruit - origin) / np.linalg.norm(fruit - origin)
        return origin + max(float((centre - origin) @ ray), 0.0) * ray

    def execute(self, ud) -> str:
        """The search (:meth:`search`); ``view_search`` records how many views it moved to and how long it took
        (application_control_node publishes it with the servo's result)."""
        self.views_taken = 0
        started = self.ports.now()
        if self.scan_seen_well(ud):
            self.ports.log("info", f"{self.label()}: the scan saw the fruit well ({ud.best_area_px} px); "
                                   "no views needed")
            outcome = "fruit found"
        else:
            outcome = self.search(ud)
        ud.view_search = {"state": self.label(), "views": self.views_taken,
                          "time_s": round(self.ports.now() - started, 3), "outcome": outcome}
        return outcome

    def search(self, ud) -> str:
        raise NotImplementedError

    def not_found(self, views: int, what: str, glimpse: float, why: str) -> str:
        """The reason a search gives up: nothing seen, or the fruit seen only in part (``glimpse`` px, under
        min_seen_px: too little for the servo to hold)."""
        if glimpse > 0:
            return (f"fruit not found (seen only in part: {glimpse:.0f} px at most, under "
                    f"{self.views_cfg['min_seen_px']} px) after {views} {what}: {why}")
        return f"fruit not found after {views} {what}: {why}"

    def limit(self, t0: float, until: float, seen: bool) -> tuple[float, str]:
        """(the clock time no new view may end after, its name): the hard limit ``until`` (t0 + max_time_s) once
        the fruit has been seen (by the scan or a view), else the earlier t0 + unseen_time_s."""
        vc = self.views_cfg
        if seen or t0 + vc["unseen_time_s"] >= until:
            return until, f"time limit of {vc['max_time_s']:.0f} s"
        return t0 + vc["unseen_time_s"], f"{vc['unseen_time_s']:.0f} s limit for a search that has not seen the fruit"

    def hand_off(self, ud, seen: Seen, why: str) -> str:
        """best_pose: the seen view's camera turned to the fruit estimate, or, when the IK does not reach that
        (a view at the edge of the arm's reach), the seen view itself; VisualServo starts there."""
        tip_T_cam = self.ports.hand_eye()
        ud.best_pose = geometry.tip_for_camera(geometry.camera_looking_at(seen.camera[:3, 3], seen.fruit), tip_T_cam)
        if not self.ports.reachable(ud.best_pose):
            ud.best_pose = geometry.tip_for_camera(seen.camera, tip_T_cam)
            why += "; the view turned to the fruit is out of reach, the servo starts from the view as seen"
        ud.best_area_px = seen.area_px
        self.ports.log("info", f"{self.label()}: servo start view with fruit area {seen.area_px} px ({why})")
        return "fruit found"

    def give_up(self, ud, why: str) -> str:
        ud.error_cause = f"{self.label()}: {why}"
        self.ports.log("warn", ud.error_cause)
        return "no view"

    def label(self) -> str:
        return type(self).__name__

    def scan_seen_well(self, ud) -> bool:
        """ScanPlant already saw the fruit well enough: nothing to search."""
        return ud.get("best_pose") is not None and int(ud.get("best_area_px") or 0) >= self.views_cfg["good_area_px"]


class PlanView(ViewSearch):
    """Next-best-view search on the occupancy grid (module docstring)."""

    def search(self, ud) -> str:
        vc = self.views_cfg
        t0 = self.ports.now()
        centre, straight_on = self.region()
        grid = OccupancyGrid(centre, vc["grid_size_m"], vc["grid_resolution_m"])
        planner = ViewPlanner(grid, centre, straight_on, self.camera_reachable,
                              stem_segments(self.cfg["plant_position_m"][:2], vc["stem_radius_m"]),
                              plan_settings(vc, self.cfg["nominal_fruit_radius_m"] + self.cfg["standoff_m"]),
                              looked=[c[:3, 3] for c in self.scan_cameras()])
        # the frames of the scan before (and of the way home): a move takes at most move_timeout_s
        self._map_start = t0 - self.cfg["move_timeout_s"]
        if not (self._integrate(grid) or self._wait_frames(grid)):
            ud.error_cause = (f"PlanView: no depth frame for the map within {vc['map_timeout_s']:.1f} s "
                              "(is lsd_slam running in kinematic mode?)")
            self.ports.log("warn", ud.error_cause)
            return "no map"
        best: Seen | None = None   # the largest sighting of at least min_seen_px
        glimpse = 0                # the largest fruit area seen below it, px
        tip_T_cam = self.ports.hand_eye()
        until = t0 + vc["max_time_s"]
        while True:
            if self.stopping():
                return PREEMPTED
            # no view has seen the fruit yet: only views that end within unseen_time_s start
            limit, name = self.limit(t0, until, best is not None or ud.get("best_pose") is not None)
            if self.ports.now() >= limit:
                why = f"{name} reached"
                if best is not None:
                    return self.hand_off(ud, best, f"best view seen; {why}")
                return self.give_up(ud, self.not_found(len(planner.visited), "view(s)", glimpse, why))
            here = self.ports.endpoint()
            current = None if here is None else here @ tip_T_cam
            planning = self.ports.now()
            view, why = planner.next_view(current, limit - self.ports.now(), name)
            if view is None:
                if best is not None:
                    return self.hand_off(ud, best, f"best view seen; planning stopped: {why}")
                return self.give_up(ud, self.not_found(len(planner.visited), "view(s)", glimpse, why))
            self.ports.log("info", f"PlanView: view {len(planner.visited) + 1}: azimuth {view.azimuth_deg:+.0f}, "
                                   f"elevation {view.elevation_deg:+.0f} deg, expected gain {view.gain:.2f}")
            moving = self.ports.now()
            reached, features, camera, message = self.look(view.camera, f"PlanView view {len(planner.visited) + 1}",
                                                           until)
            if reached is None:
                return PREEMPTED
            planner.mark_visited(view.camera)
            if not reached:
                self.ports.log("warn", f"PlanView: view not reached ({message}); planning on")
                continue
            mapping = self.ports.now()
            frames = self._integrate(grid) or self._wait_frames(grid, until)
            travel, turn = planner.motion(view, current)
            done = self.ports.now()
            self.ports.log("info", f"PlanView: timing of view {len(planner.visited)}: {done - planning:.1f} s "
                                   f"(estimated {planner.view_time_s(view, current):.1f}; camera travel "
                                   f"{travel:.2f} m, turn {turn:.2f} rad): planning {moving - planning:.1f}, move "
                                   f"and look {mapping - moving:.1f}, map {done - mapping:.1f} s; fruit area "
                                   f"{0 if features is None else features.size_px} px")
            if not frames and self.ports.now() < until:
                ud.error_cause = (f"PlanView: the map is stale: no new depth frame within {vc['map_timeout_s']:.1f} s "
                                  "of reaching a view")
                self.ports.log("warn", ud.error_cause)
                return "no map"
            if features is None:
                continue
            fruit = self.in_region(self.fruit_estimate(features, camera, self._fruit_depth(frames)), camera, centre)
            seen = Seen(features.size_px, camera, fruit)
            if planner.fruit is not None and np.linalg.norm(fruit - planner.fruit[0]) > vc["fruit_moved_m"]:
                moved = np.linalg.norm(fruit - planner.fruit[0])
                return self.hand_off(ud, seen, f"the fruit moved {moved * 1000:.0f} mm between views; "
                                               "servoing from the newest view")
            if planner.fruit is None:
                planner.set_fruit(fruit, self.cfg["nominal_fruit_radius_m"])
                planner.observe(view.camera)  # what this view saw of the new hypothesis
            if seen.area_px >= vc["min_seen_px"] and (best is None or seen.area_px > best.area_px):
                best = seen
                planner.sighted = True
            glimpse = max(glimpse, seen.area_px) if best is None else glimpse
            if best is not None and best.area_px >= vc["good_area_px"]:
                return self.hand_off(ud, best, f"seen well after {len(planner.visited)} view(s)")

    def _integrate(self, grid: OccupancyGrid) -> list:
        """Add the depth frames stamped after the newest one in the map; the frames added."""
        since = grid.last_stamp_s if grid.last_stamp_s is not None else self._map_start
        frames = self.ports.depth_frames(since)
        for frame in frames:
            grid.integrate(frame, self.views_cfg["grid_stride_px"], self.views_cfg["grid_max_range_m"])
        if frames:
            self.ports.show_map(grid)
        return frames

    def _wait_frames(self, grid: OccupancyGrid, until_s: float | None = None) -> list:
        """Wait up to map_timeout_s (and not past ``until_s``) for new depth frames; the frames integrated ([] at
        the timeout)."""
        deadline = self.ports.now() + self.views_cfg["map_timeout_s"]
        if until_s is not None:
            deadline = min(deadline, until_s)
        while self.ports.now() < deadline and not self.stopping():
            frames = self._integrate(grid)
            if frames:
                return frames
            self.ports.sleep(1.0 / self.cfg["feature_rate_hz"])
        return []

    @staticmethod
    def _fruit_depth(frames: list) -> float | None:
        depths = [d for d in (fruit_depth_m(f) for f in frames) if d is not None]
        return depths[-1] if depths else None


class MoveToSee(ViewSearch):
    """3D-Move-To-See style baseline: gradient ascent of the fruit area around the region (module docstring)."""

    def search(self, ud) -> str:
        vc = self.views_cfg
        t0 = self.ports.now()
        until = t0 + vc["max_time_s"]
        centre, straight_on = self.region()
        distance = float(vc["view_distances_m"][0])
        ascent = GradientAscent(vc["mts_step_deg"], vc["mts_min_improvement_px"], vc["max_views"],
                                (min(vc["view_elevations_deg"]), max(vc["view_elevations_deg"])),
                                (min(vc["view_azimuths_deg"]), max(vc["view_azimuths_deg"])))
        ascent.record((0.0, 0.0), float(ud.get("best_area_px") or 0) if ud.get("best_pose") is not None else 0.0)
        seen: dict[tuple, Seen] = {}
        while True:
            if self.stopping():
                return PREEMPTED
            sighted = any(s.area_px >= vc["min_seen_px"] for s in seen.values())
            limit, name = self.limit(t0, until, sighted or ud.get("best_pose") is not None)
            if self.ports.now() >= limit:
                return self._end(ud, seen, ascent, f"{name} reached")
            probe, why = ascent.next_probe()
            if probe is None:
                return self._end(ud, seen, ascent, why)
            camera = geometry.camera_looking_at(centre + distance * view_direction(straight_on, *probe), centre)
            if not self.camera_reachable(camera):
                ascent.record(probe, -math.inf)
                continue
            reached, features, at, message = self.look(camera, f"MoveToSee probe {ascent.views}", until)
            if reached is None:
                return PREEMPTED
            if not reached:
                self.ports.log("warn", f"MoveToSee: probe not reached ({message})")
                ascent.record(probe, -math.inf)
                continue
            area = float(features.size_px) if features is not None else 0.0
            ascent.record(probe, area)
            if features is not None:
                seen[probe] = Seen(features.size_px, at, self.fruit_estimate(features, at, None))
                if features.size_px >= vc["good_area_px"]:
                    return self.hand_off(ud, seen[probe], f"seen well after {ascent.views} probe(s)")

    def _end(self, ud, seen: dict, ascent: GradientAscent, why: str) -> str:
        best = max(seen.values(), key=lambda s: s.area_px, default=None)
        if best is not None and best.area_px >= self.views_cfg["min_seen_px"]:
            return self.hand_off(ud, best, f"ascent stopped: {why}")
        if ud.get("best_pose") is not None:
            self.ports.log("info", f"MoveToSee: the scan's view stays the best ({why})")
            return "fruit found"
        return self.give_up(ud, self.not_found(ascent.views, "probe(s)", best.area_px if best else 0, why))
