"""Whole plants from a seed: the fruits of a scene's ``generate`` section (config/scenes/README.md).

:func:`generate_fruits` places 3 to 8 (``count``) fruits around the stem, ripe and unripe, some in
clusters of two or three touching fruits, optionally one behind the stem (the stem lies between the
robot and the fruit), and marks unripe fruits that ripen by a later visit (``ripens_at_visit``). The
same seed gives the same plant; the leaves keep their own generator (scene.py).

Azimuths are about the stem from +x (180 = the side facing the robot), heights are fruit centres in
base, m. Fruits do not overlap (touching ones in a cluster are apart by the sum of their radii) and
keep clear of the stem.
"""
from __future__ import annotations

import math

import numpy as np

# the generator's fields: name -> (default, low, high); pairs are [min, max] ranges
GENERATE_DEFAULTS = {
    "count": ((3, 8), 1, 12),                    # fruits per plant [min, max]
    "ripe_fraction": (0.6, 0.0, 1.0),            # chance that a fruit is ripe
    "cluster_probability": (0.35, 0.0, 1.0),     # chance that a placement is a cluster of 2-3 touching fruits
    "behind_stem_probability": (0.3, 0.0, 1.0),  # chance that the plant has one fruit behind the stem
    "ripen_probability": (0.5, 0.0, 1.0),        # chance that an unripe fruit is ripe by the next visit
    "radius_range_m": ((0.07, 0.11), 0.02, 0.4),     # horizontal distance of a fruit centre from the stem, m
    "height_range_m": ((0.13, 0.36), -0.9, 2.0),     # fruit centre heights in base, m
    "azimuth_range_deg": ((140.0, 220.0), 0.0, 360.0),  # around the stem (180 = towards the robot), deg
    "diameter_range_m": ((0.075, 0.095), 0.04, 0.14),   # fruit diameters, m
}
STEM_CLEARANCE_M = 0.012  # a fruit's surface keeps this far from the stem's surface, m
GAP_M = 0.01              # fruits of different placements keep this far apart (surface to surface), m
TOUCH = 0.99              # fruits of one cluster: centres apart by this fraction of the sum of their radii


def generate_fruits(settings: dict, seed: int, stem_xy, stem_radius_m: float) -> list[dict]:
    """The fruit entries (scene ``fruits`` format, with ``ripens_at_visit`` where set) of a seeded plant."""
    rng = np.random.default_rng([seed, 14])  # its own stream: the leaves use the seed itself
    low_n, high_n = settings["count"]
    count = int(rng.integers(int(low_n), int(high_n) + 1))
    stem_xy = np.asarray(stem_xy, float)[:2]
    placed: list[tuple[np.ndarray, float]] = []  # (centre, radius)

    def free(centre, radius, cluster=()) -> bool:
        """Clear of the stem and of every placed fruit; the fruits of ``cluster`` (its own) may touch it."""
        if np.linalg.norm(centre[:2] - stem_xy) < radius + stem_radius_m + STEM_CLEARANCE_M:
            return False
        others = [(c, r, GAP_M) for c, r in placed] + [(c, r, -0.002) for c, r in cluster]
        return all(np.linalg.norm(centre - c) >= radius + r + gap for c, r, gap in others)

    def point(azimuth_deg, radius_m, height_m):
        a = math.radians(azimuth_deg)
        return np.array([stem_xy[0] + radius_m * math.cos(a), stem_xy[1] + radius_m * math.sin(a), height_m])

    def diameter():
        return float(rng.uniform(*settings["diameter_range_m"]))

    if rng.uniform() < settings["behind_stem_probability"] and count >= 2:
        d = diameter()
        centre = point(float(rng.uniform(-12.0, 12.0)), 0.5 * d + stem_radius_m + 0.02,
                       float(rng.uniform(*settings["height_range_m"])))
        placed.append((centre, 0.5 * d))
    tries = 0
    while len(placed) < count and tries < 500:
        tries += 1
        size = 1
        if count - len(placed) >= 2 and rng.uniform() < settings["cluster_probability"]:
            size = int(min(count - len(placed), rng.integers(2, 4)))
        d = diameter()
        first = point(float(rng.uniform(*settings["azimuth_range_deg"])),
                      float(rng.uniform(*settings["radius_range_m"])), float(rng.uniform(*settings["height_range_m"])))
        if not free(first, 0.5 * d):
            continue
        members = [(first, 0.5 * d)]
        ok = True
        for _ in range(size - 1):
            d2 = diameter()
            prev, r_prev = members[-1]
            # touching: beside (around the stem) or below the previous fruit
            outward = prev[:2] - stem_xy
            tangent = np.array([-outward[1], outward[0]]) / max(np.linalg.norm(outward), 1e-9)
            turn = float(rng.uniform(-0.6, 0.6))
            side = rng.choice([-1.0, 1.0])
            direction = np.array([*(side * tangent * math.cos(turn)), math.sin(turn)])
            centre = prev + TOUCH * (r_prev + 0.5 * d2) * direction / np.linalg.norm(direction)
            if not free(centre, 0.5 * d2, members):
                ok = False
                break
            members.append((centre, 0.5 * d2))
        if not ok:
            continue
        placed.extend(members)
    fruits = []
    for centre, radius in placed:
        ripe = bool(rng.uniform() < settings["ripe_fraction"])
        entry = {"position": [round(float(v), 4) for v in centre], "diameter_m": round(2.0 * radius, 4),
                 "kind": "red" if ripe else "green", "lobes": int(rng.integers(3, 5))}
        if not ripe and rng.uniform() < settings["ripen_probability"]:
            entry["ripens_at_visit"] = 2
        fruits.append(entry)
    if not any(f["kind"] == "red" for f in fruits):
        fruits[-1]["kind"] = "red"
        fruits[-1].pop("ripens_at_visit", None)
    return fruits
