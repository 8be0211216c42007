"""Next-best-view planning on the occupancy grid, and a 3D-Move-To-See style baseline.

:class:`ViewPlanner` (region-of-interest next best view, in the manner of the octree viewpoint planners
for capsicum): candidate camera poses on spheres around a target point - the fruit hypothesis when there
is one, else the centre of the region of interest (ROI) where the fruit is expected - at the configured
azimuth and elevation offsets from the straight-on approach (elevation > 0: from above, looking down;
< 0: from below) and distances, each looking at the target. A candidate's expected gain is

* with a fruit hypothesis: the fraction of the fruit's surface points, facing the camera and not yet
  observed, that the camera would see (:meth:`OccupancyGrid.visibility`: blocked by any occupied cell,
  attenuated by unknown cells);
* without one: the fraction of the ROI's unknown cells it would see the same way (exploration),

minus ``motion_cost_per_m`` x the camera's travel from where it is. Until a view has seen the fruit, candidates
whose direction from the target lies within ``revisit_angle_deg`` of a camera that already looked (the
scan's waypoints, the views taken) are left out. Candidates are filtered by collision
(the camera and the approach line from it to the fruit keep ``stem_clearance_m`` from every stem) and
by the robot's reach: the view itself and the stand-off at the end of the approach from it, both checked
with the IK callable, best score first, so that only the candidates that could win are checked.
:meth:`ViewPlanner.next_view` returns the best, or None with the reason: no candidate left, every
candidate unreachable, expected gain below ``min_gain``, or ``max_views`` spent.

:class:`MoveToSee` (the 3D Move To See idea, Lehnert et al.: local gradient ascent on the fruit's visible
area, no map): around the current view it probes the four neighbouring views ``step_deg`` away in azimuth
and elevation (one camera, so one move per probe where 3DMTS reads a camera array at once), moves to the
best if it improves the measured fruit area by ``min_improvement_px``, and stops at a local maximum, when a
fully hidden fruit gives no gradient at all, or when its views are spent.
"""
from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from eyeinhand.harvest import geometry
from eyeinhand.viewplan.grid import UNKNOWN, OccupancyGrid


@dataclass(frozen=True)
class Candidate:
    """One candidate view: offsets from the straight-on approach (deg), distance to the target (m),
    base_T_camera, expected gain (0..1) and score (gain - motion cost)."""

    azimuth_deg: float
    elevation_deg: float
    distance_m: float
    camera: np.ndarray
    gain: float = 0.0
    score: float = 0.0


@dataclass(frozen=True)
class PlanSettings:
    azimuths_deg: tuple = (-75, -60, -45, -30, -15, 0, 15, 30, 45, 60, 75)
    elevations_deg: tuple = (-45, -30, -15, 0, 15, 30, 45, 60)
    distances_m: tuple = (0.30,)
    unknown_decay_m: float = 0.15
    motion_cost_per_m: float = 0.2
    min_gain: float = 0.05
    max_views: int = 6
    stem_clearance_m: float = 0.05
    standoff_m: float = 0.08        # camera to fruit centre at the end of the approach
    revisit_spacing_m: float = 0.05  # candidates this near a visited camera are skipped
    revisit_angle_deg: float = 20.0  # before a sighting: candidates this near in direction to a camera that looked
    surface_points: int = 200
    roi_radius_m: float = 0.12
    roi_targets: int = 200
    move_s_per_m: float = 7.3       # estimated view time per metre of camera travel, s/m
    move_s_per_rad: float = 6.1     # ... and per radian of camera turn, s/rad
    view_overhead_s: float = 1.3    # ... plus what every view takes (planning, looking, the map update), s


def sphere_points(n: int) -> np.ndarray:
    """``n`` near-uniform unit vectors (Fibonacci sphere)."""
    k = np.arange(n) + 0.5
    z = 1.0 - 2.0 * k / n
    r = np.sqrt(1.0 - z * z)
    phi = math.pi * (3.0 - math.sqrt(5.0)) * k
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)


def view_direction(straight_on: np.ndarray, azimuth_deg: float, elevation_deg: float) -> np.ndarray:
    """Unit vector from the target to a camera ``azimuth_deg`` (about z) and ``elevation_deg`` off
    ``straight_on`` (horizontal unit vector from the target towards the robot)."""
    a = math.atan2(straight_on[1], straight_on[0]) + math.radians(azimuth_deg)
    e = math.radians(elevation_deg)
    return np.array([math.cos(a) * math.cos(e), math.sin(a) * math.cos(e), math.sin(e)])


def search_region(stem_xy, home_camera_position, roi_front_m: float) -> tuple[np.ndarray, np.ndarray]:
    """(ROI centre, straight-on unit vector from it towards the home camera), base: the centre lies
    ``roi_front_m`` in front of the stem at ``stem_xy`` (towards the home camera), at the camera's height."""
    home = np.asarray(home_camera_position, float).reshape(3)
    stem = np.array([float(stem_xy[0]), float(stem_xy[1]), home[2]])
    towards = home - stem
    towards[2] = 0.0
    towards /= np.linalg.norm(towards)
    return stem + roi_front_m * towards, towards


def stem_segments(stem_xy, radius_m: float) -> list[tuple]:
    """The plant's stem as a vertical (bottom, top, radius) segment through ``stem_xy``."""
    x, y = float(stem_xy[0]), float(stem_xy[1])
    return [((x, y, -2.0), (x, y, 3.0), float(radius_m))]


def plan_settings(views_cfg: dict, standoff_m: float) -> PlanSettings:
    """The planner's settings from config/views.yaml (checked); ``standoff_m``: camera to fruit centre at the
    end of the approach."""
    vc = views_cfg
    return PlanSettings(
        azimuths_deg=tuple(float(a) for a in vc["view_azimuths_deg"]),
        elevations_deg=tuple(float(e) for e in vc["view_elevations_deg"]),
        distances_m=tuple(float(d) for d in vc["view_distances_m"]),
        unknown_decay_m=vc["unknown_decay_m"], motion_cost_per_m=vc["motion_cost_per_m"], min_gain=vc["min_gain"],
        max_views=vc["max_views"], stem_clearance_m=vc["stem_clearance_m"] + vc["stem_radius_m"],
        standoff_m=standoff_m, revisit_spacing_m=vc["revisit_spacing_m"], revisit_angle_deg=vc["revisit_angle_deg"],
        surface_points=vc["surface_points"],
        roi_radius_m=vc["roi_radius_m"], roi_targets=vc["roi_targets"], move_s_per_m=vc["move_s_per_m"],
        move_s_per_rad=vc["move_s_per_rad"], view_overhead_s=vc["view_overhead_s"])


def segment_distance(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance of each point (N, 3) from the segment a-b."""
    ab = b - a
    t = np.clip((points - a) @ ab / max(float(ab @ ab), 1e-12), 0.0, 1.0)
    return np.linalg.norm(points - (a + t[:, None] * ab), axis=1)


def segments_distance(a0, a1, b0, b1, samples: int = 20) -> float:
    """Smallest distance between segments a0-a1 and b0-b1 (a sampled along its length)."""
    t = np.linspace(0.0, 1.0, samples)[:, None]
    return float(np.min(segment_distance(a0 + t * (a1 - a0), b0, b1)))


@dataclass
class ViewPlanner:
    """Plans views of one target. ``reachable(base_T_camera) -> bool`` is the robot's IK check of a camera
    pose; ``stems`` are (bottom, top, radius) segments in base; ``straight_on`` is the horizontal unit
    vector from the target towards the robot."""

    grid: OccupancyGrid
    roi_centre: np.ndarray
    straight_on: np.ndarray
    reachable: Callable[[np.ndarray], bool]
    stems: Sequence[tuple] = ()
    settings: PlanSettings = field(default_factory=PlanSettings)
    fruit: tuple | None = None      # (centre (3,), radius m) of the fruit hypothesis
    visited: list = field(default_factory=list)  # camera positions of the views taken
    looked: list = field(default_factory=list)   # camera positions that looked before the search (the scan's)
    sighted: bool = False                        # a view has seen the fruit well enough (not just a glimpse)
    observed: np.ndarray | None = None           # per fruit surface point: observed from a view already
    ik_checks: int = 0

    def set_fruit(self, centre, radius_m: float) -> None:
        """A (new) fruit hypothesis: its surface points start unobserved."""
        self.fruit = (np.asarray(centre, float).reshape(3), float(radius_m))
        self.observed = np.zeros(self.settings.surface_points, bool)

    def target(self) -> np.ndarray:
        return self.fruit[0] if self.fruit is not None else np.asarray(self.roi_centre, float)

    def surface(self) -> tuple[np.ndarray, np.ndarray]:
        """(points, outward normals) on the fruit hypothesis."""
        normals = sphere_points(self.settings.surface_points)
        return self.fruit[0] + self.fruit[1] * normals, normals

    def roi_unknown(self, states: np.ndarray) -> np.ndarray:
        """Centres of the unknown cells within the ROI sphere, at most ``roi_targets`` (evenly subsampled)."""
        g, s = self.grid, self.settings
        centre = np.asarray(self.roi_centre, float)
        lo, _ = g.cell_of((centre - s.roi_radius_m)[None])
        hi, _ = g.cell_of((centre + s.roi_radius_m)[None])
        lo, hi = np.clip(lo[0], 0, g.n - 1), np.clip(hi[0], 0, g.n - 1)
        sub = states[lo[0]:hi[0] + 1, lo[1]:hi[1] + 1, lo[2]:hi[2] + 1]
        idx = np.argwhere(sub == UNKNOWN) + lo
        points = g.centres(idx)
        points = points[np.linalg.norm(points - centre, axis=1) <= s.roi_radius_m]
        if len(points) > s.roi_targets:
            points = points[np.linspace(0, len(points) - 1, s.roi_targets).astype(int)]
        return points

    def candidates(self) -> list[Candidate]:
        """Every candidate view around the target that keeps clear of the stems (unscored). Until a view has seen
        the fruit (``sighted``; a glimpse that only placed the hypothesis does not count), candidates whose
        direction from the target lies within ``revisit_angle_deg`` of a camera that looked already (the scan's,
        the views taken) are skipped too: a leaf close in front of the fruit hides it from them as it did from
        that camera, whatever the map (semi-dense: a textureless leaf has no depth) says."""
        s, target = self.settings, self.target()
        near = math.cos(math.radians(s.revisit_angle_deg))
        looked = [v - target for v in [*self.looked, *self.visited]] if not self.sighted else []
        looked = [v / np.linalg.norm(v) for v in looked if np.linalg.norm(v) > 1e-9]
        out = []
        for daz in s.azimuths_deg:
            for el in s.elevations_deg:
                direction = view_direction(self.straight_on, daz, el)
                if any(float(direction @ v) > near for v in looked):
                    continue
                for dist in s.distances_m:
                    position = target + dist * direction
                    if any(np.linalg.norm(position - v) < s.revisit_spacing_m for v in self.visited):
                        continue
                    if self._collides(position, target + s.standoff_m * direction):
                        continue
                    out.append(Candidate(daz, el, dist, geometry.camera_looking_at(position, target)))
        return out

    def _collides(self, view: np.ndarray, end: np.ndarray) -> bool:
        for bottom, top, radius in self.stems:
            bottom, top = np.asarray(bottom, float), np.asarray(top, float)
            if segments_distance(view, end, bottom, top) < radius + self.settings.stem_clearance_m:
                return True
        return False

    def gains(self, cameras: Sequence[np.ndarray]) -> np.ndarray:
        """Expected gain (0..1) of each camera pose (its position matters: it looks at the target)."""
        states = self.grid.states()
        s = self.settings
        out = np.zeros(len(cameras))
        if self.fruit is not None:
            points, normals = self.surface()
            lifted = points + normals * 1.5 * self.grid.resolution  # just outside the fruit's own cells
            for i, cam in enumerate(cameras):
                facing = ((cam[:3, 3] - points) * normals).sum(axis=1) > 0.0
                wanted = facing & ~self.observed
                if wanted.any():
                    vis = self.grid.visibility(cam[:3, 3], lifted[wanted], s.unknown_decay_m, states)
                    out[i] = float(vis.sum()) / len(points)
            return out
        targets = self.roi_unknown(states)
        if not len(targets):
            return out
        for i, cam in enumerate(cameras):
            out[i] = float(self.grid.visibility(cam[:3, 3], targets, s.unknown_decay_m, states).sum()) / len(targets)
        return out

    def scored(self, current_camera: np.ndarray | None) -> list[Candidate]:
        """The candidates with their gain and score, best first."""
        cands = self.candidates()
        gains = self.gains([c.camera for c in cands])
        here = None if current_camera is None else np.asarray(current_camera, float)[:3, 3]
        out = []
        for c, g in zip(cands, gains):
            travel = 0.0 if here is None else float(np.linalg.norm(c.camera[:3, 3] - here))
            out.append(Candidate(c.azimuth_deg, c.elevation_deg, c.distance_m, c.camera, float(g),
                                 float(g) - self.settings.motion_cost_per_m * travel))
        return sorted(out, key=lambda c: -c.score)

    def approach_end(self, candidate: Candidate) -> np.ndarray:
        """The camera at the stand-off on the line from the candidate to the target, looking at it."""
        target = self.target()
        direction = candidate.camera[:3, 3] - target
        direction /= np.linalg.norm(direction)
        return geometry.camera_looking_at(target + self.settings.standoff_m * direction, target)

    def reaches(self, candidate: Candidate) -> bool:
        """The robot's reach test of a view: the IK reaches the view and the stand-off at the end of the
        approach from it."""
        self.ik_checks += 1
        return bool(self.reachable(candidate.camera) and self.reachable(self.approach_end(candidate)))

    @staticmethod
    def motion(candidate: Candidate, current_camera: np.ndarray | None) -> tuple[float, float]:
        """(camera travel m, camera turn rad) from ``current_camera`` to ``candidate`` ((0, 0) when unknown)."""
        if current_camera is None:
            return 0.0, 0.0
        current = np.asarray(current_camera, float)
        travel = float(np.linalg.norm(candidate.camera[:3, 3] - current[:3, 3]))
        cos_turn = (np.trace(current[:3, :3].T @ candidate.camera[:3, :3]) - 1.0) / 2.0
        return travel, math.acos(min(1.0, max(-1.0, float(cos_turn))))

    def view_time_s(self, candidate: Candidate, current_camera: np.ndarray | None) -> float:
        """Estimated sim time of taking ``candidate`` from ``current_camera`` (None: unknown, no move counted):
        the move, from the camera's travel and turn, plus settling, looking and the map update."""
        s = self.settings
        travel, turn = self.motion(candidate, current_camera)
        return s.view_overhead_s + s.move_s_per_m * travel + s.move_s_per_rad * turn

    def next_view(self, current_camera: np.ndarray | None, time_left_s: float | None = None,
                  budget: str = "time budget") -> tuple[Candidate | None, str]:
        """(best reachable candidate, "") or (None, why there is none); with ``time_left_s`` only candidates
        whose estimated :meth:`view_time_s` fits in it (``budget`` names that limit in the reason)."""
        s = self.settings
        if len(self.visited) >= s.max_views:
            return None, f"view budget of {s.max_views} views spent"
        ranked = self.scored(current_camera)
        if not ranked:
            return None, "no candidate view (every one collides with a stem or was visited)"
        best_gain = max(c.gain for c in ranked)
        if best_gain < s.min_gain:
            return None, f"expected gain {best_gain:.3f} of the best view is below {s.min_gain}"
        worth = list(itertools.takewhile(lambda c: c.gain >= s.min_gain, ranked))  # best score first
        if time_left_s is not None:
            worth = [c for c in worth if self.view_time_s(c, current_camera) <= time_left_s]
            if not worth:
                left = max(time_left_s, 0.0)
                return None, f"no view with enough gain fits in the {left:.1f} s left of the {budget}"
        for c in worth:
            if self.reaches(c):
                return c, ""
        return None, f"IK failed for every one of the {len(worth)} candidate views with enough gain" + (
            " that fit in the time left" if time_left_s is not None else "")

    def mark_visited(self, camera: np.ndarray) -> None:
        """A view was taken from ``camera``: it is not proposed again; the fruit points it saw are observed."""
        self.visited.append(np.asarray(camera, float)[:3, 3].copy())
        self.observe(camera)

    def observe(self, camera: np.ndarray) -> None:
        """The fruit surface points ``camera`` sees in the map now count as observed."""
        if self.fruit is not None:
            points, normals = self.surface()
            facing = ((camera[:3, 3] - points) * normals).sum(axis=1) > 0.0
            vis = self.grid.visibility(camera[:3, 3], points + normals * 1.5 * self.grid.resolution,
                                       self.settings.unknown_decay_m)
            self.observed |= facing & (vis > 0.5)


class MoveToSee:
    """Finite-difference gradient ascent of the measured fruit area over (azimuth, elevation) offsets."""

    def __init__(self, step_deg: float, min_improvement_px: float, max_views: int,
                 elevation_limits_deg=(-60.0, 60.0), azimuth_limits_deg=(-85.0, 85.0)):
        self.step = float(step_deg)
        self.min_improvement = float(min_improvement_px)
        self.max_views = int(max_views)
        self.el_limits, self.az_limits = elevation_limits_deg, azimuth_limits_deg
        self.measured: dict[tuple[float, float], float] = {}
        self.centre = (0.0, 0.0)
        self.views = 0

    def record(self, offset, area_px: float) -> None:
        """The fruit area measured at view ``offset`` (azimuth, elevation deg); -inf = not reachable."""
        self.measured[(float(offset[0]), float(offset[1]))] = float(area_px)

    def next_probe(self) -> tuple[tuple[float, float] | None, str]:
        """(the next view to measure, "") or (None, why the ascent stops); moves the centre uphill first."""
        while True:
            if self.views >= self.max_views:
                return None, f"view budget of {self.max_views} views spent"
            az, el = self.centre
            here = self.measured.get(self.centre, 0.0)
            neighbours = [(az + self.step, el), (az - self.step, el), (az, el + self.step), (az, el - self.step)]
            neighbours = [n for n in neighbours if self.az_limits[0] <= n[0] <= self.az_limits[1]
                          and self.el_limits[0] <= n[1] <= self.el_limits[1]]
            for n in neighbours:
                if n not in self.measured:
                    self.views += 1
                    return n, ""
            best = max(neighbours, key=lambda n: self.measured[n], default=None)
            if best is None or self.measured[best] < here + self.min_improvement:
                if here <= 0.0 and all(self.measured[n] <= 0.0 for n in neighbours):
                    return None, "no gradient: the fruit is not visible from any neighbouring view"
                return None, f"local maximum of the fruit area ({here:.0f} px)"
            self.centre = best

    def best(self) -> tuple[tuple[float, float], float]:
        """(offset, area) of the largest area measured (the start view (0, 0) when nothing was)."""
        if not self.measured:
            return (0.0, 0.0), 0.0
        offset = max(self.measured, key=self.measured.get)
        return offset, self.measured[offset]
