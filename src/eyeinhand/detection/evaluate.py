"""Scoring fruit detection against ground truth: per-pixel labels, precision, recall, IoU, wrong object.

Ground truth is an (H, W) uint8 label image (:data:`BACKGROUND`, :data:`FRUIT` = the target fruit,
:data:`OTHER_FRUIT`, :data:`STEM` = the pole and the fruit peduncles, :data:`LEAF`, :data:`ROBOT`).
:func:`sim_labels` makes one from the simulator's segmentation buffer (pybullet's body id per
pixel); :func:`score_frame` compares a detection with it:

- pixel precision, recall and IoU of the accepted segmentation (every region the detector kept)
  against the fruit pixels, with :data:`OTHER_FRUIT` pixels either negatives or ignored;
- per region: its size, its IoU with the fruit and the label most of its pixels carry;
- ``wrong_object``: the chosen (largest accepted) region lies mostly (more than half its pixels) on
  a stem or a leaf, the failure that sends the servo to the wrong object.

:class:`Totals` sums frames (pixel counts, so big and small frames weigh by their pixels). ROS-free;
the simulator is only touched through the object passed to :func:`sim_labels`.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from eyeinhand.errors import InputError

BACKGROUND, FRUIT, OTHER_FRUIT, STEM, LEAF, ROBOT = range(6)
NAMES = ("background", "fruit", "other_fruit", "stem", "leaf", "robot")


def labels_from_segmentation(seg: np.ndarray, bodies: dict[int, list[int]]) -> np.ndarray:
    """(H, W) body ids -> (H, W) uint8 labels; ``bodies`` maps a label to its body ids, the rest is background."""
    seg = np.asarray(seg)
    lut_size = int(max([seg.max(initial=0)] + [b for ids in bodies.values() for b in ids])) + 2
    lut = np.zeros(lut_size, np.uint8)  # index 0 is body -1 (nothing hit)
    for label, ids in bodies.items():
        for body in ids:
            if body >= 0:
                lut[body + 1] = label
    return lut[np.clip(seg, -1, lut_size - 2) + 1]


def sim_bodies(sim, target: int | None = None) -> dict[int, list[int]]:
    """Body ids of a :class:`~eyeinhand.sim.Simulator` by label (``target``: fruit index, default the scene's)."""
    target = sim.scene.target_index if target is None else target
    world = sim.world
    return {FRUIT: [world.fruit_bodies[target]],
            OTHER_FRUIT: [b for k, b in enumerate(world.fruit_bodies) if k != target],
            STEM: [world.stem, *world.peduncle_bodies], LEAF: list(world.leaf_bodies), ROBOT: [world.robot]}


def sim_labels(sim, pose, target: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Render ``sim``'s hand camera from ``pose`` without exposure and noise: (rgb, labels).

    The labels come from the segmentation buffer (body id per pixel) of the same render."""
    rgb, _, seg = sim.renderer.render(np.asarray(pose, float), sim.camera, segmentation=True)
    return rgb, labels_from_segmentation(seg, sim_bodies(sim, target))


DISTANCES_M = (0.45, 0.32, 0.22, 0.15, 0.11)  # approach views: camera to fruit centre, m
ASIDE_M = (0.0, 0.03, -0.03, 0.02, -0.02)     # their aim point beside the fruit along the image x axis, m


def approach_poses(scene, count: int = len(DISTANCES_M)) -> list[np.ndarray]:
    """Up to ``count`` camera poses (4x4 in base) on the line from the scene's ``robot_home`` to its
    target fruit, spread from 0.45 m to 0.11 m off the fruit centre, some aimed a few cm beside it."""
    from eyeinhand.sim.experiment import look_at

    fruit = np.asarray(scene.fruits[scene.target_index].position, float)
    home = np.asarray(scene.robot_home[:3], float)
    direction = (fruit - home) / np.linalg.norm(fruit - home)
    poses = []
    for k in np.unique(np.round(np.linspace(0, len(DISTANCES_M) - 1, count)).astype(int)):
        distance, aside = DISTANCES_M[k], ASIDE_M[k]
        eye = fruit - distance * direction
        poses.append(look_at(eye, fruit + aside * look_at(eye, fruit)[:3, 0]))
    return poses


@dataclass(frozen=True)
class RegionScore:
    size_px: int
    label: int          # the label most of its pixels carry
    label_fraction: float
    iou: float          # with the fruit pixels


@dataclass(frozen=True)
class FrameScore:
    truth_px: int       # fruit pixels in the frame
    tp: int
    fp: int
    fn: int
    found: bool
    chosen_label: int   # majority label of the chosen region (BACKGROUND when nothing was found)
    wrong_object: bool
    regions: tuple[RegionScore, ...] = ()

    @property
    def precision(self) -> float:
        return self.tp / (self.tp + self.fp) if self.tp + self.fp else 1.0

    @property
    def recall(self) -> float:
        return self.tp / self.truth_px if self.truth_px else 1.0

    @property
    def iou(self) -> float:
        union = self.tp + self.fp + self.fn
        return self.tp / union if union else 1.0


def _majority(labels: np.ndarray, region: np.ndarray) -> tuple[int, float]:
    counts = np.bincount(labels[region], minlength=len(NAMES))
    label = int(np.argmax(counts))
    return label, float(counts[label] / max(1, counts.sum()))


def score_frame(labels: np.ndarray, segmentation: np.ndarray, chosen: np.ndarray | None,
                other_fruit_positive: bool = False, per_region: bool = False) -> FrameScore:
    """Score one detection: ``segmentation`` (accepted regions) and ``chosen`` (the reported region, or None).

    ``other_fruit_positive``: pixels on other fruits count as fruit (a crop whose every fruit is a
    target) instead of as negatives."""
    labels = np.asarray(labels)
    segmentation = np.asarray(segmentation, bool)
    if labels.shape != segmentation.shape or (chosen is not None and np.shape(chosen) != labels.shape):
        raise InputError(f"truth {labels.shape} and detection {segmentation.shape} differ in size")
    truth = (labels == FRUIT) | (other_fruit_positive & (labels == OTHER_FRUIT))
    tp = int(np.count_nonzero(segmentation & truth))
    fp = int(np.count_nonzero(segmentation & ~truth))
    fn = int(np.count_nonzero(truth & ~segmentation))
    found = chosen is not None and bool(np.any(chosen))
    chosen_label, fraction = _majority(labels, np.asarray(chosen, bool)) if found else (BACKGROUND, 0.0)
    wrong = found and chosen_label in (STEM, LEAF) and fraction > 0.5
    regions = ()
    if per_region:
        count, region_labels = cv2.connectedComponents(segmentation.view(np.uint8), connectivity=8)
        scores = []
        for k in range(1, count):
            region = region_labels == k
            label, share = _majority(labels, region)
            inter = int(np.count_nonzero(region & truth))
            union = int(np.count_nonzero(region | truth))
            scores.append(RegionScore(int(region.sum()), label, share, inter / union if union else 0.0))
        regions = tuple(sorted(scores, key=lambda r: -r.size_px))
    return FrameScore(int(truth.sum()), tp, fp, fn, found, chosen_label, wrong, regions)


@dataclass
class Totals:
    """Pixel counts and frame counts over many frames."""

    frames: int = 0
    tp: int = 0
    fp: int = 0
    fn: int = 0
    found_frames: int = 0
    fruit_frames: int = 0          # frames with fruit pixels
    missed_frames: int = 0         # fruit visible, nothing found
    wrong_object_frames: int = 0
    chosen: dict = field(default_factory=dict)  # label name -> frames whose chosen region is mostly that

    def add(self, score: FrameScore) -> None:
        self.frames += 1
        self.tp += score.tp
        self.fp += score.fp
        self.fn += score.fn
        self.found_frames += score.found
        self.fruit_frames += score.truth_px > 0
        self.missed_frames += score.truth_px > 0 and not score.found
        self.wrong_object_frames += score.wrong_object
        if score.found:
            name = NAMES[score.chosen_label]
            self.chosen[name] = self.chosen.get(name, 0) + 1

    @property
    def precision(self) -> float:
        return self.tp / (self.tp + self.fp) if self.tp + self.fp else 1.0

    @property
    def recall(self) -> float:
        return self.tp / (self.tp + self.fn) if self.tp + self.fn else 1.0

    @property
    def iou(self) -> float:
        union = self.tp + self.fp + self.fn
        return self.tp / union if union else 1.0

    def as_dict(self) -> dict:
        return {"frames": self.frames, "precision": round(self.precision, 4), "recall": round(self.recall, 4),
                "iou": round(self.iou, 4), "found_frames": self.found_frames, "fruit_frames": self.fruit_frames,
                "missed_frames": self.missed_frames, "wrong_object_frames": self.wrong_object_frames,
                "chosen": dict(sorted(self.chosen.items()))}


def score_stems(labels: np.ndarray, mask: np.ndarray) -> tuple[int, int, int]:
    """(true positive, false positive, false negative) pixels of a stem segmentation against the
    :data:`STEM` pixels (the pole and the peduncles) of a label image."""
    labels, mask = np.asarray(labels), np.asarray(mask, bool)
    if labels.shape != mask.shape:
        raise InputError(f"truth {labels.shape} and stem mask {mask.shape} differ in size")
    truth = labels == STEM
    return (int(np.count_nonzero(truth & mask)), int(np.count_nonzero(mask & ~truth)),
            int(np.count_nonzero(truth & ~mask)))
