"""``eyeinhand detect IMAGE... [--params FILE.yaml] [--json] [--save-overlay DIR]``: fruit features of image files.

``--params`` takes a YAML of the shape of config/fruit_detection.yaml (what the node loads), merged
over it. With ``--json`` each image gives one JSON object on one line: found, cog_x, cog_y, size_px,
bbox [x, y, w, h], num_regions, image_width, image_height, time_ms (detection only, not reading the
file), detector, rejected (the regions the shape priors refused, with the reason) and image. An
unreadable image is one line on stderr; the others are still processed and the exit status is 1.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import cv2

from eyeinhand.camera.sources import BadFrame, read_image_file
from eyeinhand.detection import registry
from eyeinhand.detection.overlay import draw_overlay
from eyeinhand.errors import EyeInHandError, InputError


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("images", nargs="+", metavar="IMAGE", help="image files (png, jpg, ...)")
    parser.add_argument("--params", metavar="FILE.yaml", help="detection parameters, same shape as "
                        "config/fruit_detection.yaml (detector and detectors.<name>)")
    parser.add_argument("--json", action="store_true", help="one JSON object per image and line")
    parser.add_argument("--save-overlay", metavar="DIR", help="write <image stem>_overlay.png (Fig. 6/9 style) here")


def run(args: argparse.Namespace) -> int:
    detector = registry.from_config(registry.load_config(args.params))
    prepare = getattr(detector, "prepare", None)
    if callable(prepare):
        prepare()
    overlay_dir = Path(args.save_overlay) if args.save_overlay else None
    if overlay_dir is not None:
        try:
            overlay_dir.mkdir(parents=True, exist_ok=True)
        except OSError as err:
            raise EyeInHandError(f"cannot create {overlay_dir}: {err.strerror or err}") from None
    failures = 0
    for name in args.images:
        try:
            rgb = read_image_file(name)
            features = detector.detect(rgb, want_masks=overlay_dir is not None)
        except (BadFrame, InputError) as err:
            print(f"eyeinhand detect: {err}" if name in str(err) else f"eyeinhand detect: {name}: {err}",
                  file=sys.stderr)
            failures += 1
            continue
        if args.json:
            print(json.dumps({**features.as_dict(), "time_ms": round(features.time_ms, 3), "image": name}))
        elif features.found:
            x, y, w, h = features.bbox
            print(f"{name}: fruit at ({features.cog_x:.1f}, {features.cog_y:.1f}) px, {features.size_px} px, "
                  f"bbox x={x} y={y} w={w} h={h}, {features.num_regions} region(s), {features.time_ms:.2f} ms")
        else:
            refused = f"; refused: {'; '.join(features.rejected)}" if features.rejected else ""
            print(f"{name}: no fruit ({features.time_ms:.2f} ms){refused}")
        if overlay_dir is not None:
            out = overlay_dir / f"{Path(name).stem}_overlay.png"
            if not cv2.imwrite(str(out), cv2.cvtColor(draw_overlay(rgb, features), cv2.COLOR_RGB2BGR)):
                raise EyeInHandError(f"cannot write {out}")
    return 1 if failures else 0
