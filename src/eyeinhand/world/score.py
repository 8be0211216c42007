"""A world map scored against a scene's ground truth: fruit position error, misses and false fruit.

:func:`score_map` pairs the map's fruit hypotheses with the scene's fruits (an optimal one-to-one
assignment on the distance of the centres, within ``gate_m``) and reports, per ground-truth fruit,
its error (mm) or that the map has no fruit there, and over all fruits the median and 90th
percentile of the error (``map_error_mm_median``, ``map_error_mm_p90``), the missed fruits and the
hypotheses that match no fruit (a leaf taken for an unripe fruit, a duplicate). It takes the map as
eyeinhand.world.model.FruitHypothesis records or anything with ``id`` and ``position`` (an (3,)
array or an object with x, y, z such as a geometry_msgs/Point of a WorldMap message). ROS-free.
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from eyeinhand import config
from eyeinhand.errors import InputError


def _xyz(position) -> np.ndarray:
    if all(hasattr(position, k) for k in "xyz"):
        position = (position.x, position.y, position.z)
    out = np.asarray(position, float).reshape(-1)
    if out.shape != (3,) or not np.isfinite(out).all():
        raise InputError(f"a map position must be 3 finite numbers, got {position!r}")
    return out


@dataclass(frozen=True)
class TruthFruit:
    """A fruit of the scene: its index in the scene, kind (red, green, ...) and centre in the map's frame, m."""

    index: int
    kind: str
    centre_m: tuple[float, float, float]


@dataclass(frozen=True)
class FruitScore:
    """One ground-truth fruit: its scene index, kind and centre (m); the map's fruit id and error, or None."""

    index: int
    kind: str
    truth_m: tuple[float, float, float]
    fruit_id: int | None
    error_mm: float | None
    ripeness: str | None   # the matched hypothesis's class, when it has one

    def as_dict(self) -> dict:
        return {"index": self.index, "kind": self.kind, "truth_m": [round(v, 4) for v in self.truth_m],
                "fruit_id": self.fruit_id, "error_mm": None if self.error_mm is None else round(self.error_mm, 2),
                "ripeness": self.ripeness}


@dataclass(frozen=True)
class MapScore:
    fruits: tuple[FruitScore, ...]
    false_ids: tuple[int, ...]       # hypotheses that are no fruit of the scene

    @property
    def errors_mm(self) -> list[float]:
        return [f.error_mm for f in self.fruits if f.error_mm is not None]

    @property
    def median_mm(self) -> float | None:
        return float(np.median(self.errors_mm)) if self.errors_mm else None

    @property
    def p90_mm(self) -> float | None:
        return float(np.percentile(self.errors_mm, 90)) if self.errors_mm else None

    @property
    def missed(self) -> list[int]:
        return [f.index for f in self.fruits if f.fruit_id is None]

    def as_dict(self) -> dict:
        def rounded(value):
            return None if value is None else round(value, 2)
        return {"map_error_mm_median": rounded(self.median_mm), "map_error_mm_p90": rounded(self.p90_mm),
                "fruits_mapped": len(self.errors_mm), "fruits_missed": len(self.missed),
                "false_fruits": len(self.false_ids), "per_fruit": [f.as_dict() for f in self.fruits]}


def score_map(hypotheses: Sequence, truth: Sequence[TruthFruit], gate_m: float | None = None) -> MapScore:
    """Score map fruits (see the module docstring) against the ground-truth fruits ``truth``.

    ``gate_m``: None = config/world_model.yaml's score_gate_m."""
    if gate_m is None:
        gate_m = float(config.defaults("world_model")["score_gate_m"])
    if not gate_m > 0:
        raise InputError(f"gate_m must be > 0, got {gate_m}")
    ids = [int(h.id) for h in hypotheses]
    estimated = np.array([_xyz(h.position) for h in hypotheses]).reshape(-1, 3)
    centres = np.array([_xyz(t.centre_m) for t in truth]).reshape(-1, 3)
    distance = np.linalg.norm(centres[:, None, :] - estimated[None, :, :], axis=2)
    pairs = {}
    if distance.size:
        rows, cols = linear_sum_assignment(np.where(distance <= gate_m, distance, 1e6))
        pairs = {int(i): int(j) for i, j in zip(rows, cols) if distance[i, j] <= gate_m}
    fruits = []
    for row, fruit in enumerate(truth):
        j = pairs.get(row)
        fruits.append(FruitScore(fruit.index, fruit.kind, tuple(float(v) for v in centres[row]),
                                 None if j is None else ids[j], None if j is None else float(distance[row, j]) * 1e3,
                                 None if j is None else getattr(hypotheses[j], "ripeness", None)))
    matched = set(pairs.values())
    return MapScore(tuple(fruits), tuple(ids[j] for j in range(len(ids)) if j not in matched))


def scene_truth(scene, present: Sequence[int] | None = None) -> list[TruthFruit]:
    """The fruits of a :class:`~eyeinhand.sim.scene.Scene` as ground truth (only the ``present`` indices when
    given, e.g. those not harvested yet; positions as in the scene file)."""
    indices = range(len(scene.fruits)) if present is None else present
    return [TruthFruit(i, scene.fruits[i].kind, tuple(float(v) for v in scene.fruits[i].position)) for i in indices]
