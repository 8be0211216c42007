"""``eyeinhand calibrate-gains IMAGE --roi x,y,w,h [--output FILE]``: colour gains from a grey reference.

Measures the mean R, G, B inside the ROI (pixels) of an image of a grey reference object and writes
the gains that make them equal (paper 2.1.2) as the YAML image_acquisition_node loads
(``gains_file``; default config/camera/gains.yaml).
"""
from __future__ import annotations

import argparse

from eyeinhand import config
from eyeinhand.camera.gains import estimate_gains, parse_roi, save_gains
from eyeinhand.camera.sources import read_image_file


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("image", metavar="IMAGE", help="image of a grey reference (as the camera delivers it)")
    parser.add_argument("--roi", required=True, metavar="x,y,w,h", help="region of the grey reference, px")
    parser.add_argument("--output", default=str(config.CONFIG_DIR / "camera" / "gains.yaml"),
                        help="gains YAML to write (default: %(default)s)")


def run(args: argparse.Namespace) -> int:
    roi = parse_roi(args.roi)
    rgb = read_image_file(args.image)
    gains = estimate_gains(rgb, roi)
    save_gains(gains, args.output, comment=f"from {args.image}, ROI {args.roi}")
    print(f"gains R {gains.gain_r:.4f} G {gains.gain_g:.4f} B {gains.gain_b:.4f} -> {args.output}")
    return 0
