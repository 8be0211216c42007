"""Check an rviz screenshot (``make rviz-snapshot``): is the SLAM cloud drawn where the plant projects, and the
world model's fruit where the fruit projects?

The expected regions come from projecting the scene (:mod:`eyeinhand.sim.scene`, :mod:`eyeinhand.sim.plant`:
stem, peduncles, leaves and fruits; the backdrop) through the 3D view's camera, which the rviz config
defines: an ``rviz/Orbit`` view in the fixed frame, eye at ``focal + distance * (cos yaw cos pitch,
sin yaw cos pitch, sin pitch)`` looking at the focal point with z up, and the vertical field of view of
rviz 1.14's Ogre camera (pi/4; that rviz has no field-of-view setting). The 3D view's place on the screen
is the Ogre render window's (``xwininfo``).

Pixel classes inside the 3D view: cloud pixels lie on the config's intensity colour ramp (magenta to white,
the white end left out: white is also the label text); fruit-marker pixels are the world model's orange
"seen" sphere (shaded, 80 % opaque); robot pixels are Baxter's red and grey links.

The verdict (:func:`verdict`): at least ``min_plant_px`` cloud pixels on the plant's region, at most
``max_elsewhere`` of all cloud pixels outside the plant and backdrop regions (both widened by the SLAM's
depth spread), at most ``max_off_message`` of them off the projection of the cloud message itself (when
given: rviz drew the cloud it was sent where the view model says), and the fruit marker over at least
``min_fruit_cover`` of the fruit where neither the robot nor the cloud hides it, and mostly there.

Run: python -m eyeinhand.slam.rviz_check FILE.png --rect X Y W H [--rviz CONFIG] [--scene SCENE]
"""
from __future__ import annotations

import argparse
import json
import math
import re
import sys
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import yaml

from eyeinhand.config import CONFIG_DIR
from eyeinhand.sim import plant as plant_geometry
from eyeinhand.sim.scene import Scene
from eyeinhand.world.model import FruitHypothesis
from eyeinhand.world.store import MapStore

RVIZ_CONFIG = CONFIG_DIR / "harvest.rviz"
FOV_Y_RAD = math.pi / 4      # Ogre's default vertical field of view, which rviz 1.14's views keep
GRID = (90, 90, 110)


def _rgb(text) -> tuple[int, int, int]:
    return tuple(int(v) for v in str(text).split(";"))


@dataclass(frozen=True)
class RvizView:
    """The 3D view of an rviz config: orbit camera, fixed frame, background and the cloud's colour ramp."""

    focal: np.ndarray
    distance: float
    yaw: float
    pitch: float
    near: float
    fixed_frame: str
    background: tuple
    cloud_min: tuple
    cloud_max: tuple

    @classmethod
    def load(cls, path: str | Path = RVIZ_CONFIG, cloud_topic: str = "/slam_pointcloud") -> RvizView:
        """Read an .rviz file; ValueError when its view is not an orbit in the fixed frame or it lacks the cloud."""
        data = yaml.safe_load(Path(path).read_text())
        manager = data["Visualization Manager"]
        fixed = manager["Global Options"]["Fixed Frame"]
        view = manager["Views"]["Current"]
        if view.get("Class") != "rviz/Orbit" or view.get("Target Frame") not in (fixed, "<Fixed Frame>"):
            raise ValueError(f"{path}: the current view must be rviz/Orbit with target frame {fixed}")
        clouds = [d for d in manager["Displays"]
                  if d.get("Class") == "rviz/PointCloud2" and d.get("Topic") == cloud_topic]
        if not clouds:
            raise ValueError(f"{path}: no PointCloud2 display of {cloud_topic}")
        focal = view["Focal Point"]
        return cls(np.array([focal["X"], focal["Y"], focal["Z"]], float), float(view["Distance"]), float(view["Yaw"]),
                   float(view["Pitch"]), float(view.get("Near Clip Distance", 0.01)), fixed,
                   _rgb(manager["Global Options"]["Background Color"]), _rgb(clouds[0]["Min Color"]),
                   _rgb(clouds[0]["Max Color"]))

    def eye(self) -> np.ndarray:
        c = math.cos(self.pitch)
        return self.focal + self.distance * np.array([math.cos(self.yaw) * c, math.sin(self.yaw) * c,
                                                      math.sin(self.pitch)])

    def project(self, points, width: int, height: int) -> tuple[np.ndarray, np.ndarray]:
        """(N, 3) points in the fixed frame -> (N, 2) pixel coordinates in a width x height view, and in-front flags."""
        eye = self.eye()
        forward = self.focal - eye
        forward /= np.linalg.norm(forward)
        right = np.cross(forward, [0.0, 0.0, 1.0])
        right /= np.linalg.norm(right)
        up = np.cross(right, forward)
        rel = np.asarray(points, float).reshape(-1, 3) - eye
        x, y, z = rel @ right, rel @ up, rel @ forward
        front = z > self.near
        f = 0.5 * height / math.tan(0.5 * FOV_Y_RAD)
        zs = np.where(front, z, 1.0)
        return np.stack([0.5 * width + f * x / zs, 0.5 * height - f * y / zs], axis=1), front


def _fill_triangles(mask: np.ndarray, view: RvizView, vertices: np.ndarray, triangles: np.ndarray) -> None:
    h, w = mask.shape
    uv, front = view.project(vertices, w, h)
    keep = front[triangles].all(axis=1)
    polys = np.rint(uv[triangles[keep]] * 16).astype(np.int32)   # 4 fractional bits
    if len(polys):
        cv2.fillPoly(mask, list(polys), 255, lineType=cv2.LINE_8, shift=4)


def _draw_segment(mask: np.ndarray, view: RvizView, a, b, radius_m: float) -> None:
    h, w = mask.shape
    pts = np.linspace(np.asarray(a, float), np.asarray(b, float), 40)
    uv, front = view.project(pts, w, h)
    depth = np.linalg.norm(pts - view.eye(), axis=1)
    f = 0.5 * h / math.tan(0.5 * FOV_Y_RAD)
    for i in range(len(pts) - 1):
        if front[i] and front[i + 1]:
            thickness = max(1, int(round(2 * radius_m * f / depth[i])))
            cv2.line(mask, tuple(np.rint(uv[i]).astype(int)), tuple(np.rint(uv[i + 1]).astype(int)), 255, thickness)


def scene_regions(scene: Scene, view: RvizView, width: int, height: int) -> dict[str, np.ndarray]:
    """Boolean (height, width) masks of the view: ``plant`` (stem, peduncles, leaves, fruits), ``backdrop``,
    and one ``fruit<i>`` per fruit."""
    masks = {"plant": np.zeros((height, width), np.uint8), "backdrop": np.zeros((height, width), np.uint8)}
    p = scene.plant
    foot = np.asarray(p.position, float)
    _draw_segment(masks["plant"], view, [*foot[:2], min(foot[2], scene.floor_z_m)],
                  foot + [0, 0, p.stem_height_m], p.stem_radius_m)
    for leaf in scene.leaves:
        mesh, start, base = plant_geometry.leaf_blade(p, leaf)
        _fill_triangles(masks["plant"], view, mesh.vertices, mesh.indices)
        _draw_segment(masks["plant"], view, start, base, 0.0015)
    for occ in scene.occluders:
        mesh, start, base = plant_geometry.occluder_blade(p, scene.fruits[occ.fruit], occ)
        _fill_triangles(masks["plant"], view, mesh.vertices, mesh.indices)
        _draw_segment(masks["plant"], view, start, base, 0.0015)
    for i, fruit in enumerate(scene.fruits):
        mesh = plant_geometry.pepper(fruit)
        one = np.zeros((height, width), np.uint8)
        _fill_triangles(one, view, mesh.vertices + np.asarray(fruit.position), mesh.indices)
        masks[f"fruit{i}"] = one
        masks["plant"] |= one
        if fruit.peduncle:
            top = plant_geometry.pepper_top(fruit)
            _draw_segment(masks["plant"], view, top, plant_geometry.stem_point_towards(p, top), 0.006)
    if scene.backdrop:
        # its face towards the plant as a fine grid, so that the part in front of the eye still projects
        centre, yaw = plant_geometry.backdrop_box(p, scene.floor_z_m)
        normal, side = np.array([math.cos(yaw), math.sin(yaw), 0.0]), np.array([-math.sin(yaw), math.cos(yaw), 0.0])
        hx, hy, hz = plant_geometry.BACKDROP_HALF_EXTENTS_M
        n = 32
        s_, t_ = np.meshgrid(np.linspace(-hy, hy, n + 1), np.linspace(-hz, hz, n + 1), indexing="ij")
        grid = centre - hx * normal + s_[..., None] * side + t_[..., None] * np.array([0.0, 0.0, 1.0])
        idx = np.arange((n + 1) ** 2).reshape(n + 1, n + 1)
        a, b, c, d = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
        tris = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])
        _fill_triangles(masks["backdrop"], view, grid.reshape(-1, 3), tris)
    return {name: m > 0 for name, m in masks.items()}


def classify(rgb: np.ndarray, view: RvizView) -> dict[str, np.ndarray]:
    """Boolean masks of cloud, fruit-marker and robot pixels of an (H, W, 3) RGB crop of the 3D view."""
    img = np.asarray(rgb).astype(np.int32)
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    lo, hi = np.array(view.cloud_min, float), np.array(view.cloud_max, float)
    span = hi - lo
    t = np.clip(((img - lo) @ span) / float(span @ span), 0.0, 1.0)
    off = np.linalg.norm(img - (lo + t[..., None] * span), axis=2)
    cloud = (off < 25) & (np.linalg.norm(img - hi, axis=2) > 40)
    orange = (r > 60) & (r < 240) & (b < 0.3 * r + 12) & (g > 0.38 * r) & (g < 0.62 * r)   # not the unlit path
    background = np.all(np.abs(img - np.array(view.background)) <= 12, axis=2)
    grid = np.all(np.abs(img - np.array(GRID)) <= 25, axis=2)
    red = (r > 100) & (g < 80) & (b < 80) & (r > 2 * g)
    grey = (np.abs(r - g) < 14) & (np.abs(g - b) < 14) & (r < 215)
    robot = (red | grey) & ~grid & ~background & ~cloud
    return {"cloud": cloud, "fruit_marker": orange & ~cloud, "robot": robot}


def _dilate(mask: np.ndarray, px: int) -> np.ndarray:
    if px <= 0:
        return mask
    kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * px + 1, 2 * px + 1))
    return cv2.dilate(mask.astype(np.uint8), kernel) > 0


def cloud_mask(points, view: RvizView, width: int, height: int, radius_px: int = 3) -> np.ndarray:
    """Where the cloud ``points`` (N, 3, fixed frame) should be drawn: each point's pixel, ``radius_px`` around."""
    uv, front = view.project(points, width, height)
    uv = np.rint(uv[front]).astype(int)
    inside = (uv[:, 0] >= 0) & (uv[:, 0] < width) & (uv[:, 1] >= 0) & (uv[:, 1] < height)
    mask = np.zeros((height, width), bool)
    mask[uv[inside, 1], uv[inside, 0]] = True
    return _dilate(mask, radius_px)


def analyse(crop: np.ndarray, view: RvizView, regions: dict[str, np.ndarray], target: int = 0,
            tolerance_px: int = 16, drawn_cloud: np.ndarray | None = None) -> dict:
    """Counts of the check on the 3D view's RGB ``crop`` against ``scene_regions`` (same size); see verdict().

    ``tolerance_px`` widens the plant and backdrop regions (16 px: 3 cm at the plant from the default view,
    the SLAM's depth spread); ``drawn_cloud``, a cloud_mask() of the cloud message rviz was sent, adds the
    cloud pixels rviz drew off its own message's projection."""
    px = classify(crop, view)
    cloud = px["cloud"]
    plant = _dilate(regions["plant"], tolerance_px)
    scene = plant | _dilate(regions["backdrop"], tolerance_px)
    fruit = regions[f"fruit{target}"]
    visible_fruit = fruit & ~px["robot"] & ~cloud
    counts = {"cloud_px": int(cloud.sum()), "cloud_on_plant_px": int((cloud & plant).sum()),
              "cloud_on_backdrop_px": int((cloud & scene & ~plant).sum()),
              "cloud_elsewhere_px": int((cloud & ~scene).sum()),
              "plant_region_px": int(regions["plant"].sum()), "fruit_region_px": int(fruit.sum()),
              "fruit_visible_px": int(visible_fruit.sum()),
              "fruit_marker_px": int((px["fruit_marker"] & visible_fruit).sum()),
              "fruit_marker_elsewhere_px": int((px["fruit_marker"] & ~fruit).sum()),
              "robot_px": int(px["robot"].sum())}
    if drawn_cloud is not None:
        counts["cloud_off_message_px"] = int((cloud & ~drawn_cloud).sum())
    return counts


def verdict(counts: dict, min_plant_px: int = 200, max_elsewhere: float = 0.10, min_fruit_cover: float = 0.5,
            min_fruit_visible_px: int = 30, max_off_message: float = 0.10) -> list[str]:
    """What is wrong with the counts of analyse(), one line each; empty when the snapshot passes."""
    wrong = []
    n = counts["cloud_px"]
    if counts["cloud_on_plant_px"] < min_plant_px:
        wrong.append(f"{counts['cloud_on_plant_px']} cloud pixels on the plant's region (< {min_plant_px})")
    if n and counts["cloud_elsewhere_px"] > max_elsewhere * n:
        wrong.append(f"{counts['cloud_elsewhere_px']} of {n} cloud pixels outside the plant and backdrop regions "
                     f"(> {max_elsewhere:.0%})")
    if n and counts.get("cloud_off_message_px", 0) > max_off_message * n:
        wrong.append(f"{counts['cloud_off_message_px']} of {n} cloud pixels off the projection of the cloud message "
                     f"(> {max_off_message:.0%})")
    marker = counts["fruit_marker_px"]
    if counts["fruit_visible_px"] < min_fruit_visible_px:
        wrong.append(f"the fruit's disc is hidden ({counts['fruit_visible_px']} px visible)")
    elif marker < min_fruit_cover * counts["fruit_visible_px"]:
        wrong.append(f"the fruit marker covers {marker} of the fruit's {counts['fruit_visible_px']} "
                     f"visible px (< {min_fruit_cover:.0%})")
    elif counts["fruit_marker_elsewhere_px"] > marker:
        wrong.append(f"more fruit-marker pixels outside the fruit ({counts['fruit_marker_elsewhere_px']}) than on it")
    return wrong


_OGRE_WINDOW = re.compile(r"0x[0-9a-f]+ \(has no name\): \(\)\s+(\d+)x(\d+)\+-?\d+\+-?\d+\s+\+(-?\d+)\+(-?\d+)")


def render_rect_from_xwininfo(tree: str) -> tuple[int, int, int, int] | None:
    """(x, y, w, h) on the screen of the largest unnamed window (Ogre's render windows are unnamed
    children of rviz's) in ``xwininfo -root -tree`` output, or None."""
    best = None
    for m in _OGRE_WINDOW.finditer(tree):
        w, h, x, y = (int(v) for v in m.groups())
        if w * h > 1 and (best is None or w * h > best[2] * best[3]):
            best = (x, y, w, h)
    return best


def overlay(crop: np.ndarray, regions: dict[str, np.ndarray], target: int = 0) -> np.ndarray:
    """The crop with the plant's (green), backdrop's (blue) and target fruit's (yellow) outlines, for people."""
    out = np.ascontiguousarray(crop.copy())
    for name, colour in (("backdrop", (80, 140, 255)), ("plant", (0, 255, 0)), (f"fruit{target}", (255, 255, 0))):
        contours, _ = cv2.findContours(regions[name].astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        cv2.drawContours(out, contours, -1, colour, 1)
    return out


def check_file(png: str, rviz: str | Path, scene_path: str | Path | None, rect) -> tuple[dict, list[str]]:
    """analyse() and verdict() of a screenshot file whose 3D view is at ``rect`` (x, y, w, h)."""
    bgr = cv2.imread(str(png), cv2.IMREAD_COLOR)
    if bgr is None:
        raise ValueError(f"cannot read {png}")
    rgb = cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)
    view = RvizView.load(rviz)
    x, y, w, h = rect
    scene = Scene.load(scene_path)
    counts = analyse(rgb[y:y + h, x:x + w], view, scene_regions(scene, view, w, h), scene.target_index)
    counts["view_rect"] = [x, y, w, h]
    return counts, verdict(counts)


def store_scene_map(path: str | Path, scene: Scene, plant_id: str) -> None:
    """Write the scene's target fruit, as a "seen" hypothesis at its true position, into a world map file:
    what a first visit would have left for the world_model node to load and draw."""
    fruit = scene.fruits[scene.target_index]
    hypothesis = FruitHypothesis(0, np.asarray(fruit.position, float), np.eye(3) * 1e-6, 0.5 * fruit.diameter_m,
                                 "ripe" if fruit.kind == "red" else "unripe", 1, ())
    with MapStore(path) as store:
        store.save(plant_id, [hypothesis], [], 0.0)


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description="check an rviz snapshot: the SLAM cloud on the plant's projection")
    parser.add_argument("png")
    parser.add_argument("--rviz", default=str(RVIZ_CONFIG), help="the rviz config the snapshot was taken with")
    parser.add_argument("--scene", default=None, help="the scene YAML that was simulated (default scene)")
    parser.add_argument("--rect", type=int, nargs=4, metavar=("X", "Y", "W", "H"), required=True,
                        help="the 3D view on the screen (xwininfo -root -tree: the largest unnamed window)")
    args = parser.parse_args(argv)
    try:
        counts, wrong = check_file(args.png, args.rviz, args.scene, args.rect)
    except (OSError, ValueError, KeyError) as err:
        print(f"rviz_check: {err}", file=sys.stderr)
        return 2
    counts["ok"] = not wrong
    counts["wrong"] = wrong
    print(json.dumps(counts))
    return 0 if not wrong else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
