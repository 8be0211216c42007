"""``eyeinhand calibrate-camera IMAGES... --board COLSxROWS --square METRES [--output FILE]``.

Intrinsic calibration from many views of a chessboard plate (paper 3.3.2). COLSxROWS counts the
board's inner corners. Writes a camera_info YAML (ROS camera_calibration format) that
image_acquisition_node loads as ``camera_info_file``; prints fx, fy, cx, cy, the distortion and the
RMS reprojection error. Images in which the board is not found are listed and skipped.
"""
from __future__ import annotations

import argparse
import sys

from eyeinhand.camera.calibration import calibrate, parse_board
from eyeinhand.camera.model import save_camera_info
from eyeinhand.camera.sources import read_image_file
from eyeinhand.errors import InputError


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("images", nargs="+", metavar="IMAGE", help="views of the calibration board")
    parser.add_argument("--board", required=True, metavar="COLSxROWS", help="inner corners, e.g. 9x6")
    parser.add_argument("--square", required=True, type=float, metavar="METRES", help="side of one square, m")
    parser.add_argument("--output", default="camera_info.yaml", help="camera_info YAML to write (%(default)s)")
    parser.add_argument("--name", default="eih_camera", help="camera_name in the YAML (%(default)s)")


def run(args: argparse.Namespace) -> int:
    cols, rows = parse_board(args.board)
    if not args.square > 0:
        raise InputError(f"--square must be > 0 m, got {args.square}")
    views = [(name, read_image_file(name)) for name in args.images]
    result = calibrate(views, cols, rows, args.square, name=args.name)
    save_camera_info(result.camera, args.output)
    cam = result.camera
    if result.rejected:
        print(f"board not found in {len(result.rejected)} image(s): {', '.join(result.rejected)}", file=sys.stderr)
    print(f"{len(result.used)} views, RMS reprojection error {result.rms_px:.3f} px: fx {cam.fx:.2f} fy {cam.fy:.2f} "
          f"cx {cam.cx:.2f} cy {cam.cy:.2f} D {[round(v, 5) for v in cam.distortion]} -> {args.output}")
    return 0
