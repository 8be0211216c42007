"""An occupancy voxel grid of the canopy in ``base``, filled from metric depth frames and the detector's fruit mask.

Each cell holds a log-odds of occupancy (OctoMap's update: + ``hit`` per hit, + ``miss`` per miss, clamped;
occupied above ``occupied_above``, free below ``free_below``) and two counts of the hits that fell in it: on
fruit pixels and on other pixels (leaf, stem). Its state (:meth:`OccupancyGrid.states`) is ``UNKNOWN`` (never
observed, or the evidence undecided), ``FREE``, ``OCCUPIED`` (an obstacle: leaf, stem, wire) or ``FRUIT``.

A depth frame (:class:`DepthFrame`) integrates pixel by pixel along its ray: the cells the ray crosses
before its depth get a miss, the cell at the depth a hit. Pixels without a depth (semi-dense SLAM leaves
textureless pixels empty) say nothing: they are not free space. Depths beyond ``max_range_m`` carve free
space up to that range and hit nothing.

Why a dense numpy grid and not an octree library: the map is small (the region around one plant, e.g.
0.8 m at 1 cm = 512 k cells, 2 MB), and the view planner casts tens of thousands of rays per decision,
which numpy vectorises over a dense array; an octree binding casts one ray per Python call. Debian
bookworm ships OctoMap only as the C++ library (liboctomap-dev 1.9.7, no Python binding), and the PyPI
bindings (octomap-python) build against it or bundle it: a compiled dependency for a structure whose
memory saving does not matter at this size.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from eyeinhand.errors import InputError

UNKNOWN, FREE, OCCUPIED, FRUIT = -1, 0, 1, 2


@dataclass(frozen=True)
class DepthFrame:
    """One metric depth image: depth along the optical z axis (m; nan, inf or <= 0 = none), the camera
    pose base_T_camera (REP 103 optical frame) at its stamp, its intrinsics, and the fruit mask (True =
    the detector labels the pixel fruit; None = no fruit in the frame)."""

    stamp_s: float
    depth_m: np.ndarray
    base_T_cam: np.ndarray
    fx: float
    fy: float
    cx: float
    cy: float
    fruit: np.ndarray | None = None


class OccupancyGrid:
    """A cube of ``size_m`` around ``centre`` (base, m) in cells of ``resolution_m``."""

    def __init__(self, centre, size_m: float, resolution_m: float, hit: float = 0.85, miss: float = -0.4,
                 clamp=(-2.0, 3.5), occupied_above: float = 0.0, free_below: float = 0.0):
        centre = np.asarray(centre, float).reshape(3)
        if not np.isfinite(centre).all() or not 0.0 < resolution_m < size_m:
            raise InputError(f"occupancy grid: need a finite centre and 0 < resolution_m ({resolution_m}) < size_m "
                             f"({size_m})")
        self.resolution = float(resolution_m)
        self.n = int(np.ceil(size_m / resolution_m))
        self.origin = centre - 0.5 * self.n * self.resolution  # corner of cell (0, 0, 0)
        self.log_odds = np.zeros((self.n,) * 3, np.float32)
        self.fruit_hits = np.zeros((self.n,) * 3, np.int32)
        self.other_hits = np.zeros((self.n,) * 3, np.int32)
        self.hit, self.miss, self.clamp = float(hit), float(miss), (float(clamp[0]), float(clamp[1]))
        self.occupied_above, self.free_below = float(occupied_above), float(free_below)
        self.frames = 0  # depth frames integrated
        self.last_stamp_s: float | None = None

    # --- cells ------------------------------------------------------------------------------------------------
    def cell_of(self, points) -> tuple[np.ndarray, np.ndarray]:
        """(cell indices (N, 3), inside mask (N,)) of base points (N, 3)."""
        idx = np.floor((np.asarray(points, float).reshape(-1, 3) - self.origin) / self.resolution).astype(np.int64)
        inside = np.all((idx >= 0) & (idx < self.n), axis=1)
        return idx, inside

    def centres(self, idx) -> np.ndarray:
        """Base positions of the centres of cells ``idx`` (N, 3)."""
        return self.origin + (np.asarray(idx, float) + 0.5) * self.resolution

    def states(self) -> np.ndarray:
        """The state of every cell (int8: UNKNOWN, FREE, OCCUPIED, FRUIT)."""
        out = np.full(self.log_odds.shape, UNKNOWN, np.int8)
        out[self.log_odds < self.free_below] = FREE
        occupied = self.log_odds > self.occupied_above
        out[occupied] = OCCUPIED
        out[occupied & (self.fruit_hits > self.other_hits)] = FRUIT
        return out

    def state_at(self, points) -> np.ndarray:
        """States of the cells holding base ``points`` (N, 3); outside the grid: UNKNOWN."""
        idx, inside = self.cell_of(points)
        out = np.full(len(idx), UNKNOWN, np.int8)
        if inside.any():
            out[inside] = self.states()[tuple(idx[inside].T)]
        return out

    def cells(self, state: int) -> np.ndarray:
        """Centres (N, 3, base) of the cells in ``state`` (e.g. OCCUPIED, FRUIT: what rviz shows)."""
        return self.centres(np.argwhere(self.states() == state))

    def counts(self) -> dict[str, int]:
        states = self.states()
        return {"unknown": int(np.sum(states == UNKNOWN)), "free": int(np.sum(states == FREE)),
                "occupied": int(np.sum(states == OCCUPIED)), "fruit": int(np.sum(states == FRUIT))}

    # --- integration --------------------------------------------------------------------------------------
    def integrate(self, frame: DepthFrame, stride: int = 1, max_range_m: float = 1.0) -> int:
        """Add one depth frame (every ``stride``-th pixel); returns the number of rays used."""
        depth = np.asarray(frame.depth_m, float)
        if depth.ndim != 2:
            raise InputError(f"depth frame: expected an HxW depth image, got shape {depth.shape}")
        pose = np.asarray(frame.base_T_cam, float)
        if pose.shape != (4, 4) or not np.isfinite(pose).all():
            raise InputError("depth frame: the camera pose must be a finite 4x4 matrix")
        v, u = np.mgrid[0:depth.shape[0]:stride, 0:depth.shape[1]:stride]
        d = depth[v, u]
        valid = np.isfinite(d) & (d > 0.0) | np.isposinf(d)
        if frame.fruit is not None:
            fruit = np.asarray(frame.fruit, bool)[v, u][valid]
        else:
            fruit = np.zeros(int(valid.sum()), bool)
        u, v, d = u[valid].astype(float), v[valid].astype(float), d[valid]
        rays = np.stack([(u - frame.cx) / frame.fx, (v - frame.cy) / frame.fy, np.ones_like(u)], axis=1)
        norms = np.linalg.norm(rays, axis=1)
        length = np.minimum(d * norms, max_range_m)          # along the ray, m
        hit = d * norms <= max_range_m
        directions = (rays / norms[:, None]) @ pose[:3, :3].T
        origin = pose[:3, 3]
        self._carve(origin, directions, length)
        ends = origin + directions * length[:, None]
        self._hit(ends[hit], fruit[hit])
        self.frames += 1
        self.last_stamp_s = frame.stamp_s if self.last_stamp_s is None else max(self.last_stamp_s, frame.stamp_s)
        return int(len(d))

    def _carve(self, origin: np.ndarray, directions: np.ndarray, length: np.ndarray) -> None:
        """A miss in every cell the rays cross up to one cell before their end (each cell once per frame)."""
        t0, t1 = self._box_span(origin, directions, np.maximum(length - self.resolution, 0.0))
        _, flat = self._samples(origin, directions, t0, t1)
        if len(flat):
            crossed = np.zeros(self.log_odds.size, bool)
            crossed[flat] = True
            view = self.log_odds.reshape(-1)
            view[crossed] = np.maximum(view[crossed] + self.miss, self.clamp[0])

    def _samples(self, origin, directions, t0, t1) -> tuple[np.ndarray, np.ndarray]:
        """(ray index, flat cell index) of points every ``resolution`` along each ray from t0 to t1 (within the
        grid: the spans come from :meth:`_box_span`)."""
        step = self.resolution
        counts = np.maximum(np.ceil((t1 - t0) / step).astype(np.int64), 0)
        total = int(counts.sum())
        if total == 0:
            return np.zeros(0, np.int64), np.zeros(0, np.int64)
        ray = np.repeat(np.arange(len(directions)), counts)
        offset = np.arange(total) - np.repeat(np.cumsum(counts) - counts, counts)
        t = (t0[ray] + (offset + 0.5) * step).astype(np.float32)
        points = (origin - self.origin).astype(np.float32) + directions[ray].astype(np.float32) * t[:, None]
        idx = np.clip((points / np.float32(self.resolution)).astype(np.int64), 0, self.n - 1)
        return ray, (idx[:, 0] * self.n + idx[:, 1]) * self.n + idx[:, 2]

    def _hit(self, points: np.ndarray, fruit: np.ndarray) -> None:
        idx, inside = self.cell_of(points)
        flat, fruit = self._flat(idx[inside]), fruit[inside]
        if not len(flat):
            return
        cells = np.unique(flat)
        view = self.log_odds.reshape(-1)
        view[cells] = np.minimum(view[cells] + self.hit, self.clamp[1])
        np.add.at(self.fruit_hits.reshape(-1), flat[fruit], 1)
        np.add.at(self.other_hits.reshape(-1), flat[~fruit], 1)

    def _flat(self, idx: np.ndarray) -> np.ndarray:
        return np.ravel_multi_index(tuple(idx.T), self.log_odds.shape) if len(idx) else np.zeros(0, np.int64)

    def _box_span(self, origin, directions, length) -> tuple[np.ndarray, np.ndarray]:
        """(t entering, t leaving) of each ray's part within the grid, clipped to [0, length]."""
        low, high = self.origin, self.origin + self.n * self.resolution
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = 1.0 / directions
            ta, tb = (low - origin) * inv, (high - origin) * inv
        ta = np.where(np.isnan(ta), -np.inf, ta)
        tb = np.where(np.isnan(tb), np.inf, tb)
        t0 = np.maximum(np.max(np.minimum(ta, tb), axis=1), 0.0)
        t1 = np.minimum(np.min(np.maximum(ta, tb), axis=1), length)
        return t0, np.maximum(t1, t0)

    # --- ray casting for the planner ----------------------------------------------------------------------
    def visibility(self, origin, targets, unknown_decay_m: float, states: np.ndarray | None = None) -> np.ndarray:
        """The chance (0..1) that each target point (N, 3) is seen from ``origin``: 0 when an occupied or fruit
        cell lies on the way (the target's own cell and the one before it excluded), else
        exp(-length of unknown cells crossed / ``unknown_decay_m``). Outside the grid counts as free."""
        targets = np.asarray(targets, float).reshape(-1, 3)
        origin = np.asarray(origin, float).reshape(3)
        states = self.states() if states is None else states
        offsets = targets - origin
        dist = np.linalg.norm(offsets, axis=1)
        directions = offsets / np.maximum(dist, 1e-9)[:, None]
        t0, t1 = self._box_span(origin, directions, np.maximum(dist - 2.0 * self.resolution, 0.0))
        ray, flat = self._samples(origin, directions, t0, t1)
        cell_state = states.reshape(-1)[flat]
        blocked = np.bincount(ray, weights=cell_state >= OCCUPIED, minlength=len(targets)) > 0
        unknown = self.resolution * np.bincount(ray, weights=cell_state == UNKNOWN, minlength=len(targets))
        out = np.exp(-unknown / unknown_decay_m)
        out[blocked] = 0.0
        return out
