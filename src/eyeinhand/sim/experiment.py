"""The paper's experiment as scene files: 10 plant locations x 3 occlusion levels (section 3.2).

"The test crop was placed around 10 various locations, within an arc of around 0.5 m in front of the
robot", with the target fruit "just out of reach of the maximum robot arm stretch at 1.05 m", and the
occlusion varied by shaping the leaves. Here:

* the locations lie on a horizontal arc of radius ``FRUIT_RADIUS_M`` = 1.05 m around the right
  shoulder (joint s1), 0.5 m of arc long, centred on ``CENTRE_AZIMUTH_DEG`` (seen from the shoulder);
  the fruit height alternates 0.20 / 0.25 / 0.30 m in ``base``;
* the approach direction of each location is the horizontal ray from the shoulder through the fruit;
  ``robot_home`` is the gripper 0.40 m before the fruit on that ray, facing it (gripper x down), which
  our IK reaches; the gripper at the fruit centre with that orientation is out of reach (the arm's
  stretch along the ray ends 5-8 cm short of it);
* occlusion: ``low`` = generated leaves only, ``medium`` = one leaf partly covering the fruit from
  home, ``high`` = a broad leaf hanging ``HIGH_LEAF_DISTANCE_M`` in front of the fruit that hides it from
  home and from one side waypoint of the scan, while the other side waypoint (``scan_angles_deg`` of
  config/application_control.yaml) sees past its edge (the paper: "fully visible in one view and entirely
  occluded in another"). The open side alternates with the location. The leaf stands so far in front
  of the fruit because the arm brings the camera near enough to harvest only from within about 10
  degrees of the straight-on approach (``--views``): the parallax of a small sideways step must clear it.

``python -m eyeinhand.sim.experiment`` rewrites config/scenes/paper/*.yaml and prints, per scene, the
checks and the fruit's visible fraction from home and from the scan's side waypoints (rendered).
``python -m eyeinhand.sim.experiment --views LOCATION LEVEL`` prints :func:`view_table`: for approach
directions around the straight-on one, how much of the fruit a camera sees and how near the arm can
bring the camera (a harvest succeeds only with the camera within 0.105 m of the fruit centre).
"""
from __future__ import annotations

import math
import sys

import numpy as np
import yaml

from eyeinhand.config import CONFIG_DIR, load_yaml
from eyeinhand.geometry import matrix_to_quat, pose_matrix, rpy_matrix
from eyeinhand.harvest import geometry
from eyeinhand.sim.kinematics import Kinematics

FRUIT_RADIUS_M = 1.05
ARC_LENGTH_M = 0.5
CENTRE_AZIMUTH_DEG = -25.0
HOME_DISTANCE_M = 0.40
LOCATIONS = 10
LEVELS = ("low", "medium", "high")
OUT_DIR = CONFIG_DIR / "scenes" / "paper"
UNTUCK = (0.08, -1.0, 1.19, 1.94, -0.67, 1.03, 0.50)
HIGH_LEAF_DISTANCE_M = 0.25     # the high-occlusion leaf's centre, in front of the fruit
HIGH_LEAF_BEARING_DEG = 15.5    # ... turned this far from the straight-on ray: its edge just covers the
                                # fruit from home (visible fraction 0.00 at every location)


def shoulder(kin: Kinematics) -> np.ndarray:
    """Position of the right s1 joint (the shoulder pitch axis) in base."""
    return kin.fk(np.zeros(7), "right_lower_shoulder")[0]


def tip_T_camera(kin: Kinematics) -> np.ndarray:
    """The hand-eye transform: the camera's optical frame in the gripper (right_gripper) frame."""
    q0 = np.array(UNTUCK)
    return np.linalg.inv(kin.transform(q0, "right_gripper")) @ kin.transform(q0, "eih_camera_optical")


def gripper_quaternion(azimuth: float) -> np.ndarray:
    """Gripper facing the horizontal direction ``azimuth`` (rad), its x axis pointing down."""
    return matrix_to_quat(rpy_matrix(0.0, 0.0, azimuth) @ rpy_matrix(0.0, math.pi / 2, 0.0))


def location(kin: Kinematics, k: int) -> dict:
    s1 = shoulder(kin)
    span = ARC_LENGTH_M / FRUIT_RADIUS_M
    az = math.radians(CENTRE_AZIMUTH_DEG) + (k / (LOCATIONS - 1) - 0.5) * span
    d = np.array([math.cos(az), math.sin(az), 0.0])
    z = (0.20, 0.25, 0.30)[k % 3]
    fruit = np.array([s1[0], s1[1], z]) + FRUIT_RADIUS_M * d
    home = fruit - HOME_DISTANCE_M * d
    return {"azimuth": az, "direction": d, "fruit": fruit, "home": home, "quat": gripper_quaternion(az)}


def _r4(values) -> list:
    return [round(float(x), 4) for x in values]


def scene_dict(kin: Kinematics, k: int, level: str) -> dict:
    loc = location(kin, k)
    az_deg = math.degrees(loc["azimuth"])
    fruit, d = loc["fruit"], loc["direction"]
    stem = fruit + 0.065 * d
    side = np.array([-d[1], d[0], 0.0])
    green = stem + 0.05 * (0.3 * d + side * (1 if k % 2 else -1)) + np.array([0.0, 0.0, 0.22])
    towards_robot = az_deg + 180.0
    occluders = {
        "low": [],
        "medium": [{"fruit": 0, "bearing_deg": round(towards_robot + 42.0, 2), "distance_m": 0.08}],
        "high": [{"fruit": 0, "bearing_deg": round(towards_robot + HIGH_LEAF_BEARING_DEG * (1 if k % 2 else -1), 2),
                  "distance_m": HIGH_LEAF_DISTANCE_M, "length_m": 0.3, "width_m": 0.16}],
    }[level]
    return {
        "name": f"paper_loc{k + 1:02d}_{level}",
        "description": f"paper experiment, location {k + 1} of {LOCATIONS} (azimuth {az_deg:.1f} deg from the "
                       f"right shoulder), {level} occlusion",
        "seed": 100 * (k + 1) + LEVELS.index(level),
        "plant": {"position": _r4([stem[0], stem[1], -0.92]), "stem_height_m": 1.75},
        "fruits": [{"position": _r4(fruit), "diameter_m": 0.09, "height_m": 0.095, "target": True},
                   {"position": _r4(green), "diameter_m": 0.075, "kind": "green"}],
        "leaves": {"count": {"low": 8, "medium": 12, "high": 16}[level], "height_range_m": [0.9, 1.7],
                   "occluders": occluders},
        "lighting": {"direction": [-0.6, -0.3, 1.0], "ambient": 0.55, "diffuse": 0.55, "jitter": 0.08},
        "camera": {"noise_std": 0.01, "exposure_ms": 50.0},
        "robot_home": _r4([*loc["home"], *loc["quat"]]),
    }


def check(kin: Kinematics, k: int) -> dict:
    """IK facts of location ``k``: home reachable, fruit centre not, and how far the stretch falls short."""
    loc = location(kin, k)
    home = kin.ik(loc["home"], loc["quat"], current=np.array(UNTUCK))
    at_fruit = kin.ik(loc["fruit"], loc["quat"], current=np.array(UNTUCK))
    lo, hi = 0.0, HOME_DISTANCE_M      # largest reachable advance from home along the ray
    seed = home.q if home.valid else np.array(UNTUCK)
    for _ in range(12):
        mid = 0.5 * (lo + hi)
        res = kin.ik(loc["home"] + mid * loc["direction"], loc["quat"], current=seed)
        lo, hi = (mid, hi) if res.valid else (lo, mid)
    return {"home_reachable": home.valid, "fruit_reachable": at_fruit.valid, "short_of_fruit_m": HOME_DISTANCE_M - lo}


def main() -> int:
    from eyeinhand.sim.scene import Scene
    from eyeinhand.sim.simulator import Simulator

    kin = Kinematics.from_urdf()
    OUT_DIR.mkdir(parents=True, exist_ok=True)
    header = ("# Generated by `python -m eyeinhand.sim.experiment` (the paper's experiment, section 3.2);\n"
              "# edit the generator, not this file. Format: config/scenes/README.md.\n")
    for k in range(LOCATIONS):
        facts = check(kin, k)
        if not facts["home_reachable"] or facts["fruit_reachable"]:
            print(f"location {k + 1}: {facts}", file=sys.stderr)
            return 1
        for level in LEVELS:
            data = scene_dict(kin, k, level)
            path = OUT_DIR / f"loc{k + 1:02d}_{level}.yaml"
            path.write_text(header + yaml.safe_dump(data, sort_keys=False, default_flow_style=None, width=110))
            scene = Scene.load(path)
            sim = Simulator(scene, {"camera_noise_std": 0.0})
            try:
                fractions = {name: sim.visible_fraction(pose)[0] for name, pose in scan_views(kin, scene).items()}
            finally:
                sim.close()
            print(f"{path.name}: fruit {np.round(location(kin, k)['fruit'], 3).tolist()}, home reachable, fruit out "
                  f"of reach (stretch ends {facts['short_of_fruit_m'] * 100:.1f} cm short), visible fraction "
                  + ", ".join(f"{n} {f:.2f}" for n, f in fractions.items()))
    return 0


def scan_views(kin: Kinematics, scene) -> dict:
    """{label: camera pose} of the harvest scan's waypoints for ``scene`` (home from its ``robot_home``,
    angles from config/application_control.yaml), as ScanPlant computes them."""
    home = pose_matrix(scene.robot_home[:3], scene.robot_home[3:]) @ tip_T_camera(kin)
    stem = np.asarray(scene.plant.position[:2], float)
    angles = load_yaml(CONFIG_DIR / "application_control.yaml")["scan_angles_deg"]
    radius = float(np.linalg.norm(stem - home[:2, 3]))
    cameras = geometry.scan_camera_poses(stem, float(home[2, 3]), home[:2, 3], radius, angles)
    views = {}
    for entry, camera in zip(angles, cameras):
        frontal = not any(geometry.scan_angle_pair(entry))
        views["home" if frontal else f"scan {entry}"] = home if frontal else camera
    return views


VIEW_DISTANCE_M = 0.33                      # the scan views' distance to the fruit
REACH_DISTANCES_M = (0.08, 0.095, 0.105, 0.13, 0.16, 0.2, 0.25)


def view_table(k: int, level: str, azimuths=(-60, -45, -30, -15, 0, 15, 30, 45), elevations=(0, 15, 30, 45),
               distances=REACH_DISTANCES_M):
    """Rows (azimuth offset deg, elevation deg, visible fraction, nearest reach m or None) of location ``k``.

    The direction is measured at the fruit from the straight-on approach (the shoulder's ray through the
    fruit, turned round); the visible fraction is rendered from ``VIEW_DISTANCE_M``; the reach is the
    smallest of ``distances`` at which the camera, looking at the fruit centre from that direction,
    is reachable by the IK (seeded from the untucked arm and the solver's fallback seeds)."""
    from eyeinhand.sim.scene import Scene
    from eyeinhand.sim.simulator import Simulator

    kin = Kinematics.from_urdf()
    loc = location(kin, k)
    q0 = np.array(UNTUCK)
    cam_T_tip = np.linalg.inv(tip_T_camera(kin))
    sim = Simulator(Scene.load(OUT_DIR / f"loc{k + 1:02d}_{level}.yaml"), {"camera_noise_std": 0.0})
    rows = []
    try:
        for daz in azimuths:
            for el in elevations:
                a, e = math.radians(math.degrees(loc["azimuth"]) + 180.0 + daz), math.radians(el)
                d = np.array([math.cos(a) * math.cos(e), math.sin(a) * math.cos(e), math.sin(e)])
                visible = sim.visible_fraction(look_at(loc["fruit"] + VIEW_DISTANCE_M * d, loc["fruit"]))[0]
                reach = None
                for dist in distances:
                    tip = look_at(loc["fruit"] + dist * d, loc["fruit"]) @ cam_T_tip
                    if kin.ik(tip[:3, 3], matrix_to_quat(tip[:3, :3]), current=q0).valid:
                        reach = dist
                        break
                rows.append((daz, el, visible, reach))
    finally:
        sim.close()
    return rows


def look_at(eye, target) -> np.ndarray:
    """A camera pose (4x4, base frame, REP 103 optical axes) at ``eye`` looking at ``target``, image x level."""
    z = np.asarray(target, float) - eye
    z /= np.linalg.norm(z)
    x = np.cross(z, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    pose = np.eye(4)
    pose[:3, 0], pose[:3, 1], pose[:3, 2], pose[:3, 3] = x, np.cross(z, x), z, eye
    return pose


def print_views(location: str, level: str) -> int:
    location_number = int(location) if location.isdigit() else 0
    if not 1 <= location_number <= LOCATIONS or level not in LEVELS:
        print(f"--views: LOCATION in 1..{LOCATIONS} and LEVEL in {', '.join(LEVELS)}", file=sys.stderr)
        return 2
    print(f"loc{location_number:02d}_{level}: azimuth offset, elevation -> visible fraction from "
          f"{VIEW_DISTANCE_M} m / nearest reachable camera distance to the fruit centre (m)")
    for daz, el, visible, reach in view_table(location_number - 1, level):
        print(f"{daz:5.0f} {el:4.0f}  {visible:4.2f}  {reach if reach is not None else 'out of reach'}")
    return 0


if __name__ == "__main__":
    if len(sys.argv) == 4 and sys.argv[1] == "--views":
        sys.exit(print_views(sys.argv[2], sys.argv[3]))
    sys.exit(main())
