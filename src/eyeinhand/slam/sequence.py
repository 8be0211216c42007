"""TUM RGB-D style sequence folders: reading for slam-eval, writing for export-sequence.

A folder holds ``rgb.txt`` ("timestamp path" lines), ``groundtruth.txt`` (TUM trajectory
"timestamp tx ty tz qx qy qz qw", camera-to-world), optionally ``depth.txt`` with 16-bit PNG depth in
millimetres (factor 1000, 0 = no depth), and ``camera.yaml`` in the ROS camera_info YAML format.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import yaml

from eyeinhand.camera.model import PinholeCamera
from eyeinhand.config import load_yaml
from eyeinhand.errors import InputError
from eyeinhand.geometry import matrix_to_quat, pose_matrix

DEPTH_FACTOR = 1000.0  # PNG value per metre
MAX_ASSOCIATION_S = 0.02


def _read_list(path: Path, columns: int) -> list[list[str]]:
    try:
        lines = path.read_text().splitlines()
    except OSError as err:
        raise InputError(f"cannot read {path}: {err.strerror or err}") from None
    rows = []
    for number, line in enumerate(lines, 1):
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        parts = line.split()
        if len(parts) < columns:
            raise InputError(f"{path}:{number}: expected {columns} columns, got {len(parts)}")
        rows.append(parts[:columns])
    return rows


def read_trajectory(path: Path) -> tuple[np.ndarray, list[np.ndarray]]:
    """TUM trajectory -> (stamps (N,), camera-to-world 4x4 list)."""
    rows = _read_list(path, 8)
    try:
        values = np.array(rows, dtype=float)
    except ValueError:
        raise InputError(f"{path}: non-numeric values") from None
    if not np.isfinite(values).all():
        raise InputError(f"{path}: NaN or inf values")
    return values[:, 0], [pose_matrix(v[1:4], v[4:8]) for v in values]


def write_trajectory(path: Path, stamps, poses) -> None:
    with open(path, "w") as f:
        f.write("# timestamp tx ty tz qx qy qz qw (camera-to-world)\n")
        for stamp, pose in zip(stamps, poses):
            q = matrix_to_quat(pose[:3, :3])
            t = pose[:3, 3]
            f.write(f"{stamp:.6f} {t[0]:.7f} {t[1]:.7f} {t[2]:.7f} {q[0]:.7f} {q[1]:.7f} {q[2]:.7f} {q[3]:.7f}\n")


def _associate(stamps: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """Index into ``reference`` nearest to each stamp, -1 if farther than MAX_ASSOCIATION_S."""
    if len(reference) == 0:
        return np.full(len(stamps), -1)
    order = np.argsort(reference)
    ref = reference[order]
    pos = np.clip(np.searchsorted(ref, stamps), 1, len(ref) - 1) if len(ref) > 1 else np.zeros(len(stamps), int)
    if len(ref) > 1:
        left = ref[pos - 1]
        right = ref[pos]
        pos = np.where(np.abs(stamps - left) <= np.abs(stamps - right), pos - 1, pos)
    idx = order[pos]
    return np.where(np.abs(reference[idx] - stamps) <= MAX_ASSOCIATION_S, idx, -1)


@dataclass
class Sequence:
    """A loaded sequence: camera, per-frame rgb path, ground-truth pose and optional depth path."""

    root: Path
    camera: PinholeCamera
    stamps: np.ndarray
    rgb_paths: list[Path]
    poses_wc: list[np.ndarray | None]
    depth_paths: list[Path | None]

    @classmethod
    def load(cls, root: str | Path) -> Sequence:
        root = Path(root)
        if not root.is_dir():
            raise InputError(f"sequence folder {root} does not exist")
        for name in ("rgb.txt", "groundtruth.txt", "camera.yaml"):
            if not (root / name).is_file():
                raise InputError(f"{root}: missing {name} (need rgb.txt, groundtruth.txt, camera.yaml)")
        camera = PinholeCamera.from_yaml_dict(load_yaml(root / "camera.yaml"), str(root / "camera.yaml"))
        rgb = _read_list(root / "rgb.txt", 2)
        if not rgb:
            raise InputError(f"{root}/rgb.txt lists no images")
        stamps = np.array([float(r[0]) for r in rgb])
        gt_stamps, gt_poses = read_trajectory(root / "groundtruth.txt")
        gi = _associate(stamps, gt_stamps)
        poses = [gt_poses[i] if i >= 0 else None for i in gi]
        depth_paths: list[Path | None] = [None] * len(stamps)
        if (root / "depth.txt").is_file():
            depth = _read_list(root / "depth.txt", 2)
            dstamps = np.array([float(r[0]) for r in depth])
            di = _associate(stamps, dstamps)
            depth_paths = [root / depth[i][1] if i >= 0 else None for i in di]
        return cls(root, camera, stamps, [root / r[1] for r in rgb], poses, depth_paths)

    def rgb(self, i: int) -> np.ndarray:
        image = cv2.imread(str(self.rgb_paths[i]), cv2.IMREAD_COLOR)
        if image is None:
            raise InputError(f"cannot read image {self.rgb_paths[i]}")
        return cv2.cvtColor(image, cv2.COLOR_BGR2RGB)

    def depth_m(self, i: int) -> np.ndarray | None:
        path = self.depth_paths[i]
        if path is None:
            return None
        image = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
        if image is None or image.dtype != np.uint16:
            raise InputError(f"{path}: depth must be a 16-bit PNG")
        return image.astype(np.float32) / DEPTH_FACTOR


class SequenceWriter:
    """Write a TUM-style folder frame by frame."""

    def __init__(self, root: str | Path, camera: PinholeCamera):
        self.root = Path(root)
        (self.root / "rgb").mkdir(parents=True, exist_ok=True)
        (self.root / "depth").mkdir(exist_ok=True)
        self.camera = camera
        with open(self.root / "camera.yaml", "w") as f:
            yaml.safe_dump(camera.to_yaml_dict(), f, sort_keys=False)
        self.stamps: list[float] = []
        self.poses: list[np.ndarray] = []
        self.depth_lines: list[str] = []

    def add(self, stamp: float, rgb: np.ndarray, pose_wc: np.ndarray, depth_m: np.ndarray | None = None) -> None:
        name = f"{stamp:.6f}.png"
        if rgb.ndim == 2:
            cv2.imwrite(str(self.root / "rgb" / name), np.clip(rgb, 0, 255).astype(np.uint8))
        else:
            cv2.imwrite(str(self.root / "rgb" / name), cv2.cvtColor(np.ascontiguousarray(rgb[:, :, :3]),
                                                                     cv2.COLOR_RGB2BGR))
        if depth_m is not None:
            mm = np.where(np.isfinite(depth_m) & (depth_m > 0), np.rint(depth_m * DEPTH_FACTOR), 0)
            cv2.imwrite(str(self.root / "depth" / name), np.clip(mm, 0, 65535).astype(np.uint16))
            self.depth_lines.append(f"{stamp:.6f} depth/{name}")
        self.stamps.append(stamp)
        self.poses.append(np.asarray(pose_wc, float))

    def close(self) -> None:
        with open(self.root / "rgb.txt", "w") as f:
            f.write("# timestamp filename\n")
            f.writelines(f"{s:.6f} rgb/{s:.6f}.png\n" for s in self.stamps)
        if self.depth_lines:
            with open(self.root / "depth.txt", "w") as f:
                f.write("# timestamp filename (16-bit PNG, mm)\n")
                f.writelines(line + "\n" for line in self.depth_lines)
        write_trajectory(self.root / "groundtruth.txt", self.stamps, self.poses)
