"""Rectification (removal of lens distortion) with maps precomputed once from the calibration (paper 2.1.2)."""
from __future__ import annotations

import cv2
import numpy as np

from eyeinhand.camera.model import PinholeCamera, check_image_size


class Rectifier:
    """Undistorts images of ``camera`` to the ideal pinhole camera its camera_info's R and P describe.

    The maps (cv2.initUndistortRectifyMap with K, D, R and P's left 3x3, as image_proc does;
    fixed-point CV_16SC2) are computed once in the constructor; :meth:`rectify` is one ``cv2.remap``
    (bilinear, black outside the sensor). With zero distortion, R = I and P = [K | 0] it returns the
    image unchanged. The rectified image's intrinsics are :attr:`rectified_camera`
    (``camera.rectified()``).
    """

    def __init__(self, camera: PinholeCamera):
        self.camera = camera
        self.rectified_camera = camera.rectified()
        self.identity = not np.any(camera.D) and not camera.rectification and not camera.projection
        if self.identity:
            self._maps = None
        else:
            self._maps = cv2.initUndistortRectifyMap(camera.K, camera.D, camera.R, self.rectified_camera.K,
                                                     (camera.width, camera.height), cv2.CV_16SC2)

    def rectify(self, image: np.ndarray) -> np.ndarray:
        """(H, W[, C]) image of the calibrated size -> rectified image (InputError if the size differs)."""
        check_image_size(self.camera, image.shape[1], image.shape[0])
        if self._maps is None:
            return image
        return cv2.remap(image, self._maps[0], self._maps[1], cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT)

    def distort(self, ideal: np.ndarray) -> np.ndarray:
        """The inverse, for tests and simulation: what the real lens would show of an ideal pinhole image."""
        camera = self.camera
        check_image_size(camera, ideal.shape[1], ideal.shape[0])
        if self._maps is None:
            return ideal
        v, u = np.mgrid[0:camera.height, 0:camera.width].astype(np.float32)
        pixels = np.stack([u.ravel(), v.ravel()], axis=1).reshape(-1, 1, 2)
        ideal_px = cv2.undistortPoints(pixels, camera.K, camera.D, R=camera.R,
                                       P=self.rectified_camera.K).reshape(camera.height, camera.width, 2)
        return cv2.remap(ideal, ideal_px[..., 0].astype(np.float32), ideal_px[..., 1].astype(np.float32),
                         cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT)
