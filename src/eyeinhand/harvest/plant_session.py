"""The whole-plant session (issue 14): map the plant, then harvest every ripe reachable fruit, one after another.

States (config/transitions_plant.yaml wires them):

* :class:`MapPlant` moves along its scan waypoints (``scan_waypoints``: azimuths about the stem and
  heights, so that a lower leg sees the low fruits whole, :func:`scan_waypoint_cameras`) while the
  world model node fuses every fruit region of every frame into its map (a visit that starts from a
  map an earlier session worked on, some fruit not just ``seen``, scans only
  ``revisit_scan_waypoints``: the harvested points need no sensing), then reads the map; it scans again
  (``rescan_waypoints``) when SelectFruit finds nothing left after a fruit came off since the last scan
  (that fruit may have hidden another);
* :class:`SelectFruit` picks the next of the map's confirmed fruits (the world model confirms a hypothesis
  by its evidence, :meth:`eyeinhand.world.model.WorldModel.confirms`): ripe (``ripe_classes``), not
  harvested, attempted fewer than ``max_attempts`` times in this session, with
  an approach that the robot's IK reaches (start and stand-off) whose camera path keeps
  ``stem_clearance_m`` from every stem of the map (and the pole) and from every other fruit; the
  cheapest approach (camera travel to its start plus the approach itself) first. Fruits with no such
  approach are marked unreachable. When none is left it sends MapPlant to look again if a fruit was
  harvested since the last scan, else it ends the session, as it does when the ``time_budget_s`` is spent;
* :class:`ApproachFruit` is :class:`~eyeinhand.harvest.states.VisualServo` on the features of the
  target alone (:class:`TargetFeatures`: of every region of a frame, the one at the target's
  projection, then the one tracked from frame to frame), so a neighbour does not capture the servo;
* :class:`HarvestFruit` performs the harvest action (the simulator detaches the fruit the camera is
  centred on; on a robot a gripper command, config/plant_session.yaml) and writes the outcome to the map;
* :class:`MarkFailed` writes why an approach failed; :class:`Retreat` backs the camera out along
  the approach line, so the next move does not sweep through the plant.

Userdata added to the one-fruit cycle's: ``target_id``, ``target_position`` (base, m),
``session_start_s``, ``attempts`` ({fruit id: count}), ``tried`` (set of (fruit id, approach azimuth)),
``approach_line`` ((start camera, stand-off camera) 4x4 poses), ``scan_harvests`` (fruits harvested since
the last scan), ``rescan`` (SelectFruit asks MapPlant to look again).
"""
from __future__ import annotations

import functools
import math
from abc import abstractmethod
from dataclasses import dataclass

import numpy as np

from eyeinhand import config
from eyeinhand.config import Param
from eyeinhand.errors import ConfigError
from eyeinhand.harvest import geometry
from eyeinhand.harvest.base import PREEMPTED, HarvestState
from eyeinhand.harvest.ports import Features, HarvestFault, HarvestPorts
from eyeinhand.harvest.states import VisualServo

SPEC = (
    Param("ripe_classes", list, "ripeness classes of the detector that are harvested"),
    Param("time_budget_s", float, "the session ends when this much time has passed since its scan began, s",
          1.0, 86400.0),
    Param("max_attempts", int, "approaches to one fruit in one session", 1, 20),
    Param("start_distance_m", float, "an approach starts with the camera this far from the fruit centre, m",
          0.1, 1.0),
    Param("approach_azimuths_deg", list, "approach directions tried, about z from the straight-on one, deg"),
    Param("stem_clearance_m", float, "the camera's approach path keeps this far from a stem or another fruit, m",
          0.0, 0.2),
    Param("pole_radius_m", float, "the pole at plant_position_m is a vertical stem of this radius; 0 = none, m",
          0.0, 0.2),
    Param("map_settle_s", float, "after the scan the world model gets this long to fuse the last frames, s",
          0.0, 10.0),
    Param("scan_waypoints", list, "MapPlant's scan of a first visit: [azimuth about the stem deg, height above home m] "
                                  "each"),
    Param("revisit_scan_waypoints", list, "the same, of a visit that starts from a stored map"),
    Param("rescan_waypoints", list, "the same, looking again when nothing is left after a harvest; [] = never"),
    Param("acquire_gate_px", float, "the target's first region: its centre within this of the map's projection, px",
          1.0, 1000.0),
    Param("target_gate_px", float, "the target's region then: its centre within this of the tracked one, px",
          1.0, 1000.0),
    Param("harvest_action", str, "sim: call harvest_service; gripper: send gripper_command",
          choices=("sim", "gripper")),
    Param("harvest_service", str, "sim: the std_srvs/Trigger service of the harvest action"),
    Param("gripper_command", str, "gripper: the EndEffectorCommand command of the harvest action"),
    Param("gripper_args", str, "gripper: its JSON args"),
    Param("gripper_time_s", float, "gripper: the harvest action takes this long, s", 0.0, 30.0),
    Param("world_model_node", str, "the world model node (its ~query, ~set_status, ~map)"),
    Param("service_timeout_s", float, "wait for a world-model or harvest service at most this long, s", 0.1, 60.0),
)

UNAVAILABLE = ("harvested",)  # statuses never selected again


@functools.lru_cache(maxsize=1)
def _defaults() -> dict:
    return config.check(SPEC, config.defaults("plant_session"), where="config/plant_session.yaml", allow_extra=True)


def plant_settings(cfg: dict) -> dict:
    """The session's settings: ``cfg['plant']`` (the node's, from config/plant_session.yaml) or the file's."""
    return cfg.get("plant") or _defaults()


@dataclass(frozen=True)
class MapFruit:
    """One fruit of the world model's map, as the session uses it."""

    id: int
    position: np.ndarray  # base, m
    radius_m: float
    ripeness: str
    status: str
    confirmed: bool = False  # the world model's evidence makes it a fruit


@dataclass(frozen=True)
class Region:
    """One fruit region of an image (eyeinhand/FruitDetections entry)."""

    cog: tuple[float, float]  # px
    area_px: float
    bbox: tuple[int, int, int, int]  # x, y, width, height, px
    ripeness: str


@dataclass(frozen=True)
class Regions:
    """Every fruit region of one image."""

    stamp_s: float
    regions: tuple[Region, ...]
    image_width: int = 640
    image_height: int = 480


class PlantPorts(HarvestPorts):
    """What the plant session needs beyond the one-fruit cycle: the world map, every region, the harvest action."""

    @abstractmethod
    def map_fruits(self) -> list[MapFruit]:
        """Every fruit of the map (HarvestFault when the world model does not answer)."""

    @abstractmethod
    def map_stems(self) -> list[tuple[np.ndarray, np.ndarray, float]]:
        """The stems of the map: (start, end, radius), base, m."""

    @abstractmethod
    def set_fruit_status(self, fruit_id: int, status: str, reason: str = "") -> None:
        """Write a fruit's status to the map (saved before it returns); HarvestFault when refused."""

    @abstractmethod
    def harvest(self) -> tuple[bool, str]:
        """Perform the harvest action: (whether a fruit came off, what happened)."""

    @abstractmethod
    def latest_regions(self) -> Regions | None:
        """Every fruit region of the newest image (None before the first)."""


def required_services(plant: dict) -> list[str]:
    """The services a plant session cannot start without: the world model's query and set_status, and the
    simulator's harvest action when ``harvest_action`` is sim (ColdBoot waits for them)."""
    node = plant["world_model_node"].rstrip("/")
    return [f"{node}/query", f"{node}/set_status"] + ([plant["harvest_service"]] if plant["harvest_action"] == "sim"
                                                      else [])


def uses_plant_session(labels) -> bool:
    """Whether a state machine of these state labels runs the plant session's states."""
    return bool(set(labels) & set(STATES))


MAX_SCAN_LIFT_M = 0.5  # a scan waypoint lies at most this far above or below home, m


def scan_waypoint(entry) -> tuple[float, float]:
    """(azimuth deg, lift m) of one scan_waypoints entry; ConfigError naming a bad one."""
    if not (isinstance(entry, (list, tuple)) and len(entry) == 2
            and all(isinstance(v, (int, float)) and math.isfinite(v) for v in entry)):
        raise ConfigError(f"scan waypoint {entry!r} must be [azimuth deg, height above home m]")
    azimuth, lift = geometry.scan_angle_pair(float(entry[0]))[0], float(entry[1])
    if abs(lift) > MAX_SCAN_LIFT_M:
        raise ConfigError(f"scan waypoint {list(entry)}: its height is more than {MAX_SCAN_LIFT_M} m from home's")
    return azimuth, lift


def scan_waypoint_cameras(home: np.ndarray, plant_xy, waypoints) -> list[np.ndarray]:
    """Camera poses (base_T_camera) of MapPlant's scan waypoints, each [azimuth deg, lift m]: the camera on the
    horizontal circle through ``home`` about the stem at ``plant_xy`` (base, m), ``azimuth`` from home's
    direction (as scan_angles_deg's), ``lift`` higher than home (negative: lower), facing the stem
    horizontally at its own height; [0, 0] is home itself."""
    home = np.asarray(home, float)
    plant = np.asarray(plant_xy, float)[:2]
    radius = float(np.linalg.norm(plant - home[:2, 3]))
    out = []
    for entry in waypoints:
        azimuth, lift = scan_waypoint(entry)
        if abs(azimuth) < 1e-9 and abs(lift) < 1e-9:
            out.append(home.copy())
        else:
            out.append(geometry.scan_camera_poses(plant, float(home[2, 3]) + lift, home[:2, 3], radius, [azimuth])[0])
    return out


def segment_distance(p0, p1, q0, q1) -> float:
    """Shortest distance between the segments p0-p1 and q0-q1 (a point when both ends coincide), m."""
    p0, p1, q0, q1 = (np.asarray(v, float) for v in (p0, p1, q0, q1))
    u, v, w = p1 - p0, q1 - q0, p0 - q0
    a, b, c, d, e = u @ u, u @ v, v @ v, u @ w, v @ w

    def best_t(s):
        return float(np.clip((b * s + e) / c, 0.0, 1.0)) if c > 1e-12 else 0.0

    def best_s(t):
        return float(np.clip((b * t - d) / a, 0.0, 1.0)) if a > 1e-12 else 0.0

    # the distance is convex in (s, t): its minimum is the free one or lies on an edge of the unit square
    candidates = [(s, best_t(s)) for s in (0.0, 1.0)] + [(best_s(t), t) for t in (0.0, 1.0)]
    denominator = a * c - b * b
    if denominator > 1e-12:
        s, t = (b * e - c * d) / denominator, (a * e - b * d) / denominator
        if 0.0 <= s <= 1.0 and 0.0 <= t <= 1.0:
            candidates.append((s, t))
    return float(min(np.linalg.norm(w + s * u - t * v) for s, t in candidates))


@dataclass(frozen=True)
class Approach:
    """One way in to a fruit: the start and stand-off camera poses on a line through its centre."""

    fruit: MapFruit
    azimuth_deg: float
    start: np.ndarray  # base_T_camera at the start, 4x4
    end: np.ndarray  # base_T_camera at the stand-off, 4x4
    cost_m: float  # camera travel: from where it is to the start, then to the stand-off, m


class TargetFeatures:
    """The harvest ports with ``latest_features`` narrowed to the target fruit (everything else passes through).

    Of the regions of each new frame (ripe classes only), the one whose box holds, or whose centre lies
    nearest to, the reference point: the target's tracked centre of the last frame (within
    ``target_gate_px``), else its map position projected with the camera pose at the frame's stamp
    (within ``acquire_gate_px``: the map's error seen from the approach's start).
    """

    def __init__(self, ports: PlantPorts, cfg: dict):
        self._ports, self._cfg, self._plant = ports, cfg, plant_settings(cfg)
        self._target: np.ndarray | None = None
        self._tracked: tuple[float, float] | None = None
        self._cache: tuple[float, Features] | None = None

    def __getattr__(self, name):
        return getattr(self._ports, name)

    def aim(self, position) -> None:
        """Follow the fruit at ``position`` (base, m) from the next frame on."""
        self._target = np.asarray(position, float)
        self._tracked, self._cache = None, None

    def _predicted(self, stamp_s: float) -> tuple[float, float] | None:
        pose = self._ports.endpoint_at(stamp_s)
        if pose is None or self._target is None:
            return None
        camera = pose @ self._ports.hand_eye()
        local = camera[:3, :3].T @ (self._target - camera[:3, 3])
        if local[2] <= 1e-3:
            return None
        fx, cx, cy = self._ports.camera_intrinsics()
        return cx + fx * local[0] / local[2], cy + fx * local[1] / local[2]

    def latest_features(self) -> Features | None:
        frame = self._ports.latest_regions()
        if frame is None:
            return None
        if self._cache is not None and self._cache[0] == frame.stamp_s:
            return self._cache[1]
        reference, gate = self._tracked, self._plant["target_gate_px"]
        if reference is None:
            reference, gate = self._predicted(frame.stamp_s), self._plant["acquire_gate_px"]
        chosen = None
        if reference is not None:
            ripe = [r for r in frame.regions if r.ripeness in self._plant["ripe_classes"]]
            chosen = pick_region(ripe, reference, gate)
        if chosen is None:
            features = Features(frame.stamp_s, False, image_width=frame.image_width, image_height=frame.image_height)
        else:
            self._tracked = chosen.cog
            features = Features(frame.stamp_s, True, chosen.cog[0], chosen.cog[1], int(chosen.area_px),
                                tuple(int(v) for v in chosen.bbox), frame.image_width, frame.image_height)
        self._cache = (frame.stamp_s, features)
        return features


def pick_region(regions, reference, gate_px: float) -> Region | None:
    """The region whose box holds ``reference`` (the nearest centre of those), else the nearest within the gate."""
    u, v = reference

    def distance(r: Region) -> float:
        return math.hypot(r.cog[0] - u, r.cog[1] - v)

    holding = [r for r in regions
               if r.bbox[0] <= u <= r.bbox[0] + r.bbox[2] and r.bbox[1] <= v <= r.bbox[1] + r.bbox[3]]
    if holding:
        return min(holding, key=distance)
    near = [r for r in regions if distance(r) <= gate_px]
    return min(near, key=distance) if near else None


def record_status(ports: PlantPorts, fruit_id: int, status: str, reason: str = "") -> None:
    """Write ``status`` to the map's fruit ``fruit_id`` (the world model resolves an id it merged into
    another); a map that dropped the fruit meanwhile only gets a warning (the session goes on)."""
    try:
        ports.set_fruit_status(fruit_id, status, reason)
    except HarvestFault as err:
        ports.log("warn", f"fruit {fruit_id}: status {status} not recorded in the map: {err}")


class MapPlant(HarvestState):
    """Scans the plant (fewer waypoints when the map already knows it) and reads the world model's map."""

    def __init__(self, ports: PlantPorts, cfg):
        super().__init__(ports, cfg, ["mapped", "no ripe fruit", "goal not reached", PREEMPTED],
                         input_keys=["rescan", "session_start_s", "attempts", "tried"],
                         output_keys=["session_start_s", "attempts", "tried", "error_cause", "scan_harvests", "rescan"])
        self.plant = plant_settings(cfg)
        for key in ("scan_waypoints", "revisit_scan_waypoints", "rescan_waypoints"):  # a bad entry: one line when
            if not self.plant[key] and key != "rescan_waypoints":                     # the machine is built
                raise ConfigError(f"{key} is empty: MapPlant needs at least one scan waypoint")
            for entry in self.plant[key]:
                scan_waypoint(entry)

    def execute(self, ud) -> str:
        rescan, ud.rescan, ud.scan_harvests = bool(ud.get("rescan")), False, 0
        if rescan:  # SelectFruit found nothing left after a harvest: the session goes on, its attempts kept
            waypoints = self.plant["rescan_waypoints"]
            self.ports.log("info", "MapPlant: a fruit came off since the last scan and nothing is left; looking again")
        else:
            ud.session_start_s = self.ports.now()
            ud.attempts, ud.tried = {}, set()
            stored = self.ports.map_fruits()
            # a map that an earlier session worked on (some status beyond seen): a revisit. The map of a first
            # visit holds only what the detections of the moves so far added, all seen.
            revisit = any(f.status != "seen" for f in stored)
            waypoints = self.plant["revisit_scan_waypoints" if revisit else "scan_waypoints"]
            on_plant = sum(f.status not in UNAVAILABLE for f in stored)
            self.ports.log("info", f"MapPlant: revisit, the map knows {on_plant} fruits on the plant; short scan"
                           if revisit else "MapPlant: first visit; full scan")
        reached = False
        tip_T_cam = self.ports.hand_eye()
        cameras = scan_waypoint_cameras(self.home_camera(), self.cfg["plant_position_m"], waypoints)
        for index, camera in enumerate(cameras):
            result = self.move(geometry.tip_for_camera(camera, tip_T_cam), f"MapPlant waypoint {index + 1}")
            if result.preempted:
                return PREEMPTED
            reached = reached or result.reached
            if not result.reached:
                self.ports.log("warn", f"MapPlant: waypoint {index + 1} skipped: {result.message}")
        if not reached:
            ud.error_cause = "MapPlant: no scan waypoint reached"
            return "goal not reached"
        self.ports.sleep(self.plant["map_settle_s"])
        fruits = [f for f in self.ports.map_fruits() if f.confirmed]
        ripe = [f for f in fruits if f.ripeness in self.plant["ripe_classes"] and f.status not in UNAVAILABLE]
        self.ports.log("info", f"MapPlant: the map holds {len(fruits)} confirmed fruits, {len(ripe)} ripe to harvest")
        return "mapped" if ripe else "no ripe fruit"


class SelectFruit(HarvestState):
    """The next fruit and its cheapest clear, reachable approach; ends the session when none is left."""

    def __init__(self, ports: PlantPorts, cfg):
        super().__init__(ports, cfg, ["fruit chosen", "look again", "none left", "budget spent", PREEMPTED],
                         input_keys=["session_start_s", "attempts", "tried", "scan_harvests"],
                         output_keys=["target_id", "target_position", "best_pose", "approach_line", "attempts",
                                      "tried", "resume_from_current", "recovery_attempts", "rescan"])
        self.plant = plant_settings(cfg)

    def execute(self, ud) -> str:
        if self.stopping():
            return PREEMPTED
        elapsed = self.ports.now() - ud.session_start_s
        if elapsed > self.plant["time_budget_s"]:
            self.ports.log("info", f"SelectFruit: time budget of {self.plant['time_budget_s']:.0f} s spent")
            return "budget spent"
        fruits = [f for f in self.ports.map_fruits() if f.confirmed]
        attempts, tried = dict(ud.attempts), set(ud.tried)
        candidates = [f for f in fruits if f.ripeness in self.plant["ripe_classes"] and f.status not in UNAVAILABLE
                      and attempts.get(f.id, 0) < self.plant["max_attempts"]]
        best, blocked = None, []
        for fruit in candidates:
            options = [a for a in self.approaches(fruit, fruits) if (fruit.id, a.azimuth_deg) not in tried]
            if not options:
                blocked.append(fruit)
                continue
            cheapest = min(options, key=lambda a: a.cost_m)
            if best is None or cheapest.cost_m < best.cost_m:
                best = cheapest
        for fruit in blocked:
            if fruit.status != "unreachable" and attempts.get(fruit.id, 0) == 0:
                record_status(self.ports, fruit.id, "unreachable")
                self.ports.log("info", f"SelectFruit: fruit {fruit.id} has no clear approach the arm reaches")
        if best is None:
            if ud.get("scan_harvests", 0) > 0 and self.plant["rescan_waypoints"]:
                ud.rescan = True
                self.ports.log("info", f"SelectFruit: no ripe reachable fruit left after {elapsed:.1f} s; "
                                       f"{ud.scan_harvests} came off since the last scan, looking again")
                return "look again"
            self.ports.log("info", f"SelectFruit: no ripe reachable fruit left after {elapsed:.1f} s")
            return "none left"
        fruit = best.fruit
        attempts[fruit.id] = attempts.get(fruit.id, 0) + 1
        tried.add((fruit.id, best.azimuth_deg))
        ud.attempts, ud.tried = attempts, tried
        ud.target_id, ud.target_position = fruit.id, fruit.position.copy()
        ud.best_pose = geometry.tip_for_camera(best.start, self.ports.hand_eye())
        ud.approach_line = (best.start, best.end)
        ud.resume_from_current, ud.recovery_attempts = False, 0
        record_status(self.ports, fruit.id, "attempted")
        self.ports.log("info", f"SelectFruit: fruit {fruit.id} at {np.round(fruit.position, 3).tolist()} m, approach "
                               f"{best.azimuth_deg:+.0f} deg, {best.cost_m:.2f} m of camera travel "
                               f"(attempt {attempts[fruit.id]})")
        return "fruit chosen"

    def obstacles(self) -> list[tuple[np.ndarray, np.ndarray, float]]:
        """The map's stems, and the pole at plant_position_m when pole_radius_m > 0."""
        stems = list(self.ports.map_stems())
        if self.plant["pole_radius_m"] > 0.0:
            x, y = self.cfg["plant_position_m"][:2]
            stems.append((np.array([x, y, -2.0]), np.array([x, y, 3.0]), self.plant["pole_radius_m"]))
        return stems

    def approaches(self, fruit: MapFruit, fruits: list[MapFruit]) -> list[Approach]:
        """The clear approaches to ``fruit`` the IK reaches (start and stand-off), with their cost."""
        cfg, plant = self.cfg, self.plant
        tip_T_cam = self.ports.hand_eye()
        here = self.ports.endpoint()
        camera_now = (here @ tip_T_cam)[:3, 3] if here is not None else self.home_camera()[:3, 3]
        home = self.home_camera()[:3, 3]
        straight = fruit.position[:2] - home[:2]
        straight /= max(np.linalg.norm(straight), 1e-9)
        standoff = cfg["nominal_fruit_radius_m"] + cfg["standoff_m"]
        stems = self.obstacles()
        others = [f for f in fruits if f.id != fruit.id and f.status not in UNAVAILABLE]  # on the plant
        out = []
        for azimuth in plant["approach_azimuths_deg"]:
            a = math.radians(float(azimuth))
            d = np.array([straight[0] * math.cos(a) - straight[1] * math.sin(a),
                          straight[0] * math.sin(a) + straight[1] * math.cos(a), 0.0])
            start_position = fruit.position - plant["start_distance_m"] * d
            end_position = fruit.position - standoff * d
            clearance = plant["stem_clearance_m"]
            if any(segment_distance(start_position, end_position, s0, s1) < radius + clearance
                   for s0, s1, radius in stems):
                continue
            if any(segment_distance(start_position, end_position, f.position, f.position) < f.radius_m + clearance
                   for f in others):
                continue
            start = geometry.camera_looking_at(start_position, fruit.position)
            end = geometry.camera_looking_at(end_position, fruit.position)
            if not (self.ports.reachable(geometry.tip_for_camera(end, tip_T_cam))
                    and self.ports.reachable(geometry.tip_for_camera(start, tip_T_cam))):
                continue
            cost = float(np.linalg.norm(start_position - camera_now) + np.linalg.norm(end_position - start_position))
            out.append(Approach(fruit, float(azimuth), start, end, cost))
        return out


class ApproachFruit(VisualServo):
    """VisualServo to the chosen fruit, on its own features (:class:`TargetFeatures`)."""

    def __init__(self, ports: PlantPorts, cfg):
        self.target = TargetFeatures(ports, cfg)
        super().__init__(self.target, cfg)
        self._input_keys = tuple(self._input_keys) + ("target_position",)

    def execute(self, ud) -> str:
        self.target.aim(ud.target_position)
        return super().execute(ud)


class HarvestFruit(HarvestState):
    """The harvest action at the stand-off; the map records harvested, or failed with what happened."""

    def __init__(self, ports: PlantPorts, cfg):
        super().__init__(ports, cfg, ["harvested", "missed", PREEMPTED], input_keys=["target_id", "scan_harvests"],
                         output_keys=["scan_harvests"])

    def execute(self, ud) -> str:
        detached, message = self.ports.harvest()
        if detached:
            ud.scan_harvests = ud.get("scan_harvests", 0) + 1
            record_status(self.ports, ud.target_id, "harvested")
            self.ports.log("info", f"HarvestFruit: fruit {ud.target_id}: {message}")
            return "harvested"
        record_status(self.ports, ud.target_id, "failed", f"harvest action: {message}")
        self.ports.log("warn", f"HarvestFruit: fruit {ud.target_id}: {message}")
        return "missed"


class MarkFailed(HarvestState):
    """An approach that ended without reaching the fruit: the map records why."""

    def __init__(self, ports: PlantPorts, cfg):
        super().__init__(ports, cfg, ["marked", PREEMPTED], input_keys=["target_id", "error_cause"],
                         output_keys=["error_cause"])

    def execute(self, ud) -> str:
        reason = ud.get("error_cause") or "the fruit was lost during the approach"
        record_status(self.ports, ud.target_id, "failed", reason)
        self.ports.log("warn", f"MarkFailed: fruit {ud.target_id}: {reason}")
        ud.error_cause = ""
        return "marked"


class Retreat(HarvestState):
    """Backs the camera out to the approach's start (the line it came in on)."""

    def __init__(self, ports: PlantPorts, cfg):
        super().__init__(ports, cfg, ["clear", "goal not reached", PREEMPTED], input_keys=["approach_line"],
                         output_keys=["error_cause"])

    def execute(self, ud) -> str:
        start, _ = ud.approach_line
        result = self.move(geometry.tip_for_camera(start, self.ports.hand_eye()), "Retreat")
        if result.preempted:
            return PREEMPTED
        if not result.reached:
            ud.error_cause = f"Retreat: {result.message or 'the approach start was not reached'}"
            return "goal not reached"
        return "clear"


STATES = {"MapPlant": MapPlant, "SelectFruit": SelectFruit, "ApproachFruit": ApproachFruit,
          "HarvestFruit": HarvestFruit, "MarkFailed": MarkFailed, "Retreat": Retreat}
"""The session's states by their labels in config/transitions_plant.yaml."""

