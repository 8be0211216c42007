"""Fruit detection (paper section 3.3.3): colour segmentation, opening, largest region -> features.

ROS-free and directly callable on a numpy RGB image::

    from eyeinhand.detection import detect
    features = detect(rgb)                  # the default detector of config/fruit_detection.yaml
    features.found, features.cog_x, features.cog_y, features.size_px, features.bbox

``detect(rgb, want_masks=True)`` also returns the chosen region's mask (``features.mask``).
``registry.create(name, params)`` builds any detector by name.
"""
from __future__ import annotations

import numpy as np

from eyeinhand.detection.blob import BlobFeatures
from eyeinhand.detection.registry import available, create, from_config, load_config

__all__ = ["BlobFeatures", "available", "create", "default_detector", "detect", "from_config", "load_config"]

_DEFAULT = None


def default_detector():
    """The detector config/fruit_detection.yaml names (built once per process)."""
    global _DEFAULT
    if _DEFAULT is None:
        _DEFAULT = from_config(load_config())
        prepare = getattr(_DEFAULT, "prepare", None)
        if callable(prepare):
            prepare()
    return _DEFAULT


def detect(rgb: np.ndarray, want_masks: bool = False, detector=None) -> BlobFeatures:
    """Features of the largest fruit region in an (H, W, 3) uint8 RGB image (InputError if unusable)."""
    return (detector or default_detector()).detect(rgb, want_masks=want_masks)
