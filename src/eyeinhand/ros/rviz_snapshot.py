"""`make rviz-snapshot`'s checker, against a running simulator, slam_bridge and rviz (tools/rviz_snapshot.sh).

It starts the world_model node on a map file holding the scene's target fruit (what a first visit leaves),
waits for the SLAM cloud to reach ``--min-points`` points, for rviz to subscribe to the cloud and to the
world model's markers, and for rviz's render window to be mapped; then it takes screenshots of the X
display until one passes :func:`eyeinhand.slam.rviz_check.verdict` (the cloud on the plant's projection and
nowhere else, drawn where the newest cloud message projects, the fruit marker on the fruit's), or the
deadline comes. Every wait has that one deadline.
Writes the last screenshot to ``--out``, the same with the expected regions outlined next to it
(``*_regions.png``), and one JSON line of counts; exit 0 when it passed, 1 when not, 2 on bad input.

    python -m eyeinhand.ros.rviz_snapshot --out out/rviz_snapshot.png [--scene FILE] [--timeout 240]
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import cv2
import numpy as np
import rosgraph
import rospy
from sensor_msgs.msg import PointCloud2

from eyeinhand.sim.scene import Scene
from eyeinhand.slam import rviz_check

POLL_S = 0.25   # period of asking the master, X or the screen for what is awaited, s


class Deadline:
    def __init__(self, seconds: float):
        self.end = time.monotonic() + seconds

    def wait_for(self, what: str, ready) -> None:
        """Poll ``ready()`` until true; SystemExit naming ``what`` at the deadline."""
        while not ready():
            if time.monotonic() > self.end:
                raise SystemExit(f"rviz-snapshot: timed out waiting for {what}")
            time.sleep(POLL_S)


def _rviz_subscribes(master: rosgraph.Master, topics: list[str]) -> bool:
    _, subscribers, _ = master.getSystemState()
    subs = {topic: nodes for topic, nodes in subscribers}
    return all(any("rviz" in node for node in subs.get(topic, [])) for topic in topics)


def cloud_points(msg: PointCloud2) -> np.ndarray:
    """(N, 3) float x, y, z of a PointCloud2 with float32 x, y, z fields (slam_bridge's)."""
    offsets = {f.name: f.offset for f in msg.fields}
    dtype = np.dtype({"names": ["x", "y", "z"], "formats": ["<f4"] * 3,
                      "offsets": [offsets["x"], offsets["y"], offsets["z"]], "itemsize": msg.point_step})
    rec = np.frombuffer(msg.data, dtype, count=msg.width * msg.height)
    return np.stack([rec["x"], rec["y"], rec["z"]], axis=1).astype(float)


def _render_rect():
    out = subprocess.run(["xwininfo", "-root", "-tree"], capture_output=True, text=True, timeout=10)
    return rviz_check.render_rect_from_xwininfo(out.stdout) if out.returncode == 0 else None


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description="screenshot rviz and check the SLAM cloud against the plant")
    parser.add_argument("--out", default="out/rviz_snapshot.png")
    parser.add_argument("--rviz", default=str(rviz_check.RVIZ_CONFIG), help="the config rviz runs with")
    parser.add_argument("--scene", default=None, help="the simulated scene YAML (default scene)")
    parser.add_argument("--timeout", type=float, default=240.0, help="one deadline for everything, s")
    parser.add_argument("--min-points", type=int, default=1500, help="cloud size before the first screenshot")
    args = parser.parse_args(argv)
    try:
        view = rviz_check.RvizView.load(args.rviz)
        scene = Scene.load(args.scene)
    except (OSError, ValueError, KeyError) as err:
        print(f"rviz-snapshot: {err}", file=sys.stderr)
        return 2
    deadline = Deadline(args.timeout)
    work = Path(tempfile.mkdtemp(prefix="rviz_snapshot_", dir=os.environ.get("EYEINHAND_RUN")))
    db = work / "world_map.sqlite"
    rviz_check.store_scene_map(db, scene, "default")
    world_model = subprocess.Popen(["rosrun", "eyeinhand", "world_model", f"_db_path:={db}", "_plant_id:=default",
                                    "_load_on_start:=true"], stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT)
    try:
        rospy.init_node("rviz_snapshot", anonymous=True, disable_signals=True)
        big_enough = threading.Event()
        latest: dict = {}

        def on_cloud(msg: PointCloud2) -> None:
            latest["cloud"] = msg
            if msg.width >= args.min_points:
                big_enough.set()

        rospy.Subscriber("/slam_pointcloud", PointCloud2, on_cloud, queue_size=1, buff_size=1 << 24)
        deadline.wait_for(f"a SLAM cloud of >= {args.min_points} points", big_enough.is_set)
        master = rosgraph.Master(rospy.get_name())
        deadline.wait_for("rviz to subscribe to /slam_pointcloud and /world_model/markers",
                          lambda: _rviz_subscribes(master, ["/slam_pointcloud", "/world_model/markers"]))
        found: dict = {}

        def window_mapped() -> bool:
            found["rect"] = _render_rect()
            return found["rect"] is not None

        deadline.wait_for("rviz's render window", window_mapped)
        x, y, w, h = found["rect"]
        regions = rviz_check.scene_regions(scene, view, w, h)
        shot = work / "screen.png"
        result: dict = {}

        def passes() -> bool:
            subprocess.run(["/usr/bin/import", "-window", "root", str(shot)], check=True, timeout=30)
            rgb = cv2.cvtColor(cv2.imread(str(shot), cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB)
            drawn = rviz_check.cloud_mask(cloud_points(latest["cloud"]), view, w, h)
            counts = rviz_check.analyse(rgb[y:y + h, x:x + w], view, regions, scene.target_index, drawn_cloud=drawn)
            result.update(counts, view_rect=[x, y, w, h], wrong=rviz_check.verdict(counts), rgb=rgb)
            return not result["wrong"]

        try:
            deadline.wait_for("a screenshot that passes", passes)
        except SystemExit as timed_out:
            if not result:
                raise
            print(timed_out, file=sys.stderr)
        rgb = result.pop("rgb")
        out = Path(args.out)
        out.parent.mkdir(parents=True, exist_ok=True)
        cv2.imwrite(str(out), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
        marked = rgb.copy()
        marked[y:y + h, x:x + w] = rviz_check.overlay(rgb[y:y + h, x:x + w], regions, scene.target_index)
        cv2.imwrite(str(out.with_name(out.stem + "_regions.png")), cv2.cvtColor(marked, cv2.COLOR_RGB2BGR))
        result["ok"] = not result["wrong"]
        print(json.dumps(result))
        return 0 if result["ok"] else 1
    finally:
        world_model.terminate()
        world_model.wait(10)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
