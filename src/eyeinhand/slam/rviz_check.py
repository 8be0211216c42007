"""Check an rviz screenshot (``make rviz-snapshot``): are the robot and the SLAM cloud drawn in the 3D view?

config/harvest.rviz paints the 3D view's background (16, 16, 48) and the cloud from magenta (dark
points) to white (bright points). The 3D view is found as the bounding box of background-coloured
pixels; inside it, cloud pixels are saturated magenta-to-white (R, B >= 235, G < 230) and robot
pixels are Baxter's red or grey links (not background, grid or cloud).

Run: python -m eyeinhand.slam.rviz_check FILE.png [--min-robot-px N] [--min-cloud-px N]
"""
from __future__ import annotations

import argparse
import json
import sys

import cv2
import numpy as np

BACKGROUND = (16, 16, 48)
GRID = (90, 90, 110)


def analyse(rgb: np.ndarray, background=BACKGROUND, tolerance: int = 4) -> dict:
    """Pixel counts of the robot and the cloud inside the 3D view of an (H, W, 3) RGB screenshot."""
    img = np.asarray(rgb).astype(np.int32)
    bg = np.all(np.abs(img - np.array(background)) <= tolerance, axis=2)
    if bg.sum() < 1000:
        return {"view_found": False, "robot_px": 0, "cloud_px": 0, "view_bbox": None}
    ys, xs = np.nonzero(bg)
    y0, y1 = np.percentile(ys, [0.5, 99.5]).astype(int)
    x0, x1 = np.percentile(xs, [0.5, 99.5]).astype(int)
    view = img[y0:y1 + 1, x0:x1 + 1]
    r, g, b = view[..., 0], view[..., 1], view[..., 2]
    cloud = (r >= 235) & (b >= 235) & (g < 230)
    grid = np.all(np.abs(view - np.array(GRID)) <= 25, axis=2)
    background_px = np.all(np.abs(view - np.array(background)) <= 12, axis=2)
    red = (r > 100) & (g < 80) & (b < 80) & (r > 2 * g)
    grey = (np.abs(r - g) < 14) & (np.abs(g - b) < 14) & (r > 24) & (r < 215)
    robot = (red | grey) & ~grid & ~background_px & ~cloud
    return {"view_found": True, "robot_px": int(robot.sum()), "cloud_px": int(cloud.sum()),
            "view_bbox": [int(x0), int(y0), int(x1), int(y1)]}


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description="check an rviz snapshot for robot and cloud pixels")
    parser.add_argument("png")
    parser.add_argument("--min-robot-px", type=int, default=500)
    parser.add_argument("--min-cloud-px", type=int, default=200)
    args = parser.parse_args(argv)
    bgr = cv2.imread(args.png, cv2.IMREAD_COLOR)
    if bgr is None:
        print(f"rviz_check: cannot read {args.png}", file=sys.stderr)
        return 2
    result = analyse(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB))
    ok = result["view_found"] and result["robot_px"] >= args.min_robot_px and result["cloud_px"] >= args.min_cloud_px
    result["ok"] = bool(ok)
    print(json.dumps(result))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
