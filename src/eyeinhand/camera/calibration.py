"""Intrinsic camera calibration from images of a chessboard plate (paper 3.3.2), and board rendering.

The paper calibrated with Halcon from 100 images of a calibration plate. Here OpenCV does the same
job: chessboard corners (``findChessboardCorners`` + ``cornerSubPix``, falling back to
``findChessboardCornersSB``), then ``calibrateCamera`` (plumb_bob: k1 k2 p1 p2 k3). ``--board COLSxROWS`` counts
*inner* corners, as OpenCV does (a 10x7-square board has 9x6 inner corners).
:func:`render_board_view` draws what an ideal pinhole camera sees of such a board, for tests.
"""
from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field

import cv2
import numpy as np

from eyeinhand.camera.model import PinholeCamera
from eyeinhand.errors import InputError


def parse_board(text: str) -> tuple[int, int]:
    """'COLSxROWS' (inner corners) -> (cols, rows); InputError otherwise."""
    try:
        cols, rows = (int(v) for v in text.lower().split("x"))
    except ValueError:
        cols = rows = 0
    if cols < 2 or rows < 2:
        raise InputError(f"board must be COLSxROWS inner corners, both >= 2 (e.g. 9x6), got {text!r}")
    return cols, rows


def board_points(cols: int, rows: int, square_m: float) -> np.ndarray:
    """Inner corners on the board plane, (cols * rows, 3) float32 metres, row by row."""
    grid = np.mgrid[0:cols, 0:rows].T.reshape(-1, 2).astype(np.float32) * square_m
    return np.hstack([grid, np.zeros((grid.shape[0], 1), np.float32)])


def find_corners(image: np.ndarray, cols: int, rows: int) -> np.ndarray | None:
    """Sub-pixel inner corners (cols * rows, 1, 2) float32 of a board image, or None if not found."""
    gray = image if image.ndim == 2 else cv2.cvtColor(image, cv2.COLOR_RGB2GRAY)
    if gray.dtype != np.uint8:
        raise InputError(f"calibration images must be 8-bit, got {gray.dtype}")
    found, corners = cv2.findChessboardCorners(gray, (cols, rows),
                                               flags=cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE)
    if found:
        criteria = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 50, 1e-3)
        return cv2.cornerSubPix(gray, corners, (5, 5), (-1, -1), criteria)
    # the sector-based detector copes better with blur and strong perspective, at ~100x the cost
    found, corners = cv2.findChessboardCornersSB(gray, (cols, rows), flags=cv2.CALIB_CB_ACCURACY)
    return corners.astype(np.float32) if found else None


@dataclass
class CalibrationResult:
    camera: PinholeCamera
    rms_px: float                      # RMS reprojection error over all used corners, px
    used: list[str] = field(default_factory=list)      # names of the images the board was found in
    rejected: list[str] = field(default_factory=list)  # names of the images it was not found in


def calibrate(images: Iterable[tuple[str, np.ndarray]], cols: int, rows: int, square_m: float,
              name: str = "camera", min_views: int = 3) -> CalibrationResult:
    """Calibrate from (name, image) pairs of one size; InputError if too few views show the board."""
    if square_m <= 0:
        raise InputError(f"square size must be > 0 m, got {square_m}")
    object_points, image_points, used, rejected = [], [], [], []
    size = None
    template = board_points(cols, rows, square_m)
    for label, image in images:
        this_size = (image.shape[1], image.shape[0])
        if size is not None and this_size != size:
            raise InputError(f"{label}: image is {this_size[0]}x{this_size[1]}, the others are {size[0]}x{size[1]}")
        size = this_size
        corners = find_corners(image, cols, rows)
        if corners is None:
            rejected.append(label)
            continue
        object_points.append(template)
        image_points.append(corners)
        used.append(label)
    if len(used) < min_views:
        raise InputError(f"the {cols}x{rows} board was found in {len(used)} image(s); need at least {min_views}")
    rms, k, d, _, _ = cv2.calibrateCamera(object_points, image_points, size, None, None)
    camera = PinholeCamera(size[0], size[1], float(k[0, 0]), float(k[1, 1]), float(k[0, 2]), float(k[1, 2]),
                           tuple(float(v) for v in d.ravel()[:5]), name)
    return CalibrationResult(camera, float(rms), used, rejected)


def render_board_view(camera: PinholeCamera, cols: int, rows: int, square_m: float, rvec, tvec,
                      pixels_per_square: int = 48, supersample: int = 3) -> np.ndarray:
    """Grey (H, W) uint8 image an ideal pinhole ``camera`` sees of a board with ``cols`` x ``rows`` inner
    corners (white margin of one square), posed by ``rvec``, ``tvec`` (board -> optical frame, m).

    The board's inner corner (0, 0) is the board frame's origin, as in :func:`board_points`. The view
    is rendered ``supersample`` times larger and area-averaged down, which anti-aliases the edges.
    """
    margin = 1
    squares_x, squares_y = cols + 1 + 2 * margin, rows + 1 + 2 * margin
    texture = np.full((squares_y * pixels_per_square, squares_x * pixels_per_square), 255, np.uint8)
    for j in range(margin, squares_y - margin):
        for i in range(margin, squares_x - margin):
            if (i + j) % 2 == 0:
                texture[j * pixels_per_square:(j + 1) * pixels_per_square,
                        i * pixels_per_square:(i + 1) * pixels_per_square] = 0
    # texture pixel centre t -> board metres: X = (t + 0.5) * s / pp - (margin + 1) * s
    scale = square_m / pixels_per_square
    offset = -(margin + 1) * square_m + 0.5 * scale
    texture_to_board = np.array([[scale, 0.0, offset], [0.0, scale, offset], [0.0, 0.0, 1.0]])
    big = camera.scaled(camera.width * supersample, camera.height * supersample)
    rotation, _ = cv2.Rodrigues(np.asarray(rvec, dtype=np.float64).reshape(3))
    board_to_image = big.K @ np.column_stack([rotation[:, 0], rotation[:, 1], np.asarray(tvec, float).reshape(3)])
    homography = board_to_image @ texture_to_board
    view = cv2.warpPerspective(texture, homography, (big.width, big.height), flags=cv2.INTER_LINEAR,
                               borderMode=cv2.BORDER_CONSTANT, borderValue=160)
    return cv2.resize(view, (camera.width, camera.height), interpolation=cv2.INTER_AREA)
