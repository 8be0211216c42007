"""Where images come from: a USB/V4L2 camera (OpenCV), a .bag file (rosbags), or a folder of files.

Every source has ``open()``, ``read(timeout_s) -> Frame | None`` and ``close()``. ``read`` returns
None when no new frame is ready yet, raises :class:`BadFrame` for one unusable frame (the caller
logs it and reads on), :class:`SourceLost` when the device is gone, and :class:`EndOfStream` when a
non-looping file source is exhausted. :class:`RetryingSource` wraps a source and turns a failure to
open or a lost device into reconnection attempts with exponential back-off, so a node never dies
because a camera was unplugged. The simulator's camera topic is a source too, but it needs rospy
and lives in :mod:`eyeinhand.ros.image_acquisition`.
"""
from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from eyeinhand.errors import InputError

# OpenCV's own decoder warnings would add a second stderr line to our one-line errors.
cv2.setLogLevel(2)  # 2 = errors only

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".ppm", ".pgm")


class SourceLost(InputError):
    """The source cannot be opened or stopped delivering (camera unplugged, file missing)."""


class BadFrame(InputError):
    """One frame is unusable (truncated file, wrong encoding); the next one may be fine."""


class EndOfStream(InputError):
    """A file source without looping has delivered its last frame."""


@dataclass
class Frame:
    """One image: (H, W, 3) uint8 RGB, the source's time stamp if it has one (s or a ROS time), a label."""

    rgb: np.ndarray
    stamp: Any = None
    label: str = ""


def to_rgb(image: np.ndarray, order: str = "bgr", what: str = "image") -> np.ndarray:
    """OpenCV-decoded (H, W[, C]) uint8 image -> (H, W, 3) RGB; BadFrame for anything else."""
    if image is None or image.size == 0:
        raise BadFrame(f"{what}: empty or undecodable image")
    if image.dtype != np.uint8:
        raise BadFrame(f"{what}: {image.dtype} pixels are not supported (need 8-bit colour or grey)")
    if image.ndim == 2:
        return cv2.cvtColor(image, cv2.COLOR_GRAY2RGB)
    codes = {("bgr", 3): cv2.COLOR_BGR2RGB, ("bgr", 4): cv2.COLOR_BGRA2RGB,
             ("rgb", 4): cv2.COLOR_RGBA2RGB}
    if image.ndim == 3 and image.shape[2] == 3 and order == "rgb":
        return image
    code = codes.get((order, image.shape[2] if image.ndim == 3 else 0))
    if code is None:
        raise BadFrame(f"{what}: unsupported image shape {image.shape}")
    return cv2.cvtColor(image, code)


def read_image_file(path: str | Path) -> np.ndarray:
    """Read an image file as (H, W, 3) uint8 RGB; BadFrame (one line) if it is missing, empty or truncated."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as err:
        raise BadFrame(f"{path}: cannot read ({err.strerror or err})") from None
    if not data:
        raise BadFrame(f"{path}: empty file")
    image = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED)
    if image is None:
        raise BadFrame(f"{path}: not a readable image (truncated or unknown format)")
    if image.dtype != np.uint8:
        raise BadFrame(f"{path}: {image.dtype} images are not supported (need 8-bit colour or grey)")
    return to_rgb(image, "bgr", str(path))


class Backoff:
    """Exponential back-off delays: initial_s, initial_s * factor, ... capped at max_s; reset() restarts."""

    def __init__(self, initial_s: float = 0.5, max_s: float = 8.0, factor: float = 2.0):
        if not (0 < initial_s <= max_s) or factor < 1:
            raise InputError(f"back-off needs 0 < initial_s <= max_s and factor >= 1, "
                             f"got {initial_s}, {max_s}, {factor}")
        self.initial_s, self.max_s, self.factor = initial_s, max_s, factor
        self._next = initial_s

    def next(self) -> float:
        delay = self._next
        self._next = min(self._next * self.factor, self.max_s)
        return delay

    def reset(self) -> None:
        self._next = self.initial_s


class RetryingSource:
    """Keeps a source connected: failed opens and lost devices are retried with back-off.

    ``log(level, text)`` reports every change ('info' on (re)connection, 'warn' on failures);
    ``clock()`` and ``wait(seconds)`` are injected so tests run on a fake clock and the node can
    wake up on shutdown. ``read`` returns None while disconnected; :class:`EndOfStream` passes through.
    """

    def __init__(self, source, backoff: Backoff, log: Callable[[str, str], None],
                 clock: Callable[[], float] = time.monotonic, wait: Callable[[float], None] = time.sleep):
        self.source, self.backoff, self.log, self.clock, self.wait = source, backoff, log, clock, wait
        self.connected = False
        self.next_attempt = clock()
        self.failures = 0
        self.status = f"{source.name}: not opened yet"

    def _schedule_retry(self, reason: str, verb: str) -> None:
        delay = self.backoff.next()
        self.failures += 1
        self.next_attempt = self.clock() + delay
        self.status = f"{self.source.name}: {reason}"
        self.log("warn", f"{self.source.name}: {verb}: {reason}; retrying in {delay:.1f} s")

    def read(self, timeout_s: float) -> Frame | None:
        if not self.connected:
            remaining = self.next_attempt - self.clock()
            if remaining > 0:
                self.wait(min(remaining, timeout_s))
                if self.next_attempt - self.clock() > 0:
                    return None
            try:
                self.source.open()
            except SourceLost as err:
                self._schedule_retry(str(err), "cannot open")
                return None
            self.connected = True
            self.backoff.reset()
            self.status = f"{self.source.name}: connected"
            self.log("info", f"{self.source.name}: connected")
        try:
            return self.source.read(timeout_s)
        except SourceLost as err:
            self.connected = False
            self.source.close()
            self._schedule_retry(str(err), "lost")
            return None

    def close(self) -> None:
        self.source.close()
        self.connected = False


class FolderSource:
    """Image files of a folder in name order (optionally looping). Bad files raise BadFrame and are skipped."""

    def __init__(self, path: str | Path, pattern: str = "*", loop: bool = True):
        self.path, self.pattern, self.loop = Path(path), pattern, loop
        self.name = f"folder {self.path}"
        self._files: list[Path] = []
        self._index = 0

    def open(self) -> None:
        if not self.path.is_dir():
            raise SourceLost(f"{self.path} is not a directory")
        files = sorted(p for p in self.path.glob(self.pattern) if p.suffix.lower() in IMAGE_SUFFIXES and p.is_file())
        if not files:
            raise SourceLost(f"no image files matching {self.pattern!r} in {self.path}")
        self._files, self._index = files, 0

    def read(self, timeout_s: float = 0.0) -> Frame | None:
        if self._index >= len(self._files):
            if not self.loop:
                raise EndOfStream(f"{self.name}: all {len(self._files)} images delivered")
            self.open()
        path = self._files[self._index]
        self._index += 1
        return Frame(read_image_file(path), None, path.name)

    def close(self) -> None:
        self._files = []


class BagSource:
    """Images of one topic of a ROS 1 .bag, read with the rosbags library (no ROS master needed).

    ``decode(msg) -> (H, W, 3) uint8 RGB`` turns a deserialised sensor_msgs/Image (or CompressedImage)
    into pixels and raises InputError on bad ones (the ROS layer passes conversions.image_to_rgb).
    """

    def __init__(self, path: str | Path, topic: str, decode: Callable[[Any], np.ndarray], loop: bool = True):
        self.path, self.topic, self.decode, self.loop = Path(path), topic, decode, loop
        self.name = f"bag {self.path}:{topic}"
        self._reader = None
        self._messages = None
        self._count = 0

    def open(self) -> None:
        from rosbags.rosbag1 import Reader, ReaderError
        from rosbags.typesys import Stores, get_typestore

        if not self.path.is_file():
            raise SourceLost(f"{self.path} does not exist")
        try:
            reader = Reader(self.path)
            reader.open()
        except ReaderError as err:
            raise SourceLost(f"{self.path}: not a readable ROS 1 bag ({err})") from None
        connections = [c for c in reader.connections if c.topic == self.topic]
        if not connections:
            topics = sorted({c.topic for c in reader.connections})
            reader.close()
            raise SourceLost(f"{self.path} has no topic {self.topic}; it has {', '.join(topics) or 'none'}")
        self._typestore = get_typestore(Stores.ROS1_NOETIC)
        self._reader = reader
        self._messages = reader.messages(connections=connections)
        self._count = 0

    def read(self, timeout_s: float = 0.0) -> Frame | None:
        if self._reader is None:
            raise SourceLost(f"{self.name} is not open")
        try:
            connection, timestamp_ns, raw = next(self._messages)
        except StopIteration:
            count = self._count
            self.close()
            if not self.loop or count == 0:
                raise EndOfStream(f"{self.name}: all {count} images delivered") from None
            self.open()
            return None
        self._count += 1
        try:
            msg = self._typestore.deserialize_ros1(raw, connection.msgtype)
        except Exception as err:  # a corrupt record: rosbags raises several exception types
            raise BadFrame(f"{self.name}: message {self._count} cannot be deserialised ({err})") from None
        stamp = getattr(getattr(msg, "header", None), "stamp", None)
        stamp_s = stamp.sec + stamp.nanosec * 1e-9 if stamp is not None else timestamp_ns * 1e-9
        try:
            rgb = self.decode(msg)
        except InputError as err:
            raise BadFrame(f"{self.name}: message {self._count}: {err}") from None
        return Frame(rgb, stamp_s, f"{self.topic}#{self._count}")

    def close(self) -> None:
        if self._reader is not None:
            self._reader.close()
        self._reader = None
        self._messages = None


class OpenCVSource:
    """A USB / V4L2 camera through cv2.VideoCapture: size, frame rate, exposure and gain as configured.

    ``device`` is an index (0 = /dev/video0) or a path/URL. ``exposure_ms`` <= 0 leaves auto
    exposure on; V4L2 takes exposure in units of 100 us. ``gain`` < 0 leaves the camera's gain alone.
    """

    def __init__(self, device: int | str = 0, width: int = 640, height: int = 480, fps: float = 20.0,
                 exposure_ms: float = 50.0, gain: float = -1.0, capture_factory=cv2.VideoCapture):
        self.device, self.width, self.height, self.fps = device, width, height, fps
        self.exposure_ms, self.gain = exposure_ms, gain
        self.capture_factory = capture_factory
        self.name = f"camera {device}"
        self._capture = None

    def open(self) -> None:
        capture = self.capture_factory(self.device)
        if capture is None or not capture.isOpened():
            raise SourceLost(f"cannot open video device {self.device!r}")
        capture.set(cv2.CAP_PROP_FRAME_WIDTH, self.width)
        capture.set(cv2.CAP_PROP_FRAME_HEIGHT, self.height)
        capture.set(cv2.CAP_PROP_FPS, self.fps)
        if self.exposure_ms > 0:
            capture.set(cv2.CAP_PROP_AUTO_EXPOSURE, 1)  # V4L2: 1 = manual exposure
            capture.set(cv2.CAP_PROP_EXPOSURE, self.exposure_ms * 10.0)
        if self.gain >= 0:
            capture.set(cv2.CAP_PROP_GAIN, self.gain)
        self._capture = capture

    def set_exposure(self, exposure_ms: float) -> None:
        """Manual exposure of ``exposure_ms`` from now on (V4L2 exposure_absolute, 100 us units)."""
        self.exposure_ms = exposure_ms
        if self._capture is not None:
            self._capture.set(cv2.CAP_PROP_AUTO_EXPOSURE, 1)
            self._capture.set(cv2.CAP_PROP_EXPOSURE, exposure_ms * 10.0)

    def read(self, timeout_s: float = 0.0) -> Frame | None:
        if self._capture is None:
            raise SourceLost(f"{self.name} is not open")
        ok, image = self._capture.read()
        if not ok or image is None:
            raise SourceLost(f"{self.name} returned no frame (disconnected?)")
        return Frame(to_rgb(image, "bgr", self.name), None, self.name)

    def close(self) -> None:
        if self._capture is not None:
            self._capture.release()
        self._capture = None
