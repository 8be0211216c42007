"""Stems and peduncles in an image: thin, elongated, straight structures of a stem colour (issue 14).

:class:`StemDetector` segments each configured colour class (``stems.classes`` in
config/fruit_detection.yaml: the brown wooden stem, green peduncles) with a registered detector's
colour rule and colour constancy, keeps the thin parts of that mask (the mask minus its opening with
a disc of ``max_width_px``: what a disc that wide does not fit into, so leaf blades and fruits go,
their thin links and the stems stay), and accepts a connected part as a stem when it is long
(``min_length_px``), elongated (``min_elongation``, length over mean width) and straight (it fills
``min_fill`` of its minimum-area rectangle). Each stem is a segment: its two ends on the long axis of
that rectangle and its mean width, px. ROS-free.
"""
from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass

import cv2
import numpy as np

from eyeinhand import config
from eyeinhand.config import Param
from eyeinhand.detection import registry
from eyeinhand.detection.blob import check_rgb, disc
from eyeinhand.detection.regions import segment
from eyeinhand.errors import ConfigError

SPEC = (
    Param("classes", list, "stem colour classes: {name, detector, params}"),
    Param("max_width_px", int, "stems are narrower than this, px (diameter of the opening removing the rest)", 3, 201),
    Param("min_length_px", float, "shorter parts are not stems, px", 1.0, None),
    Param("min_elongation", float, "least length over mean width of a stem", 1.0, None),
    Param("min_fill", float, "least fraction of its minimum-area rectangle a stem fills", 0.0, 1.0),
)
CLASS_SPEC = (
    Param("name", str, "stem class name, e.g. brown"),
    Param("detector", str, "registered detector whose colour rule and colour constancy give the class's mask"),
    Param("params", dict, "parameters of that detector, over detectors.<detector>"),
)


@dataclass(frozen=True)
class StemSegment:
    """One stem or peduncle in the image: the ends of its axis (column, row) px, its mean width px, class."""

    kind: str
    start_px: tuple[float, float]
    end_px: tuple[float, float]
    width_px: float
    area_px: int

    @property
    def length_px(self) -> float:
        return float(np.hypot(self.end_px[0] - self.start_px[0], self.end_px[1] - self.start_px[1]))

    def as_dict(self) -> dict:
        return {"kind": self.kind, "start_px": [round(v, 2) for v in self.start_px],
                "end_px": [round(v, 2) for v in self.end_px], "width_px": round(self.width_px, 2),
                "area_px": self.area_px}


@dataclass(frozen=True)
class Stems:
    segments: tuple[StemSegment, ...]
    mask: np.ndarray | None   # (H, W) bool: the pixels of every accepted stem, when asked for
    time_ms: float


class StemDetector:
    """Stem and peduncle segments of an image (see the module docstring)."""

    def __init__(self, settings: Mapping):
        s = config.check(SPEC, dict(settings), where="stems")
        self.settings = s
        if not s["classes"]:
            raise ConfigError("stems.classes must list at least one colour class")
        self.classes = []
        for index, entry in enumerate(s["classes"]):
            where = f"stems.classes[{index}]"
            if not isinstance(entry, Mapping):
                raise ConfigError(f"{where} must be a mapping, got {entry!r}")
            c = config.check(CLASS_SPEC, {"params": {}, **entry}, where=where)
            if c["detector"] not in registry.available():
                raise ConfigError(f"{where}.detector {c['detector']!r} is not one of {', '.join(registry.available())}")
            self.classes.append((c["name"], registry.create(c["detector"], c["params"])))

    def _wide_parts(self, mask: np.ndarray) -> np.ndarray:
        """The opening of a 0/1 mask with a max_width_px disc, by two distance transforms (any width, same cost):
        the pixels within the disc's radius of a pixel that lies at least that radius deep inside the mask."""
        radius = 0.5 * self.settings["max_width_px"]
        core = cv2.distanceTransform(mask, cv2.DIST_L2, 5) >= radius
        near = cv2.distanceTransform((~core).view(np.uint8), cv2.DIST_L2, 5) <= radius
        return near.view(np.uint8) & mask

    @classmethod
    def from_config(cls, data: Mapping) -> StemDetector:
        """From a detection config (config/fruit_detection.yaml's shape): its ``stems`` section."""
        return cls(data.get("stems") or {})

    def prepare(self) -> None:
        for _, detector in self.classes:
            detector.prepare()

    def detect(self, rgb: np.ndarray, want_mask: bool = False, cache: dict | None = None) -> Stems:
        """The stems of an (H, W, 3) RGB image (InputError if the image is unusable); ``cache`` as for
        :meth:`eyeinhand.detection.regions.RegionDetector.detect`."""
        start = time.perf_counter()
        rgb = check_rgb(rgb)
        s = self.settings
        cache = {} if cache is None else cache
        out_mask = np.zeros(rgb.shape[:2], bool) if want_mask else None
        segments = []
        for name, detector in self.classes:
            mask = segment(detector, rgb, cache)
            # thin parts: what the opening with a max_width_px disc removes (and a 3 px opening against noise)
            thin = cv2.morphologyEx(cv2.subtract(mask, self._wide_parts(mask)), cv2.MORPH_OPEN, disc(3))
            count, labels, stats, _ = cv2.connectedComponentsWithStats(thin, connectivity=8, ltype=cv2.CV_32S)
            for label in range(1, count):
                x, y, w, h, area = (int(v) for v in stats[label])
                if max(w, h) < s["min_length_px"]:
                    continue
                pixels = labels[y:y + h, x:x + w] == label
                points = (np.column_stack(np.nonzero(pixels)[::-1]) + (x, y)).astype(np.float32)
                (cx, cy), (rw, rh), angle = cv2.minAreaRect(points)
                length, width_box = max(rw, rh) + 1.0, min(rw, rh) + 1.0
                width = area / length
                if length < s["min_length_px"] or length / width < s["min_elongation"] \
                        or area / (length * width_box) < s["min_fill"]:
                    continue
                theta = np.radians(angle if rw >= rh else angle + 90.0)
                half = 0.5 * (length - 1.0) * np.array([np.cos(theta), np.sin(theta)])
                limit = (rgb.shape[1] - 1, rgb.shape[0] - 1)   # a tilted rectangle's corner may leave the image
                start_px, end_px = (np.clip((cx, cy) + sign * half, 0, limit) for sign in (-1.0, 1.0))
                segments.append(StemSegment(name, tuple(map(float, start_px)), tuple(map(float, end_px)),
                                            float(width), area))
                if out_mask is not None:
                    out_mask[y:y + h, x:x + w] |= pixels
        return Stems(tuple(segments), out_mask, (time.perf_counter() - start) * 1e3)
