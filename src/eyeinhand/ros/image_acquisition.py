"""image_acquisition_node: camera connection, colour gains, rectification, images on request and as a stream.

Parameters (defaults, units and ranges in config/image_acquisition.yaml)
    ~source: sim | opencv | bag | folder; ~rate_hz; ~frame_id; ~camera_info_file; ~gains_file; ~rectify;
    ~retry_initial_s, ~retry_max_s (reconnection back-off); sim: ~sim_image_topic, ~sim_timeout_s;
    opencv: ~device, ~width, ~height, ~fps, ~exposure_ms, ~camera_gain; bag: ~bag_file, ~bag_topic,
    ~bag_original_stamps; bag and folder: ~loop; folder: ~folder, ~folder_pattern; exposure control (sim and
    opencv): ~exposure_control, ~exposure_target_grey, ~exposure_band_grey, ~exposure_min_ms, ~exposure_max_ms,
    ~exposure_settle_frames, ~sim_exposure_topic.

Exposure control (off by default: the paper's fixed 50 ms; :mod:`eyeinhand.camera.exposure`): from
~exposure_ms on, the exposure follows the median brightness of the frames into its band. The opencv
source sets V4L2's manual exposure; the sim source publishes it on ~sim_exposure_topic (std_msgs/Float64,
ms), which baxter_sim applies. A real Baxter hand camera takes it as the EXPOSURE control (0-100, its own
scale) of /cameras/open, a camera driver such as usb_cam or uvc_camera as its exposure parameter
(dynamic_reconfigure); neither is wired here.

Subscribes (source sim only)
    ~sim_image_topic (sensor_msgs/Image), default /cameras/right_hand_camera/image.

Publishes (one header per frame, shared by all three, frame_id = ~frame_id)
    camera/image_raw (sensor_msgs/Image, rgb8): the frame as grabbed.
    camera/image_rect_color (sensor_msgs/Image, rgb8): colour gains applied, then rectified.
    camera/camera_info (sensor_msgs/CameraInfo): the calibration as its YAML gives it: K and D of the
    raw image, R and P of the rectified one (P = [K | 0] when the YAML has none). Without a calibration
    file it is uncalibrated (K = 0, as camera_info_manager publishes) and image_rect_color is not
    undistorted, until set_camera_info stores one.

Services
    ~request_image_rgb, ~request_image_gray (eyeinhand/RequestImage): the latest rectified image as
    rgb8 / mono8, or ``error`` when there is none yet.
    camera/set_camera_info (sensor_msgs/SetCameraInfo): what camera_calibration's COMMIT calls: the
    calibration is checked (calibrated K, finite values, the image size the camera delivers), written to
    ~camera_info_file and used from the next frame on; a bad one is refused with the reason.

A source that cannot be opened or stops delivering is reported and retried with exponential
back-off; bad frames (wrong size, undecodable file, unsupported encoding) are logged and skipped.
"""
from __future__ import annotations

import dataclasses
import threading
from pathlib import Path

import cv2
import genpy
import rospy
from sensor_msgs.msg import CameraInfo, Image
from sensor_msgs.srv import SetCameraInfo, SetCameraInfoResponse
from std_msgs.msg import Float64

from eyeinhand import config
from eyeinhand.camera import sources
from eyeinhand.camera.exposure import ExposureControl
from eyeinhand.camera.gains import load_gains
from eyeinhand.camera.model import check_image_size, load_camera_info, save_camera_info
from eyeinhand.camera.rectify import Rectifier
from eyeinhand.config import Param
from eyeinhand.errors import ConfigError, InputError
from eyeinhand.ros.conversions import array_to_image, camera_info_to_model, image_to_rgb, model_to_camera_info
from eyeinhand.ros.params import read_private
from eyeinhand.srv import RequestImage, RequestImageResponse

CONFIG_NAME = "image_acquisition"
SOURCES = ("sim", "opencv", "bag", "folder")

SPEC = (
    Param("source", str, "image source", choices=SOURCES),
    Param("rate_hz", float, "maximum publishing rate, Hz", 0.1, 200.0),
    Param("frame_id", str, "frame_id of the published headers (optical frame)"),
    Param("camera_info_file", str, "camera_info YAML of the calibration (read at start, written by set_camera_info)"),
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
    Param("exposure_control", bool, "sim and opencv: keep the median brightness in a band by the exposure"),
    Param("exposure_target_grey", float, "exposure control: median grey level aimed at, 0-255", 1.0, 254.0),
    Param("exposure_band_grey", float, "exposure control: no change within target +- this, grey levels", 0.0, 127.0),
    Param("exposure_min_ms", float, "exposure control: shortest exposure, ms", 0.1, 10000.0),
    Param("exposure_max_ms", float, "exposure control: longest exposure, ms", 0.1, 10000.0),
    Param("exposure_settle_frames", int, "exposure control: frames to wait after a change", 0, 100),
    Param("sim_exposure_topic", str, "sim source: exposure topic of the simulator (std_msgs/Float64, ms)"),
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
        self.exposure_pub = None  # the simulator's exposure topic, when the node controls the exposure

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

    def set_exposure(self, exposure_ms: float) -> None:
        """Ask the simulator for ``exposure_ms`` (on ``exposure_pub``)."""
        self.exposure_pub.publish(Float64(exposure_ms))

    def close(self) -> None:
        pass  # the subscription stays; a reconnection only waits for images again


class ImageAcquisitionNode:
    """The ROS face of :mod:`eyeinhand.camera` (see the module docstring for its interface)."""

    def __init__(self):
        params = read_private(CONFIG_NAME, SPEC)
        if params["retry_initial_s"] > params["retry_max_s"]:
            raise ConfigError(f"{rospy.get_name()}: retry_initial_s must not exceed retry_max_s")
        self.params = params
        self._calibration_lock = threading.Lock()  # camera and rectifier change together (set_camera_info)
        self.camera_info_path = resolve_path(params["camera_info_file"])
        self.camera = None  # PinholeCamera of the calibration; None: uncalibrated
        self.rectifier = None
        if self.camera_info_path.exists():
            self._use_calibration(load_camera_info(self.camera_info_path))
        else:
            rospy.logwarn("%s: no calibration file %s: camera_info is uncalibrated until set_camera_info stores one",
                          rospy.get_name(), self.camera_info_path)
        self.gains = load_gains(resolve_path(params["gains_file"]))
        self.frame_id = params["frame_id"]
        self.period_s = 1.0 / params["rate_hz"]
        self._stop = threading.Event()
        self._lock = threading.Lock()
        self._latest_rect: Image | None = None
        self._latest_rgb = None
        self._latest_size: tuple[int, int] | None = None  # (width, height) of the last frame, px
        source = self._make_source(params)
        self.exposure, self.exposure_ms = self._exposure_control(params, source), params["exposure_ms"]
        self.paced = params["source"] in ("bag", "folder")  # file sources are paced by us, devices by themselves
        self.raw_source = source
        self.source = sources.RetryingSource(source, sources.Backoff(params["retry_initial_s"], params["retry_max_s"]),
                                             self._log, wait=self._stop.wait)
        self.raw_pub = rospy.Publisher("camera/image_raw", Image, queue_size=2)
        self.rect_pub = rospy.Publisher("camera/image_rect_color", Image, queue_size=2)
        self.info_pub = rospy.Publisher("camera/camera_info", CameraInfo, queue_size=2)
        self.rgb_service = rospy.Service("~request_image_rgb", RequestImage, self._on_request_rgb)
        self.gray_service = rospy.Service("~request_image_gray", RequestImage, self._on_request_gray)
        self.set_info_service = rospy.Service("camera/set_camera_info", SetCameraInfo, self._on_set_camera_info)
        self._thread = threading.Thread(target=self._grab_loop, name="image_acquisition_grab", daemon=True)
        self._thread.start()
        size = f"{self.camera.width}x{self.camera.height}" if self.camera else "uncalibrated"
        rospy.loginfo("%s: source %s, %s, %.1f Hz, rectify %s", rospy.get_name(), source.name, size,
                      params["rate_hz"], params["rectify"])

    def _use_calibration(self, camera) -> None:
        rectifier = Rectifier(camera) if self.params["rectify"] else None
        with self._calibration_lock:
            self.camera, self.rectifier = camera, rectifier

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

    def _exposure_control(self, p: dict, source) -> ExposureControl | None:
        """The exposure loop when ~exposure_control is on (ConfigError for a source without exposure)."""
        if not p["exposure_control"]:
            return None
        if p["source"] not in ("sim", "opencv") or p["exposure_ms"] <= 0:
            raise ConfigError(f"{rospy.get_name()}: exposure_control needs source sim or opencv and exposure_ms > 0 "
                              f"(source {p['source']}, exposure_ms {p['exposure_ms']})")
        control = ExposureControl(p["exposure_target_grey"], p["exposure_band_grey"], p["exposure_min_ms"],
                                  p["exposure_max_ms"], settle_frames=p["exposure_settle_frames"])
        if isinstance(source, TopicSource):
            source.exposure_pub = rospy.Publisher(p["sim_exposure_topic"], Float64, queue_size=1, latch=True)
        source.set_exposure(p["exposure_ms"])  # the loop starts from the configured exposure
        return control

    def _adjust_exposure(self, rgb) -> None:
        new = self.exposure.update(rgb, self.exposure_ms)
        if new is not None:
            self.raw_source.set_exposure(new)
            rospy.loginfo_throttle(2.0, f"{rospy.get_name()}: exposure {self.exposure_ms:.1f} -> {new:.1f} ms")
            self.exposure_ms = new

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
        with self._calibration_lock:
            camera, rectifier = self.camera, self.rectifier
        if camera is not None:
            check_image_size(camera, rgb.shape[1], rgb.shape[0])
        if self.exposure is not None:
            self._adjust_exposure(rgb)
        rect = self.gains.apply(rgb)
        if rectifier is not None:
            rect = rectifier.rectify(rect)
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
            self._latest_size = (rgb.shape[1], rgb.shape[0])
        self.raw_pub.publish(raw_msg)
        self.rect_pub.publish(rect_msg)
        if camera is not None:
            info = model_to_camera_info(camera, header)
        else:
            info = CameraInfo(header=header, width=rgb.shape[1], height=rgb.shape[0], distortion_model="plumb_bob")
        self.info_pub.publish(info)

    def _on_set_camera_info(self, request) -> SetCameraInfoResponse:
        """camera_calibration's COMMIT: check, write ~camera_info_file, use it; a bad one is refused."""
        name = rospy.get_name()
        try:
            camera = camera_info_to_model(request.camera_info)
            with self._lock:
                size = self._latest_size
            expected = size or ((self.camera.width, self.camera.height) if self.camera else None)
            if expected is not None and (camera.width, camera.height) != expected:
                raise InputError(f"calibration is for {camera.width}x{camera.height} but the camera delivers "
                                 f"{expected[0]}x{expected[1]}")
            camera = dataclasses.replace(camera, name=self.camera.name if self.camera else self.frame_id)
            save_camera_info(camera, self.camera_info_path)
        except (InputError, ConfigError) as err:
            rospy.logwarn("%s: set_camera_info refused: %s", name, err)
            return SetCameraInfoResponse(success=False, status_message=str(err))
        self._use_calibration(camera)
        rospy.loginfo("%s: new calibration (fx %.2f, fy %.2f, cx %.2f, cy %.2f px) written to %s", name, camera.fx,
                      camera.fy, camera.cx, camera.cy, self.camera_info_path)
        return SetCameraInfoResponse(success=True, status_message=f"written to {self.camera_info_path}")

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
