"""Fruit hypotheses in ``base`` fused from the fruit detections of many camera views, and stems as obstacles.

A detection is a region of one image (centre, area, box, ripeness class), optionally with a metric
depth (kinematic SLAM's). Its centre defines a ray from the camera. A hypothesis keeps every ray
associated with it in this session and re-estimates its position from all of them:

* rays of several views that spread by at least ``min_ray_spread_deg``: weighted least-squares
  triangulation (:func:`eyeinhand.harvest.geometry.triangulate`); the weight of a ray is the inverse
  variance of the point's distance from it, (angular noise x range)^-2, so the covariance is the
  inverse of the normal equations' matrix: it follows from the ray geometry and the pixel noise;
* metric depths add their along-ray information to that (or fix the along-ray position alone);
* otherwise (one view, no depth, no stored map) a size-based depth: the region's equivalent radius
  is taken to be a fruit of ``nominal_radius_m``, with a large along-ray variance.

A map loaded for another visit gives each stored fruit a prior: its stored position with its
covariance widened by ``revisit_sigma_m``.

Partial views: a region whose box touches one image border (within ``border_margin_px``) is the
visible part of a round fruit cut by a chord; when it shows ``cut_min_visible`` of the diameter or more,
its circle (centre and radius) is completed from the box and used as a bearing with
``cut_centre_sigma_fraction`` x that radius more centre noise, never for the fruit's size. A thinner
slice, and a region cut by two borders or more (a corner, a fruit filling the image at the
stand-off) only keeps the hypothesis it fits seen: no ray, no size, never a new hypothesis. A region
smaller than its fruit's projection (partly hidden by a leaf or a fruit in front) gets the missing
angular radius, x ``hidden_sigma_fraction``, as more centre noise in the estimate.

Association: a detection joins the hypothesis its ray passes closest to in the Mahalanobis sense
(hypothesis covariance plus the ray's lateral noise at that range), within ``association_gate``;
one detection per hypothesis per frame (an optimal assignment); an unassigned detection whose ray
passes within ``overlap_merge_fraction`` x the radius of a located fruit assigned in the same frame is
another part of it (a fruit split by a leaf); else it starts a new hypothesis. Two hypotheses within
``merge_gate`` of each other that were never seen in one frame are merged, and so are two located
ones (position std within ``confirm_max_sigma_m``) nearer than ``overlap_merge_fraction`` x the sum of
their radii (fruits do not interpenetrate); the merged-away id resolves to the one that absorbed it. A
hypothesis that should have been seen (in front of the camera, within range, inside the image, not
behind a nearer known fruit or inside a detected region) and was not, ``drop_after_misses`` views in
a row, is dropped, unless harvested. Harvested fruit are kept as records and are associated with
nothing; a located hypothesis (std within the harvested radius) whose centre lies inside a harvested
fruit goes with that record: the spot is empty, what was seen there is the fruit before it came off.

Confirmation (:meth:`WorldModel.confirms`, each record's ``confirmed``): a hypothesis is a fruit when seen
in ``confirm_min_seen`` frames, with a radius in ``confirm_radius_range_m``, located to
``confirm_max_sigma_m`` and within ``plant_radius_m`` of the stem at ``plant_position_m``; the rest are
specks, single views or red beyond the plant. A plant session plans with confirmed fruits only.

Stems: a stem detection (the two ends of its axis in the image and its width) defines the plane
through the camera and that image line. It joins the mapped stem whose axis lies in that plane
(within ``stem_gate_m`` and ``stem_angle_gate_deg``; both ends of the image line within
``stem_extent_margin_m`` of its ends) and runs along the image line
(within ``stem_angle_gate_deg``); a stem not mapped yet is placed
from a track: detections of consecutive views whose planes and middle rays turn by at most
``stem_angle_gate_deg`` from the track's latest one (the camera moves a little between views). Once
a track has three detections, one plane at least ``min_ray_spread_deg`` from the first, the stem is placed where
they meet (the axis direction is the one most perpendicular to every plane's normal, its point the
least-squares one), provided that every plane passes within ``stem_gate_m`` of it, every view's
stretch lies in front of its camera within ``visibility_max_range_m``, and the views saw overlapping
stretches. Its ends
span every view's stretch, its radius is the median of the widths at their ranges. Stems are
obstacles: never dropped, never merged with fruit.

Bad input (NaN, impossible sizes, a pose that is not rigid) raises InputError and leaves the model
unchanged.
"""
from __future__ import annotations

import functools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.optimize import linear_sum_assignment

from eyeinhand import config, geometry
from eyeinhand.camera.model import PinholeCamera
from eyeinhand.config import Param
from eyeinhand.errors import ConfigError, InputError
from eyeinhand.harvest.geometry import ray_normal_equations, triangulate

SPEC = (
    Param("centre_sigma_px", float, "noise of a region's centre, px", 0.01, 100.0),
    Param("centre_sigma_fraction", float, "more centre noise per px of the region's equivalent radius", 0.0, 1.0),
    Param("depth_sigma_m", float, "noise of a metric depth, m", 1e-4, 1.0),
    Param("depth_sigma_fraction", float, "more depth noise per m of depth", 0.0, 1.0),
    Param("nominal_radius_m", float, "fruit radius of the size-based depth, m", 0.005, 0.3),
    Param("size_depth_sigma_fraction", float, "size-based depth std as a fraction of the depth", 0.01, 10.0),
    Param("min_ray_spread_deg", float, "least ray spread that triangulates, deg", 0.1, 45.0),
    Param("association_gate", float, "Mahalanobis gate of a ray to a hypothesis, sigma", 0.1, 50.0),
    Param("merge_gate", float, "Mahalanobis gate of two hypotheses that merge, sigma", 0.0, 50.0),
    Param("drop_after_misses", int, "missed views in a row before a hypothesis is dropped", 1, 100000),
    Param("visibility_margin_px", float, "a hypothesis should be seen this far inside the image, px", 0.0, 10000.0),
    Param("visibility_max_range_m", float, "a hypothesis should be seen up to this range, m", 0.01, 100.0),
    Param("revisit_sigma_m", float, "position std added to a stored fruit on another visit, m", 0.0, 10.0),
    Param("stem_gate_m", float, "a stem's image line joins a mapped stem this close to its plane, m", 0.001, 1.0),
    Param("stem_angle_gate_deg", float, "... and within this angle of it, deg", 0.1, 90.0),
    Param("stem_extent_margin_m", float, "... and within this far beyond its ends along it, m", 0.0, 10.0),
    Param("border_margin_px", float, "a region whose box comes this close to the image border is cut by it, px",
          0.0, 1000.0),
    Param("cut_min_visible", float, "a cut region is completed when it shows this fraction of its diameter",
          0.0, 1.0),
    Param("cut_centre_sigma_fraction", float, "more centre noise of a completed cut region per px of its radius",
          0.0, 10.0),
    Param("hidden_sigma_fraction", float, "more centre noise of a region smaller than its fruit, per missing radius",
          0.0, 10.0),
    Param("overlap_merge_fraction", float, "two located hypotheses nearer than this x the sum of their radii merge",
          0.0, 1.0),
    Param("confirm_min_seen", int, "a confirmed fruit was seen in at least this many frames", 1, 100000),
    Param("confirm_radius_range_m", list, "a confirmed fruit has a radius in [min, max], m"),
    Param("confirm_max_sigma_m", float, "a confirmed fruit is located to this position std (largest axis), m",
          1e-4, 10.0),
    Param("plant_position_m", list, "[x, y] of the plant's stem in base, m"),
    Param("plant_radius_m", float, "a confirmed fruit lies within this horizontal distance of the stem, m",
          0.01, 100.0),
)

#: every status of a fruit; ``failed`` carries a reason
STATUSES = ("seen", "attempted", "harvested", "failed", "unreachable")
# how far along a fruit is; a merge keeps the further one
_PROGRESS = {"seen": 0, "attempted": 1, "unreachable": 2, "failed": 3, "harvested": 4}


@functools.lru_cache(maxsize=1)
def _defaults() -> dict:
    values = config.defaults("world_model")
    return {p.name: values.get(p.name) for p in SPEC}


def load_settings(values: Mapping | None = None) -> dict:
    """The checked fusion settings: config/world_model.yaml's (the keys of SPEC) with ``values`` over them."""
    merged = dict(_defaults())
    merged.update(values or {})
    checked = config.check(SPEC, merged, where="world_model fusion")
    for name, ordered in (("confirm_radius_range_m", True), ("plant_position_m", False)):
        value = checked[name]
        if len(value) != 2 or not all(isinstance(v, (int, float)) and math.isfinite(v) for v in value) \
                or (ordered and not 0.0 <= value[0] <= value[1]):
            raise ConfigError(f"world_model fusion: {name} must be two finite numbers"
                             f"{' [min, max], 0 <= min <= max' if ordered else ''}, got {value!r}")
    return checked


@dataclass(frozen=True)
class Detection:
    """One fruit region of one image: centre (u, v) px, area px, box (x, y, width, height) px, ripeness class.

    ``depth_m``: optional metric depth of the fruit's visible surface on the centre ray, as the z
    coordinate in the camera's optical frame (slam_bridge's fruit_depth), m.
    """

    centre_px: tuple[float, float]
    area_px: float
    bbox: tuple[float, float, float, float]
    ripeness: str
    depth_m: float | None = None


@dataclass(frozen=True)
class StemDetection:
    """One stem or peduncle in one image: the ends of its axis (u, v) px and its mean width px."""

    start_px: tuple[float, float]
    end_px: tuple[float, float]
    width_px: float


@dataclass(frozen=True)
class View:
    """Where the camera was: base_T_camera (optical frame, 4x4) and its intrinsics at the image's stamp."""

    stamp_s: float
    base_T_camera: np.ndarray
    camera: PinholeCamera


@dataclass(frozen=True)
class SeenFrom:
    """A view a fruit was seen from: the image's stamp and the camera's position in base, m."""

    stamp_s: float
    camera_position: tuple[float, float, float]


@dataclass(frozen=True)
class FruitHypothesis:
    """One fruit of the map. Position (m) and covariance (m^2) in base; status one of STATUSES."""

    id: int
    position: np.ndarray
    covariance: np.ndarray
    radius_m: float
    ripeness: str
    times_seen: int
    views: tuple[SeenFrom, ...]
    status: str = "seen"
    reason: str = ""
    last_update_s: float = 0.0
    confirmed: bool = False   # the evidence of the map makes it a fruit (WorldModel.fruits sets it)

    @property
    def sigma_m(self) -> float:
        """Standard deviation along the covariance's largest axis, m."""
        return float(math.sqrt(max(np.linalg.eigvalsh(self.covariance)[-1], 0.0)))


@dataclass(frozen=True)
class Stem:
    """A stem or peduncle as a hard obstacle: the segment start-end in base (m) with a radius (m)."""

    id: int
    start: np.ndarray
    end: np.ndarray
    radius_m: float


@dataclass(frozen=True)
class Update:
    """What one frame did: the fruit id of each detection (in order), and the ids created, merged, dropped."""

    assigned: tuple[int, ...]
    created: tuple[int, ...]
    merged: tuple[tuple[int, int], ...]   # (kept, absorbed)
    dropped: tuple[int, ...]
    stems: tuple[int, ...] = ()           # the mapped stem of each stem detection (0: not mapped yet)


@dataclass(frozen=True)
class _Ray:
    """One detection as the estimator uses it (base frame)."""

    frame: int
    origin: np.ndarray
    direction: np.ndarray
    sigma_rad: float          # angular standard deviation of the centre ray
    tan_radius: float         # the region's equivalent radius over the focal length
    centre_t_m: float | None  # from a metric depth: distance of the fruit centre along the ray, m
    centre_sigma_m: float     # its standard deviation, m
    cut: bool = False         # cut by two image borders or more: it only keeps its fruit seen
    completed: bool = False   # cut by one border: centre and radius completed from its box (not sized by it)


@dataclass
class _Track:
    record: FruitHypothesis
    rays: list[_Ray] = field(default_factory=list)
    frames: set[int] = field(default_factory=set)
    prior: tuple[np.ndarray, np.ndarray] | None = None   # (position, covariance) of a stored map
    misses: int = 0


@dataclass(frozen=True)
class _StemRay:
    """One stem detection as the estimator uses it: the plane through the camera and the image line (base)."""

    origin: np.ndarray
    normal: np.ndarray        # unit normal of the plane
    ends: np.ndarray          # (2, 3) unit directions of the rays through the two ends
    half_width_rad: float     # half the stem's width as an angle


@dataclass
class _StemTrack:
    rays: list[_StemRay] = field(default_factory=list)
    stem: Stem | None = None  # None until rays of enough spread place it


def check_stem_detection(stem: StemDetection, camera: PinholeCamera) -> None:
    """InputError naming what is wrong with a stem detection in an image of ``camera``."""
    values = (*stem.start_px, *stem.end_px, stem.width_px)
    if len(stem.start_px) != 2 or len(stem.end_px) != 2 or not all(math.isfinite(v) for v in values):
        raise InputError(f"stem detection must have finite ends (u, v) and a width, got {stem}")
    for u, v in (stem.start_px, stem.end_px):
        if not (-1.0 <= u <= camera.width + 1.0 and -1.0 <= v <= camera.height + 1.0):
            raise InputError(f"stem end ({u:g}, {v:g}) px lies outside the {camera.width}x{camera.height} image")
    if not 0.0 < stem.width_px <= max(camera.width, camera.height):
        raise InputError(f"stem width {stem.width_px:g} px must be > 0 and fit the image")
    if math.hypot(stem.end_px[0] - stem.start_px[0], stem.end_px[1] - stem.start_px[1]) < 1.0:
        raise InputError(f"stem ends {stem.start_px} and {stem.end_px} px coincide")


def _middle(ray: _StemRay) -> np.ndarray:
    """Unit direction of the ray through the middle of a stem detection's image line."""
    middle = ray.ends[0] + ray.ends[1]
    return middle / np.linalg.norm(middle)


def _closest_on_line(point: np.ndarray, direction: np.ndarray, origin: np.ndarray, ray: np.ndarray) -> float:
    """Parameter t of the point of the line point + t direction closest to the ray origin + s ray."""
    w = point - origin
    b, d, e = float(direction @ ray), float(direction @ w), float(ray @ w)
    denominator = 1.0 - b * b
    if denominator < 1e-12:
        return -d
    return (b * e - d) / denominator


def check_detection(detection: Detection, camera: PinholeCamera) -> None:
    """InputError naming what is wrong with ``detection`` in an image of ``camera``."""
    values = (*detection.centre_px, detection.area_px, *detection.bbox)
    if len(detection.centre_px) != 2 or len(detection.bbox) != 4 or not all(math.isfinite(v) for v in values):
        raise InputError(f"detection must have a finite centre (u, v), area and box (x, y, w, h), got {detection}")
    u, v = detection.centre_px
    x, y, w, h = detection.bbox
    width, height = camera.width, camera.height
    if not (0.0 <= u <= width and 0.0 <= v <= height):
        raise InputError(f"detection centre ({u:g}, {v:g}) px lies outside the {width}x{height} image")
    if w <= 0 or h <= 0 or x < 0 or y < 0 or x + w > width or y + h > height:
        raise InputError(f"detection box {detection.bbox} px is empty or leaves the {width}x{height} image")
    if not 0.0 < detection.area_px <= w * h:
        raise InputError(f"detection area {detection.area_px:g} px must be > 0 and fit its {w:g}x{h:g} px box")
    if not (x <= u <= x + w and y <= v <= y + h):
        raise InputError(f"detection centre ({u:g}, {v:g}) px lies outside its box {detection.bbox}")
    if not isinstance(detection.ripeness, str) or not detection.ripeness:
        raise InputError("detection has no ripeness class")
    if detection.depth_m is not None and not (math.isfinite(detection.depth_m) and detection.depth_m > 0.0):
        raise InputError(f"detection depth {detection.depth_m} m must be finite and > 0")


def check_view(view: View) -> np.ndarray:
    """The view's base_T_camera checked (InputError unless a rigid transform with a finite stamp)."""
    if not isinstance(view.camera, PinholeCamera):
        raise InputError("view has no camera intrinsics")
    if not math.isfinite(view.stamp_s):
        raise InputError(f"view stamp {view.stamp_s} is not finite")
    return geometry.check_rigid(view.base_T_camera, "base_T_camera")


def _lateral_basis(direction: np.ndarray) -> np.ndarray:
    """Two unit vectors (3, 2) perpendicular to ``direction`` and to each other."""
    helper = np.array([1.0, 0.0, 0.0]) if abs(direction[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    a = np.cross(direction, helper)
    a /= np.linalg.norm(a)
    return np.stack([a, np.cross(direction, a)], axis=1)


class WorldModel:
    """The fruit hypotheses and stems of one plant (the fusion is described in the module docstring)."""

    def __init__(self, settings: Mapping | None = None):
        self.settings = load_settings(settings)
        self._tracks: dict[int, _Track] = {}
        self._stems: dict[int, Stem] = {}
        self._stem_tracks: list[_StemTrack] = []
        self._next_id = 1
        self._frame = 0
        self._aliases: dict[int, int] = {}   # id of a merged-away hypothesis -> the id that absorbed it

    # --- reading ---------------------------------------------------------------------------------
    def fruits(self, statuses: Sequence[str] | None = None) -> list[FruitHypothesis]:
        """The hypotheses (by id), only those whose status is in ``statuses`` when given."""
        if statuses is not None:
            unknown = sorted(set(statuses) - set(STATUSES))
            if unknown:
                raise InputError(f"unknown status {', '.join(unknown)}; choose from {', '.join(STATUSES)}")
        return [self._public(t.record) for i, t in sorted(self._tracks.items())
                if statuses is None or t.record.status in statuses]

    def fruit(self, fruit_id: int) -> FruitHypothesis:
        """The fruit ``fruit_id``, or the one that absorbed it in a merge."""
        return self._public(self._tracks[self._resolve(fruit_id)].record)

    def _resolve(self, fruit_id: int) -> int:
        while fruit_id in self._aliases:
            fruit_id = self._aliases[fruit_id]
        if fruit_id not in self._tracks:
            raise InputError(f"no fruit {fruit_id} in the map (known: {sorted(self._tracks) or 'none'})")
        return fruit_id

    def confirms(self, record: FruitHypothesis) -> bool:
        """Whether the map's evidence makes ``record`` a fruit: seen in ``confirm_min_seen`` frames, of a
        fruit's radius (``confirm_radius_range_m``), located to ``confirm_max_sigma_m`` and on this plant
        (within ``plant_radius_m`` of ``plant_position_m``). The rest are hypotheses of specks, of a few
        views or of red beyond the plant."""
        s = self.settings
        low, high = s["confirm_radius_range_m"]
        stem = np.asarray(s["plant_position_m"], float)
        return (record.times_seen >= s["confirm_min_seen"] and low <= record.radius_m <= high
                and record.sigma_m <= s["confirm_max_sigma_m"]
                and float(np.linalg.norm(np.asarray(record.position)[:2] - stem)) <= s["plant_radius_m"])

    def _public(self, record: FruitHypothesis) -> FruitHypothesis:
        return replace(record, confirmed=self.confirms(record))

    def stems(self) -> list[Stem]:
        return [s for _, s in sorted(self._stems.items())]

    # --- writing ---------------------------------------------------------------------------------
    def restore(self, fruits: Sequence[FruitHypothesis], stems: Sequence[Stem]) -> None:
        """Start from a stored map (another visit): each fruit becomes a prior widened by ``revisit_sigma_m``."""
        widen = self.settings["revisit_sigma_m"] ** 2 * np.eye(3)
        for f in fruits:
            covariance = np.asarray(f.covariance, float) + widen
            if f.status not in STATUSES or not np.isfinite(f.position).all() or not np.isfinite(covariance).all() \
                    or not np.allclose(covariance, covariance.T) or np.linalg.eigvalsh(covariance)[0] <= 0.0:
                raise InputError(f"stored fruit {f.id}: needs a finite position, a positive definite covariance "
                                 f"and a status of {', '.join(STATUSES)} (got {f.status!r})")
        self._tracks = {f.id: _Track(f, prior=(np.asarray(f.position, float), np.asarray(f.covariance) + widen))
                        for f in fruits}
        for track in self._tracks.values():
            track.record = replace(track.record, covariance=track.prior[1])
        self._stems = {s.id: s for s in stems}
        self._stem_tracks = [_StemTrack(stem=s) for s in stems]
        self._aliases = {}
        self._next_id = max([0, *self._tracks, *self._stems]) + 1

    def set_status(self, fruit_id: int, status: str, reason: str = "", stamp_s: float | None = None) -> FruitHypothesis:
        """Set a fruit's status (``failed`` needs a reason); returns the updated record."""
        fruit_id = self._resolve(fruit_id)
        record = self._tracks[fruit_id].record
        if status not in STATUSES:
            raise InputError(f"unknown status {status!r}; choose from {', '.join(STATUSES)}")
        if status == "failed" and not reason.strip():
            raise InputError("status failed needs a reason")
        if stamp_s is not None and not math.isfinite(stamp_s):
            raise InputError(f"status stamp {stamp_s} is not finite")
        record = replace(record, status=status, reason=reason.strip() if status == "failed" else "",
                         last_update_s=record.last_update_s if stamp_s is None else stamp_s)
        self._tracks[fruit_id].record = record
        if status == "harvested":
            self._merge()  # what the close views added at its spot goes with it
        return self._public(record)

    def add_stem(self, start, end, radius_m: float) -> Stem:
        """Add a stem segment (base, m) with its radius (m) as an obstacle."""
        start = geometry.check_position(start, "stem start")
        end = geometry.check_position(end, "stem end")
        if not (math.isfinite(radius_m) and radius_m > 0.0):
            raise InputError(f"stem radius {radius_m} m must be finite and > 0")
        if np.linalg.norm(end - start) <= 0.0:
            raise InputError("stem start and end coincide")
        stem = Stem(self._next_id, start, end, float(radius_m))
        self._stems[stem.id] = stem
        self._stem_tracks.append(_StemTrack(stem=stem))
        self._next_id += 1
        return stem

    def update(self, view: View, detections: Sequence[Detection], stems: Sequence[StemDetection] = ()) -> Update:
        """Fuse one frame's fruit and stem detections (possibly none); InputError on bad input, the model unchanged."""
        base_T_camera = check_view(view)
        for detection in detections:
            check_detection(detection, view.camera)
        for stem in stems:
            check_stem_detection(stem, view.camera)
        self._frame += 1
        rays = [self._ray(base_T_camera, view.camera, d) for d in detections]
        live = [i for i, t in sorted(self._tracks.items()) if t.record.status != "harvested"]
        pairs = self._associate(rays, live)
        seen_from = SeenFrom(float(view.stamp_s), tuple(float(v) for v in base_T_camera[:3, 3]))
        assigned, created = [], []
        for index, (ray, detection) in enumerate(zip(rays, detections)):
            fruit_id = pairs.get(index)
            if fruit_id is None:
                part = self._part_of(ray, {pairs[i] for i in pairs})
                if part is not None:  # a second region of a fruit seen in this frame (split by a leaf, a highlight)
                    assigned.append(part)
                    continue
            if fruit_id is None and ray.cut:
                assigned.append(0)  # a part of a fruit at the border: no position, no size to start one from
                continue
            if fruit_id is None:
                fruit_id = self._next_id
                self._next_id += 1
                created.append(fruit_id)
                self._tracks[fruit_id] = _Track(FruitHypothesis(
                    fruit_id, np.zeros(3), np.eye(3), self.settings["nominal_radius_m"], detection.ripeness, 0, ()))
            track = self._tracks[fruit_id]
            track.frames.add(self._frame)
            track.misses = 0
            track.record = replace(track.record, ripeness=detection.ripeness, times_seen=track.record.times_seen + 1,
                                   views=(*track.record.views, seen_from), last_update_s=float(view.stamp_s))
            if not ray.cut:  # a cut region only says the fruit is still there (a bearing, which it fits)
                track.rays.append(ray)
                self._estimate(track)
            assigned.append(fruit_id)
        dropped = self._count_misses(base_T_camera, view.camera, set(live) - set(assigned), detections)
        merged = self._merge()
        stem_ids = [self._fuse_stem(self._stem_ray(base_T_camera, view.camera, stem)) for stem in stems]
        return Update(tuple(assigned), tuple(created), tuple(merged), tuple(dropped), tuple(stem_ids))

    # --- stems -----------------------------------------------------------------------------------
    def _stem_ray(self, base_T_camera: np.ndarray, camera: PinholeCamera, stem: StemDetection) -> _StemRay:
        ends = []
        for u, v in (stem.start_px, stem.end_px):
            x, y = camera.to_normalized(u, v)
            ray = base_T_camera[:3, :3] @ np.array([float(x), float(y), 1.0])
            ends.append(ray / np.linalg.norm(ray))
        normal = np.cross(ends[0], ends[1])
        focal = 0.5 * (camera.fx + camera.fy)
        return _StemRay(base_T_camera[:3, 3].copy(), normal / np.linalg.norm(normal), np.array(ends),
                        0.5 * stem.width_px / focal)

    def _fits(self, stem: Stem, ray: _StemRay) -> float | None:
        """Distance (m) of a mapped stem from a detection's plane near its image line, None outside the gates."""
        s = self.settings
        axis = stem.end - stem.start
        length = float(np.linalg.norm(axis))
        direction = axis / length
        gate = math.radians(s["stem_angle_gate_deg"])
        if abs(float(ray.normal @ direction)) > math.sin(gate):
            return None
        middle = _middle(ray)
        # the stem's line in the image runs along the detection's (a stem and a peduncle may share a plane)
        seen, mapped = ray.ends[1] - ray.ends[0], direction - (direction @ middle) * middle
        if abs(float(seen @ mapped)) < math.cos(gate) * float(np.linalg.norm(seen) * np.linalg.norm(mapped)):
            return None
        margin = s["stem_extent_margin_m"]
        if not all(-margin <= _closest_on_line(stem.start, direction, ray.origin, e) <= length + margin
                   for e in ray.ends):
            return None
        t = _closest_on_line(stem.start, direction, ray.origin, middle)
        distance = abs(float(ray.normal @ (stem.start + t * direction - ray.origin)))
        return distance if distance <= s["stem_gate_m"] else None

    def _place(self, rays: Sequence[_StemRay], stem_id: int) -> Stem | None:
        """The stem segment the planes of ``rays`` meet in, None without enough spread or if a ray misses it."""
        s = self.settings
        normals = np.array([r.normal for r in rays])
        turns = np.abs(normals @ normals[0])
        if len(rays) < 2 or float(turns.min()) > math.cos(math.radians(s["min_ray_spread_deg"])):
            return None   # every plane within min_ray_spread_deg of the first: they meet anywhere along it
        direction = np.linalg.eigh(normals.T @ normals)[1][:, 0]
        origins = np.array([r.origin for r in rays])
        centre = origins.mean(axis=0)
        a = normals.T @ normals + np.outer(direction, direction)
        b = normals.T @ np.einsum("ij,ij->i", normals, origins) + direction * float(direction @ centre)
        point = np.linalg.solve(a, b)
        intervals, radii = [], []
        for r in rays:
            ends = sorted(_closest_on_line(point, direction, r.origin, e) for e in r.ends)
            middle = point + 0.5 * (ends[0] + ends[1]) * direction
            for t, ray in zip(ends, r.ends):  # the ends lie in front of the camera, within range
                if not 0.0 < float((point + t * direction - r.origin) @ ray) <= s["visibility_max_range_m"]:
                    return None
            if abs(float(r.normal @ (middle - r.origin))) > s["stem_gate_m"]:
                return None
            intervals.append(ends)
            radii.append(r.half_width_rad * float(np.linalg.norm(middle - r.origin)))
        # every view saw a part of the same stretch: two planes always meet, two stems' lines need not overlap
        first = intervals[0]
        for low, high in intervals[1:]:
            if min(high, first[1]) - max(low, first[0]) < 0.5 * min(high - low, first[1] - first[0]):
                return None
        ts = [t for interval in intervals for t in interval]
        start, end = point + min(ts) * direction, point + max(ts) * direction
        if np.linalg.norm(end - start) <= 0.0:
            return None
        return Stem(stem_id, start, end, float(np.median(radii)))

    def _fuse_stem(self, ray: _StemRay) -> int:
        """Add one stem detection: to the mapped stem it fits best, else to a stem not placed yet that it
        places, else as the first ray of a new one. Returns the mapped stem's id, 0 while not placed."""
        best, best_distance = None, math.inf
        for track in self._stem_tracks:
            if track.stem is not None:
                distance = self._fits(track.stem, ray)
                if distance is not None and distance < best_distance:
                    best, best_distance = track, distance
        if best is not None:
            best.rays.append(ray)
            placed = self._place(best.rays, best.stem.id)
            if placed is not None:
                best.stem = placed
            self._stems[best.stem.id] = best.stem
            return best.stem.id
        # not mapped yet: follow the stem from view to view (the plane turns a little as the camera moves)
        cos_gate = math.cos(math.radians(self.settings["stem_angle_gate_deg"]))
        best, best_cos = None, cos_gate
        for track in self._stem_tracks:
            if track.stem is None:
                last = track.rays[-1]
                turn = abs(float(last.normal @ ray.normal))
                if turn >= best_cos and float(_middle(last) @ _middle(ray)) >= cos_gate:
                    best, best_cos = track, turn
        if best is None:
            self._stem_tracks.append(_StemTrack([ray]))
            return 0
        best.rays.append(ray)
        placed = self._place(best.rays, self._next_id) if len(best.rays) >= 3 else None
        if placed is None:
            return 0
        best.stem = placed
        self._stems[placed.id] = placed
        self._next_id += 1
        return placed.id

    # --- the estimator ---------------------------------------------------------------------------
    def _ray(self, base_T_camera: np.ndarray, camera: PinholeCamera, detection: Detection) -> _Ray:
        s = self.settings
        centre_px, radius_px, sides = detection.centre_px, math.sqrt(detection.area_px / math.pi), 0
        sigma_px = math.hypot(s["centre_sigma_px"], s["centre_sigma_fraction"] * radius_px)
        x0, y0, w, h = detection.bbox
        margin = s["border_margin_px"]
        cuts = (x0 <= margin, x0 + w >= camera.width - margin, y0 <= margin, y0 + h >= camera.height - margin)
        sides = sum(cuts)
        if sides == 1:  # the visible part of a round fruit cut by one straight border: complete the circle
            across, along = (h, w) if cuts[0] or cuts[1] else (w, h)   # extent along the border, and away from it
            half = 0.5 * across
            radius_px = half if along >= half else (half * half + along * along) / (2.0 * along)
            if along < s["cut_min_visible"] * 2.0 * radius_px:
                sides = 2   # too thin a slice to complete: a sighting only
        if sides == 1:
            inward = {0: (x0 + w - radius_px, y0 + 0.5 * h), 1: (x0 + radius_px, y0 + 0.5 * h),
                      2: (x0 + 0.5 * w, y0 + h - radius_px), 3: (x0 + 0.5 * w, y0 + radius_px)}
            centre_px = inward[cuts.index(True)]
            sigma_px = math.hypot(sigma_px, s["cut_centre_sigma_fraction"] * radius_px)
        elif sides > 1:  # a corner or a fruit filling the image: the visible part says little about the centre
            sigma_px = math.hypot(sigma_px, max(radius_px, 0.5 * max(w, h)))
        x, y = camera.to_normalized(*centre_px)
        in_camera = np.array([float(x), float(y), 1.0])
        direction = base_T_camera[:3, :3] @ (in_camera / np.linalg.norm(in_camera))
        focal = 0.5 * (camera.fx + camera.fy)
        centre_t = centre_sigma = None
        if detection.depth_m is not None:
            surface_t = detection.depth_m * float(np.linalg.norm(in_camera))   # optical z -> along the ray
            # the visible surface lies a radius short of the centre: R = D sin(angular radius)
            shortfall = 1.0 - math.sin(math.atan(radius_px / focal))
            centre_t = surface_t / shortfall
            centre_sigma = (s["depth_sigma_m"] + s["depth_sigma_fraction"] * surface_t) / shortfall
        return _Ray(self._frame, base_T_camera[:3, 3].copy(), direction, sigma_px / focal, radius_px / focal,
                    centre_t, centre_sigma or 0.0, sides > 1, sides == 1)

    def _estimate(self, track: _Track) -> None:
        """Re-estimate a track's position, covariance and radius from its rays (and its prior)."""
        s = self.settings
        rays = track.rays
        origins = np.array([r.origin for r in rays])
        directions = np.array([r.direction for r in rays])
        sin_radius = np.array([math.sin(math.atan(r.tan_radius)) for r in rays])
        size_t = s["nominal_radius_m"] / np.maximum(sin_radius, 1e-9)  # size-based distances along the rays
        sized = np.array([not r.completed for r in rays])   # a completed circle locates; the whole ones size
        guess = track.prior[0] if track.prior is not None else None
        sigma = np.array([r.sigma_rad for r in rays])
        radius = None
        for _ in range(3):  # the weights depend on the ranges, hence on the point: iterate
            if guess is None:
                ranges = size_t
            else:
                ranges = np.maximum(np.einsum("ij,ij->i", guess - origins, directions), 1e-3)
                radius = self._radius(guess, origins, sin_radius, sized)
            if radius is not None and s["hidden_sigma_fraction"] > 0.0:
                # a region smaller than the fruit's projection is partly hidden: its centre may be off by the
                # missing angular radius
                hidden = [self._hidden(radius, t, r.tan_radius) for t, r in zip(ranges, rays)]
                sigma = np.hypot([r.sigma_rad for r in rays], s["hidden_sigma_fraction"] * np.array(hidden))
            weights = 1.0 / (sigma * ranges) ** 2
            info, vector = ray_normal_equations(origins, directions, weights)
            if track.prior is not None:
                prior_info = np.linalg.inv(track.prior[1])
                info, vector = info + prior_info, vector + prior_info @ track.prior[0]
            # (ray index, distance of the centre along the ray, its std)
            along = [(i, r.centre_t_m, r.centre_sigma_m) for i, r in enumerate(rays) if r.centre_t_m is not None]
            if not along and track.prior is None and triangulate(origins, directions, weights,
                                                                 s["min_ray_spread_deg"]) is None:
                along = [(i, t, s["size_depth_sigma_fraction"] * t) for i, t in enumerate(size_t)]
            for i, centre_t, sigma in along:
                d = directions[i]
                outer = np.outer(d, d) / sigma**2
                info = info + outer
                vector = vector + outer @ (origins[i] + centre_t * d)
            guess = np.linalg.solve(info, vector)
        covariance = np.linalg.inv(info)
        covariance = 0.5 * (covariance + covariance.T)
        track.record = replace(track.record, position=guess, covariance=covariance,
                               radius_m=self._radius(guess, origins, sin_radius, sized))

    @staticmethod
    def _hidden(radius_m: float, range_m: float, tan_radius: float) -> float:
        """The angular radius (rad) a region of ``tan_radius`` lacks of a fruit of ``radius_m`` at ``range_m``."""
        return max(math.asin(min(radius_m / max(range_m, 1e-9), 1.0)) - math.atan(tan_radius), 0.0)

    @staticmethod
    def _radius(centre: np.ndarray, origins: np.ndarray, sin_radius: np.ndarray, sized: np.ndarray) -> float:
        """The fruit's radius at ``centre``: the median over the sized rays (all when none is) of range x sin(angular
        radius), m."""
        radii = np.linalg.norm(centre - origins, axis=1) * sin_radius
        return float(np.median(radii[sized] if sized.any() else radii))

    def _associate(self, rays: Sequence[_Ray], live: Sequence[int]) -> dict[int, int]:
        """Detection index -> fruit id: an optimal one-to-one assignment of the rays within the gate."""
        if not rays or not live:
            return {}
        gate2 = self.settings["association_gate"] ** 2
        cost = np.full((len(rays), len(live)), np.inf)
        mahalanobis2 = np.full_like(cost, np.inf)
        for j, fruit_id in enumerate(live):
            record = self._tracks[fruit_id].record
            for i, ray in enumerate(rays):
                offset = record.position - ray.origin
                t = float(offset @ ray.direction)
                if t <= 0.0:
                    continue
                basis = _lateral_basis(ray.direction)
                error = basis.T @ offset
                s = basis.T @ record.covariance @ basis + (ray.sigma_rad * t) ** 2 * np.eye(2)
                m2 = float(error @ np.linalg.solve(s, error))
                logdet = math.log(max(np.linalg.det(s), 1e-300))
                if ray.centre_t_m is not None:
                    var = float(ray.direction @ record.covariance @ ray.direction) + ray.centre_sigma_m**2
                    m2 += (t - ray.centre_t_m) ** 2 / var
                    logdet += math.log(var)
                mahalanobis2[i, j] = m2
                if m2 <= gate2:
                    cost[i, j] = m2 + logdet  # negative log-likelihood: the tighter of two fits wins
        finite = np.isfinite(cost)
        if not finite.any():
            return {}
        big = np.nanmax(np.where(finite, np.abs(cost), np.nan)) * 10.0 + 1e6
        rows, cols = linear_sum_assignment(np.where(finite, cost, big))
        return {int(i): live[j] for i, j in zip(rows, cols) if mahalanobis2[i, j] <= gate2}

    def _count_misses(self, base_T_camera: np.ndarray, camera: PinholeCamera, unseen: set[int],
                      detections: Sequence[Detection]) -> list[int]:
        """Count a miss for every unseen hypothesis this view should have seen; drop those with enough misses."""
        s = self.settings
        camera_T_base = geometry.invert(base_T_camera)
        live = [t.record for t in self._tracks.values() if t.record.status != "harvested"]
        if not live:
            return []
        in_camera = (camera_T_base[:3, :3] @ np.array([f.position for f in live]).T).T + camera_T_base[:3, 3]
        depth = {f.id: float(p[2]) for f, p in zip(live, in_camera)}
        pixel = {f.id: camera.project(p)[0] for f, p in zip(live, in_camera) if p[2] > 1e-6}
        focal = 0.5 * (camera.fx + camera.fy)
        margin = s["visibility_margin_px"]
        dropped = []
        for fruit_id in sorted(unseen):
            z = depth[fruit_id]
            if not 0.0 < z <= s["visibility_max_range_m"]:
                continue
            u, v = pixel[fruit_id]
            if not (margin <= u <= camera.width - margin and margin <= v <= camera.height - margin):
                continue
            if any(x <= u <= x + w and y <= v <= y + h for x, y, w, h in (d.bbox for d in detections)):
                continue  # inside a region: hidden by it, or part of it
            hidden = any(depth[f.id] < z and f.id in pixel and
                         np.hypot(*(pixel[f.id] - (u, v))) <= focal * f.radius_m / depth[f.id]
                         for f in live if f.id != fruit_id)
            if hidden:
                continue
            track = self._tracks[fruit_id]
            track.misses += 1
            if track.misses >= s["drop_after_misses"]:
                del self._tracks[fruit_id]
                dropped.append(fruit_id)
        return dropped

    def _part_of(self, ray: _Ray, seen: set[int]) -> int | None:
        """The located fruit of ``seen`` (assigned a region of this frame) whose centre the ray passes within
        ``overlap_merge_fraction`` x its radius, if any: the ray's region is another part of that fruit."""
        s = self.settings
        for fruit_id in sorted(seen):
            record = self._tracks[fruit_id].record
            offset = record.position - ray.origin
            t = float(offset @ ray.direction)
            if t > 0.0 and record.sigma_m <= s["confirm_max_sigma_m"] and \
                    float(np.linalg.norm(offset - t * ray.direction)) < s["overlap_merge_fraction"] * record.radius_m:
                return fruit_id
        return None

    def _same_fruit(self, ta: _Track, tb: _Track) -> bool:
        """Two hypotheses of one fruit: never seen in one frame and within the merge gate; or, both located
        (to ``confirm_max_sigma_m``), nearer than ``overlap_merge_fraction`` x their radii (fruits do not
        interpenetrate: one fruit split into two regions in some frames)."""
        s = self.settings
        a, b = ta.record, tb.record
        if not (ta.rays or tb.rays):
            return False  # both only stored, already kept apart
        diff = a.position - b.position
        if not ta.frames & tb.frames:
            if float(diff @ np.linalg.solve(a.covariance + b.covariance, diff)) <= s["merge_gate"] ** 2:
                return True
        return (max(a.sigma_m, b.sigma_m) <= s["confirm_max_sigma_m"]
                and float(np.linalg.norm(diff)) < s["overlap_merge_fraction"] * (a.radius_m + b.radius_m))

    def _merge(self) -> list[tuple[int, int]]:
        """Merge the hypotheses of one fruit (:meth:`_same_fruit`); a hypothesis located inside a harvested
        fruit (its std below that radius, its centre within it) goes with the harvested record: that spot is
        empty, what was seen there is the fruit before it came off."""
        merged = []
        changed = True
        while changed:
            changed = False
            live = [i for i, t in sorted(self._tracks.items()) if t.record.status != "harvested"]
            harvested = [t.record for t in self._tracks.values() if t.record.status == "harvested"]
            for fruit_id in live:
                record = self._tracks[fruit_id].record
                spot = next((h for h in harvested if record.sigma_m <= h.radius_m
                             and float(np.linalg.norm(record.position - h.position)) <= h.radius_m), None)
                if spot is not None:
                    del self._tracks[fruit_id]
                    self._aliases[fruit_id] = spot.id
                    merged.append((spot.id, fruit_id))
                    changed = True
                    break
            if changed:
                continue
            for a_index, a in enumerate(live):
                for b in live[a_index + 1:]:
                    ta, tb = self._tracks[a], self._tracks[b]
                    if self._same_fruit(ta, tb):
                        self._absorb(ta, tb)
                        del self._tracks[b]
                        self._aliases[b] = a
                        merged.append((a, b))
                        changed = True
                        break
                if changed:
                    break
        return merged

    def _absorb(self, keep: _Track, other: _Track) -> None:
        a, b = keep.record, other.record
        status, reason = (a.status, a.reason) if _PROGRESS[a.status] >= _PROGRESS[b.status] else (b.status, b.reason)
        latest = a if a.last_update_s >= b.last_update_s else b
        keep.rays = sorted(keep.rays + other.rays, key=lambda r: r.frame)
        keep.frames |= other.frames
        keep.prior = keep.prior or other.prior
        keep.misses = min(keep.misses, other.misses)
        keep.record = replace(a, times_seen=a.times_seen + b.times_seen,
                              views=tuple(sorted(a.views + b.views, key=lambda v: v.stamp_s)),
                              status=status, reason=reason, ripeness=latest.ripeness,
                              last_update_s=max(a.last_update_s, b.last_update_s))
        if keep.rays:
            self._estimate(keep)
