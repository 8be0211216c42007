"""The segmentation overlay of the paper's Fig. 6/9: the mask and the chosen region drawn on the image."""
from __future__ import annotations

import cv2
import numpy as np

from eyeinhand.detection.blob import BlobFeatures, check_rgb

MASK_RGB = (255, 0, 255)      # every region left after the opening (magenta tint)
REGION_RGB = (0, 255, 255)    # outline and box of the chosen, largest region (cyan)
COG_RGB = (255, 255, 0)       # centre of gravity (yellow cross)


def draw_overlay(rgb: np.ndarray, features: BlobFeatures) -> np.ndarray:
    """(H, W, 3) uint8 RGB copy of ``rgb`` with the segmentation tinted, the chosen region outlined and
    boxed and its centre of gravity marked. ``features`` must carry masks (``detect(..., want_masks=True)``).
    """
    out = check_rgb(rgb).copy()
    if features.segmentation is not None and features.segmentation.any():
        tint = np.array(MASK_RGB, np.float32)
        region = features.segmentation
        out[region] = (0.45 * out[region] + 0.55 * tint).astype(np.uint8)
    if features.found:
        if features.mask is not None:
            contours, _ = cv2.findContours(features.mask.astype(np.uint8), cv2.RETR_EXTERNAL,
                                           cv2.CHAIN_APPROX_SIMPLE)
            cv2.drawContours(out, contours, -1, REGION_RGB, 2)
        x, y, w, h = features.bbox
        cv2.rectangle(out, (x, y), (x + w - 1, y + h - 1), REGION_RGB, 1)
        centre = (int(round(features.cog_x)), int(round(features.cog_y)))
        cv2.drawMarker(out, centre, COG_RGB, cv2.MARKER_CROSS, 15, 2)
    label = (f"{features.detector}: size {features.size_px} px, cog ({features.cog_x:.1f}, {features.cog_y:.1f})"
             if features.found else f"{features.detector}: no fruit")
    cv2.putText(out, label, (8, 20), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (255, 255, 255), 1, cv2.LINE_AA)
    return out
