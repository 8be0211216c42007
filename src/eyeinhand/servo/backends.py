"""The two implementations of the IBVS control law v = -lambda L^+ (s - s*) (paper eq. 1).

- ``visp``: ViSP 3.5 itself (vpServo EYEINHAND_CAMERA, vpFeaturePoint, vpFeatureBuilder,
  vpCameraParameters, vpAdaptiveGain), through ``eyeinhand._visp``, the pybind11 module that the
  package's catkin build compiles from cpp/visp_servo.cpp.
- ``numpy``: the same maths in numpy, following ViSP's conventions step by step.

:class:`IbvsLaw` is the front door: it validates its inputs (InputError with one line) and hands them
to the backend chosen by name. Both backends take pixels and depths and do the pixel -> metre
conversion themselves from the same :class:`~eyeinhand.camera.model.PinholeCamera`.
"""
from __future__ import annotations

import importlib

import numpy as np

from eyeinhand.errors import EyeInHandError, InputError
from eyeinhand.servo.ibvs import (
    ControlResult,
    InteractionType,
    LawSettings,
    check_points,
    interaction_matrix,
)

BACKENDS = ("visp", "numpy")


class BackendUnavailable(EyeInHandError):
    """The requested backend cannot be loaded (e.g. the ViSP extension was not built)."""


def load_visp_module():
    """Import ``eyeinhand._visp``; raises BackendUnavailable with a one-line reason."""
    try:
        return importlib.import_module("eyeinhand._visp")
    except ImportError as err:
        raise BackendUnavailable(f"ViSP backend unavailable: cannot import eyeinhand._visp ({err}); "
                                 "build it with `make setup` (needs libvisp-dev, pybind11-dev) "
                                 "or choose backend numpy") from None


def visp_available() -> bool:
    try:
        load_visp_module()
    except BackendUnavailable:
        return False
    return True


class NumpyBackend:
    """IBVS in numpy with ViSP's semantics (error order, matrix types, pinv threshold, adaptive gain)."""

    name = "numpy"

    def __init__(self, settings: LawSettings):
        self.settings = settings
        self._desired_xy: np.ndarray | None = None
        self._desired_L: np.ndarray | None = None  # noqa: N815

    def set_desired(self, uv_px: np.ndarray, depth_m: np.ndarray) -> None:
        x, y = self.settings.camera.to_normalized(uv_px[:, 0], uv_px[:, 1])
        self._desired_xy = np.stack([x, y], axis=1)
        self._desired_L = interaction_matrix(x, y, depth_m)

    def compute(self, uv_px: np.ndarray, depth_m: np.ndarray) -> ControlResult:
        if self._desired_xy is None:
            raise InputError("compute before set_desired")
        if uv_px.shape[0] != self._desired_xy.shape[0]:
            raise InputError(f"got {uv_px.shape[0]} point(s) but the task has {self._desired_xy.shape[0]}")
        x, y = self.settings.camera.to_normalized(uv_px[:, 0], uv_px[:, 1])
        error = (np.stack([x, y], axis=1) - self._desired_xy).reshape(-1)
        kind = self.settings.interaction
        if kind is InteractionType.DESIRED:
            L = self._desired_L  # noqa: N806
        else:
            L = interaction_matrix(x, y, depth_m)  # noqa: N806
            if kind is InteractionType.MEAN:
                L = 0.5 * (L + self._desired_L)  # noqa: N806
        unscaled = np.linalg.pinv(L, rcond=self.settings.pinv_threshold) @ error
        lam = self.settings.gain.value(float(np.abs(unscaled).max()))
        return ControlResult(-lam * unscaled, error, L, lam)


class VispBackend:
    """IBVS by ViSP's vpServo through the compiled ``eyeinhand._visp`` module."""

    name = "visp"

    def __init__(self, settings: LawSettings):
        module = load_visp_module()
        self.settings = settings
        cam = settings.camera
        self._servo = module.Servo(cam.fx, cam.fy, cam.cx, cam.cy)
        gain = settings.gain
        if gain.kind == "constant":
            self._servo.set_constant_gain(gain.lambda_)
        else:
            self._servo.set_adaptive_gain(gain.lambda_zero, gain.lambda_infinity, gain.slope_zero)
        self._servo.set_interaction(settings.interaction.value)
        self._servo.set_pseudo_inverse_threshold(settings.pinv_threshold)
        self._ready = False

    def set_desired(self, uv_px: np.ndarray, depth_m: np.ndarray) -> None:
        try:
            self._servo.set_desired(uv_px, depth_m)
        except (ValueError, RuntimeError) as err:
            raise InputError(str(err)) from None
        self._ready = True

    def compute(self, uv_px: np.ndarray, depth_m: np.ndarray) -> ControlResult:
        if not self._ready:
            raise InputError("compute before set_desired")
        try:
            velocity, error, L, lam = self._servo.compute(uv_px, depth_m)  # noqa: N806
        except (ValueError, RuntimeError) as err:
            raise InputError(str(err)) from None
        return ControlResult(velocity, error, L, float(lam))


def make_backend(name: str, settings: LawSettings, allow_fallback: bool = False):
    """Build backend ``name``. Returns (backend, note): note is None, or one line saying why the
    ViSP backend could not load and that numpy is used instead (only when ``allow_fallback``)."""
    if name == "numpy":
        return NumpyBackend(settings), None
    if name != "visp":
        raise BackendUnavailable(f"backend {name!r} is not one of {', '.join(BACKENDS)}")
    try:
        return VispBackend(settings), None
    except BackendUnavailable as err:
        if not allow_fallback:
            raise
        return NumpyBackend(settings), f"{err}; falling back to the numpy backend"


class IbvsLaw:
    """The validated control law: desired features once, then one :meth:`compute` per image.

    Every bad input (NaN/inf pixels, Z <= 0, a pixel outside the image, a point count that does not
    match, compute before set_desired) raises InputError with one line; the backend never sees it.
    """

    def __init__(self, settings: LawSettings, backend: str = "visp", allow_fallback: bool = False):
        self.settings = settings
        self.backend, self.note = make_backend(backend, settings, allow_fallback)
        self._num_points = 0

    @property
    def backend_name(self) -> str:
        return self.backend.name

    @property
    def ready(self) -> bool:
        return self._num_points > 0

    def set_desired(self, uv_px, depth_m) -> None:
        uv, depth = check_points(uv_px, depth_m, self.settings.camera, "desired feature")
        self.backend.set_desired(uv, depth)
        self._num_points = uv.shape[0]

    def compute(self, uv_px, depth_m) -> ControlResult:
        if not self.ready:
            raise InputError("the servo task has no desired feature yet (initialise first)")
        uv, depth = check_points(uv_px, depth_m, self.settings.camera, "feature")
        if uv.shape[0] != self._num_points:
            raise InputError(f"feature: got {uv.shape[0]} point(s) but the task has {self._num_points}")
        result = self.backend.compute(uv, depth)
        if not np.isfinite(result.velocity).all():
            raise InputError("the control law gave a non-finite velocity (degenerate interaction matrix)")
        return result
