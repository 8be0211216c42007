"""Target tracking for the servo: is this frame's region still the fruit the servo follows?

The detector reports the largest region of each image. When the fruit the servo follows turns dim,
leaves the view or hides behind a leaf, the largest region can become another object: the wooden
stem, a peduncle, another fruit. Between two frames (50 ms at 20 Hz) the followed fruit moves by a
small part of its own size in the image and its area changes by a few per cent, even when the
camera closes in or the fruit is pushed; a region elsewhere or of another size is a jump to another
object. :func:`jump` names it; VisualServo treats such a frame like one without the fruit (the arm
holds, and a jump that lasts lost_timeout_s is the fruit lost: RecoverView), and RecoverView only
resumes on a region that matches the fruit last followed.
"""
from __future__ import annotations

import math

from eyeinhand.harvest.base import apparent_radius_px
from eyeinhand.harvest.ports import Features


def jump(reference: Features | None, features: Features, cfg: dict) -> str | None:
    """Why ``features`` is not the fruit of ``reference`` (the last frame accepted as it), or None when it is.

    A jump: the centre of gravity moved more than the larger of ``track_max_shift`` x the reference's
    apparent radius and ``track_min_shift_px``, or the area grew or shrank by more than the factor
    ``track_max_area_ratio``. None as well when tracking is off (``track_target``) or there is no
    reference yet (the first frame of a servo run is taken as the fruit).
    """
    if not cfg["track_target"] or reference is None or not reference.found or not features.found:
        return None
    radius = apparent_radius_px(reference.size_px, reference.bbox)
    allowed = max(cfg["track_max_shift"] * radius, cfg["track_min_shift_px"])
    shift = math.hypot(features.cog_x - reference.cog_x, features.cog_y - reference.cog_y)
    if shift > allowed:
        return (f"centre moved {shift:.0f} px from ({reference.cog_x:.0f}, {reference.cog_y:.0f}) to "
                f"({features.cog_x:.0f}, {features.cog_y:.0f}), more than {allowed:.0f} px")
    ratio = max(features.size_px, 1) / max(reference.size_px, 1)
    if max(ratio, 1.0 / ratio) > cfg["track_max_area_ratio"]:
        return (f"area changed from {reference.size_px} to {features.size_px} px (x{ratio:.2f}, beyond "
                f"x{cfg['track_max_area_ratio']:g} either way)")
    return None
