"""image_acquisition_node: camera connection, colour gains, rectification, images on request and as a stream.

Parameters (defaults, units and ranges in config/image_acquisition.yaml)
    ~source: sim | opencv | bag | folder; ~rate_hz; ~frame_id; ~camera_info_file; ~gains_file; ~rectify;
    ~retry_initial_s, ~retry_max_s (reconnection back-off); sim: ~sim_image_topic, ~sim_timeout_s;
    opencv: ~device, ~width, ~height, ~fps, ~exposure_ms, ~camera_gain; bag: ~bag_file, ~bag_topic,
    ~bag_original_stamps; bag and folder: ~loop; folder: ~folder, ~folder_pattern.

Subscribes (source sim only)
    ~sim_image_topic (sensor_msgs/Image), default /cameras/right_hand_camera/image.

Publishes (one header per frame, shared by all three, frame_id = ~frame_id)
    camera/image_raw (sensor_msgs/Image, rgb8): the frame as grabbed.
    camera/image_rect_color (sensor_msgs/Image, rgb8): colour gains applied, then rectified.
    camera/camera_info (sensor_msgs/CameraInfo): the calibration (K, D of the raw image; P = [K | 0]
    is the rectified image's projection).

Services
    ~request_image_rgb, ~request_image_gray (eyeinhand/RequestImage): the latest rectified image as
    rgb8 / mono8, or ``error`` when there is none yet.

A source that cannot be opened or stops delivering is reported and retried with exponential
back-off; bad frames (wrong size, undecodable file, unsupported encoding) are logged and skipped.
"""
from __future__ import annotations

import threading
from pathlib import Path

import cv2
import genpy
import rospy
from sensor_msgs.msg import CameraInfo, Image

from eyeinhand import config
from eyeinhand.camera import sources
from eyeinhand.camera.gains import load_gains
from eyeinhand.camera.model import check_image_size, load_camera_info
from eyeinhand.camera.rectify import Rectifier
from eyeinhand.config import Param
from eyeinhand.errors import ConfigError, InputError
from eyeinhand.ros.conversions import array_to_image, image_to_rgb, model_to_camera_info
from eyeinhand.ros.params import read_private
from eyeinhand.srv import RequestImage, RequestImageResponse

CONFIG_NAME = "image_acquisition"
SOURCES = ("sim", "opencv", "bag", "folder")

SPEC = (
    Param("source", str, "image source", choices=SOURCES),
    Param("rate_hz", float, "maximum publishing rate, Hz", 0.1, 200.0),
    Param("frame_id", str, "frame_id of the published headers (optical frame)"),
    Param("camera_info_file", str, "camera_info YAML of the calibration"),
    Param("gains_file", str, "colour gains YAML"),
    Param("rectify", bool, "undistort with the calibration"),
    Param("retry_initial_s", float, "first reconnection delay, s", 0.001, 60.0),
    Param("retry_max_s", float, "largest reconnection delay, s", 0.001, 600.0),
    Param("sim_image_topic", str, "image topic of the simulated / Baxter camera"),
    Param("sim_timeout_s", float, "no image for this long = camera lost, s", 0.01, 60.0),
    Param("device", str, "OpenCV device index or path"),
    Param("width", int, "requested frame width, px", 1, 10000),
    Param("height", int, "requested frame height, px", 1, 10000),
    Param("fps", float, "requested frame rate, frames/s", 0.1, 500.0),
    Param("exposure_ms", float, "exposure, ms (<= 0: auto)", None, 10000.0),
    Param("camera_gain", float, "camera gain (< 0: unchanged)"),
    Param("bag_file", str, "ROS 1 bag to replay"),
    Param("bag_topic", str, "image topic in the bag"),
    Param("bag_original_stamps", bool, "publish the bag's stamps instead of the current time"),
    Param("loop", bool, "bag/folder: start again after the last image"),
    Param("folder", str, "directory of image files"),
    Param("folder_pattern", str, "glob of the image files"),
)


def resolve_path(text: str) -> Path:
    """A config path: absolute, package://eyeinhand/..., file://..., or relative to the package root."""
    for prefix in ("package://eyeinhand/", "file://"):
        if text.startswith(prefix):
            text = text[len(prefix):] if prefix == "file://" else str(config.PACKAGE_ROOT / text[len(prefix):])
    path = Path(text).expanduser()
    return path if path.is_absolute() else config.PACKAGE_ROOT / path


class TopicSource:
    """The simulator's (or the real Baxter's) camera topic as a frame source; stamps are copied."""

    def __init__(self, topic: str, timeout_s: float):
        self.topic, self.timeout_s = topic, timeout_s
        self.name = f"topic {topic}"
        self._cond = threading.Condition()
        self._latest = None
        self._received = 0
        self._consumed = 0
        self._last_arrival = None
        self._subscriber = None

    def _on_image(self, msg: Image) -> None:
        with self._cond:
            self._latest = msg
            self._received += 1
            self._last_arrival = rospy.get_rostime()
            self._cond.notify_all()

    def open(self) -> None:
        if self._subscriber is None:
            self._subscriber = rospy.Subscriber(self.topic, Image, self._on_image, queue_size=1, buff_size=1 << 24)
        with self._cond:
            if not self._cond.wait_for(lambda: self._received > self._consumed, timeout=self.timeout_s):
                raise sources.SourceLost(f"no image on {self.topic} within {self.timeout_s:.1f} s")

    def read(self, timeout_s: float):
        with self._cond:
            if not self._cond.wait_for(lambda: self._received > self._consumed, timeout=timeout_s):
                silent = rospy.get_rostime() - self._last_arrival if self._last_arrival else None
                if silent is not None and silent.to_sec() > self.timeout_s:
                    raise sources.SourceLost(f"no image on {self.topic} for {silent.to_sec():.1f} s")
                return None
            msg, self._consumed = self._latest, self._received
        try:
            rgb = image_to_rgb(msg)
        except InputError as err:
            raise sources.BadFrame(f"{self.topic}: {err}") from None
        return sources.Frame(rgb, msg.header.stamp, self.topic)

    def close(self) -> None:
        pass  # the subscription stays; a reconnection only waits for images again


class ImageAcquisitionNode:
    """The ROS face of :mod:`eyeinhand.camera` (see the module docstring for its interface)."""

    def __init__(self):
        params = read_private(CONFIG_NAME, SPEC)
        if params["retry_initial_s"] > params["retry_max_s"]:
            raise ConfigError(f"{rospy.get_name()}: retry_initial_s must not exceed retry_max_s")
        self.params = params
        self.camera = load_camera_info(resolve_path(params["camera_info_file"]))
        self.gains = load_gains(resolve_path(params["gains_file"]))
        self.rectifier = Rectifier(self.camera) if params["rectify"] else None
        self.frame_id = params["frame_id"]
        self.period_s = 1.0 / params["rate_hz"]
        self._stop = threading.Event()
        self._lock = threading.Lock()
        self._latest_rect: Image | None = None
        self._latest_rgb = None
        source = self._make_source(params)
        self.paced = params["source"] in ("bag", "folder")  # file sources are paced by us, devices by themselves
        self.source = sources.RetryingSource(source, sources.Backoff(params["retry_initial_s"], params["retry_max_s"]),
                                             self._log, wait=self._stop.wait)
        self.raw_pub = rospy.Publisher("camera/image_raw", Image, queue_size=2)
        self.rect_pub = rospy.Publisher("camera/image_rect_color", Image, queue_size=2)
        self.info_pub = rospy.Publisher("camera/camera_info", CameraInfo, queue_size=2)
        self.rgb_service = rospy.Service("~request_image_rgb", RequestImage, self._on_request_rgb)
        self.gray_service = rospy.Service("~request_image_gray", RequestImage, self._on_request_gray)
        self._thread = threading.Thread(target=self._grab_loop, name="image_acquisition_grab", daemon=True)
        self._thread.start()
        rospy.loginfo("%s: source %s, %dx%d, %.1f Hz, rectify %s", rospy.get_name(), source.name,
                      self.camera.width, self.camera.height, params["rate_hz"], params["rectify"])

    def _make_source(self, p: dict):
        kind = p["source"]
        if kind == "sim":
            return TopicSource(p["sim_image_topic"], p["sim_timeout_s"])
        if kind == "opencv":
            device = int(p["device"]) if p["device"].isdigit() else p["device"]
            return sources.OpenCVSource(device, p["width"], p["height"], p["fps"], p["exposure_ms"], p["camera_gain"])
        if kind == "bag":
            if not p["bag_file"]:
                raise ConfigError(f"{rospy.get_name()}: source bag needs parameter 'bag_file'")
            return sources.BagSource(resolve_path(p["bag_file"]), p["bag_topic"], image_to_rgb, p["loop"])
        if not p["folder"]:
            raise ConfigError(f"{rospy.get_name()}: source folder needs parameter 'folder'")
        return sources.FolderSource(resolve_path(p["folder"]), p["folder_pattern"], p["loop"])

    def _log(self, level: str, text: str) -> None:
        (rospy.loginfo if level == "info" else rospy.logwarn)("%s: %s", rospy.get_name(), text)

    # --- the grab loop ---------------------------------------------------------------------------------
    def _grab_loop(self) -> None:
        next_time = None
        while not (self._stop.is_set() or rospy.is_shutdown()):
            try:
                frame = self.source.read(timeout_s=0.5)
            except sources.EndOfStream as err:
                rospy.loginfo("%s: %s; streaming stopped, services keep the last image", rospy.get_name(), err)
                return
            except sources.BadFrame as err:
                rospy.logwarn_throttle(5.0, f"{rospy.get_name()}: frame skipped: {err}")
                continue
            if frame is None:
                continue
            try:
                self.publish(frame)
            except InputError as err:
                rospy.logwarn_throttle(5.0, f"{rospy.get_name()}: frame skipped: {err}")
                continue
            except rospy.ROSException:
                return  # publishers closed: shutting down
            if self.paced:
                now = rospy.get_rostime().to_sec()
                next_time = now + self.period_s if next_time is None else max(next_time + self.period_s, now)
                self._stop.wait(max(0.0, next_time - now))

    def publish(self, frame: sources.Frame) -> None:
        """Gains, rectification and the three messages of one frame (InputError if it does not fit)."""
        rgb = frame.rgb
        check_image_size(self.camera, rgb.shape[1], rgb.shape[0])
        rect = self.gains.apply(rgb)
        if self.rectifier is not None:
            rect = self.rectifier.rectify(rect)
        header = rospy.Header(frame_id=self.frame_id)
        stamp = frame.stamp
        if isinstance(stamp, genpy.Time):  # a ROS stamp (sim source): copied; deserialised ones are genpy.Time
            header.stamp = stamp
        elif stamp is not None and self.params["bag_original_stamps"]:
            header.stamp = rospy.Time.from_sec(float(stamp))
        else:
            header.stamp = rospy.get_rostime()
        raw_msg = array_to_image(rgb, "rgb8", header)
        rect_msg = array_to_image(rect, "rgb8", header)
        with self._lock:
            self._latest_rect, self._latest_rgb = rect_msg, rect
        self.raw_pub.publish(raw_msg)
        self.rect_pub.publish(rect_msg)
        self.info_pub.publish(model_to_camera_info(self.camera, header))

    # --- services ----------------------------------------------------------------------------------------
    def _latest(self):
        with self._lock:
            return self._latest_rect, self._latest_rgb

    def _no_image(self) -> RequestImageResponse:
        return RequestImageResponse(error=f"no image yet ({self.source.status})")

    def _on_request_rgb(self, request) -> RequestImageResponse:
        msg, _ = self._latest()
        return RequestImageResponse(image=msg) if msg is not None else self._no_image()

    def _on_request_gray(self, request) -> RequestImageResponse:
        msg, rgb = self._latest()
        if msg is None:
            return self._no_image()
        return RequestImageResponse(image=array_to_image(cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY), "mono8", msg.header))

    def shutdown(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)
        self.source.close()
