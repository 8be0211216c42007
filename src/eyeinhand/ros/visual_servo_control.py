"""visual_servo_control_node: image-based visual servoing of the fruit's centre (paper 2.1.4, 3.3.4).

The control law v = -lambda L^+ (s - s*) runs in :mod:`eyeinhand.servo` (ViSP or numpy backend);
this class only converts messages, keeps the depth estimate and publishes.

Parameters (private, defaults and ranges in config/visual_servo_control.yaml): backend,
allow_backend_fallback, gain, lambda, lambda_zero, lambda_infinity, slope_zero, interaction,
pinv_threshold, initial_depth_m, min_depth_m, max_depth_m, depth_timeout_s, max_linear_speed_mps,
max_angular_speed_rps, streaming, auto_initialize, rate_hz, feature_timeout_s, base_frame,
camera_frame, tf_timeout_s.

Subscribes:
  camera_info (sensor_msgs/CameraInfo): intrinsics for eq. (8)-(9); K[0] == 0 means uncalibrated:
      the node refuses to servo and says why.
  features (eyeinhand/FruitFeatures): the fruit's centre of gravity, px (streaming mode).
  fruit_depth (geometry_msgs/PointStamped, optional): fruit centre in camera_frame, point.z = depth, m.
Publishes:
  ~camera_twist (geometry_msgs/TwistStamped, camera_frame): the saturated camera velocity at rate_hz
      while a task runs; a zero twist when the feature is lost, in error or older than feature_timeout_s.
Services:
  ~request_servo_velocity_vector (eyeinhand/RequestServoVelocityVector): request_message
      "initialize" (new task: desired feature at the principal point, Z = initial_depth_m), "cycle"
      (one control step for feature_x, feature_y [px], depth [m, 0 = own estimate]) or "stop" (end the
      task, publish one zero twist). Errors come back in the error field.
tf: base_frame -> camera_frame (depth by the camera's travel along its optical axis).
"""
from __future__ import annotations

import math
import threading

import numpy as np
import rospy
import tf2_ros
from geometry_msgs.msg import PointStamped, TwistStamped
from sensor_msgs.msg import CameraInfo

from eyeinhand import config
from eyeinhand.errors import EyeInHandError, InputError
from eyeinhand.msg import FruitFeatures
from eyeinhand.ros.conversions import TF_ERRORS, camera_info_to_model, transform_to_arrays
from eyeinhand.ros.params import read_private
from eyeinhand.servo.backends import BACKENDS, IbvsLaw, load_visp_module
from eyeinhand.servo.depth import DepthEstimator
from eyeinhand.servo.ibvs import Gain, InteractionType, LawSettings, saturate
from eyeinhand.srv import RequestServoVelocityVector, RequestServoVelocityVectorResponse

CONFIG = "visual_servo_control"
P = config.Param
SPEC = [
    P("backend", str, "control-law backend", choices=BACKENDS),
    P("allow_backend_fallback", bool, "use numpy when the ViSP extension cannot load"),
    P("gain", str, "gain type", choices=("constant", "adaptive")),
    P("lambda", float, "constant gain, 1/s, (0, 1]", 1e-9, 1.0),
    P("lambda_zero", float, "adaptive gain at 0, 1/s, (0, 1]", 1e-9, 1.0),
    P("lambda_infinity", float, "adaptive gain at infinity, 1/s, (0, 1]", 1e-9, 1.0),
    P("slope_zero", float, "adaptive gain slope at 0", 1e-9),
    P("interaction", str, "interaction matrix type", choices=tuple(t.value for t in InteractionType)),
    P("pinv_threshold", float, "pseudo-inverse threshold, relative", 0.0, 0.999),
    P("initial_depth_m", float, "Z0, m", 1e-3, 100.0),
    P("min_depth_m", float, "lowest depth estimate, m", 1e-3, 100.0),
    P("max_depth_m", float, "highest depth estimate, m", 1e-3, 100.0),
    P("depth_timeout_s", float, "max age of fruit_depth, s", 0.0, 60.0),
    P("max_linear_speed_mps", float, "saturation of |v|, m/s", 1e-6, 1.0),
    P("max_angular_speed_rps", float, "saturation of |w|, rad/s", 1e-6, 10.0),
    P("streaming", bool, "publish ~camera_twist from the features stream"),
    P("auto_initialize", bool, "start a task when calibration arrives"),
    P("rate_hz", float, "streaming control rate, Hz", 0.1, 1000.0),
    P("feature_timeout_s", float, "max age of features, s", 1e-3, 60.0),
    P("base_frame", str, "fixed frame for odometry"),
    P("camera_frame", str, "camera optical frame"),
    P("tf_timeout_s", float, "tf lookup timeout, s", 0.0, 5.0),
]
REQUESTS = ("initialize", "cycle", "stop")


def build_gain(cfg: dict) -> Gain:
    if cfg["gain"] == "constant":
        return Gain.constant(cfg["lambda"])
    return Gain.adaptive(cfg["lambda_zero"], cfg["lambda_infinity"], cfg["slope_zero"])


class VisualServoControlNode:
    """The visual servo control node; see the module docstring for its ROS interface."""

    def __init__(self):
        cfg = self.cfg = read_private(CONFIG, SPEC)
        self.gain = build_gain(cfg)  # ConfigError (lambda outside (0, 1], ...) stops the node
        self.interaction = InteractionType.parse(cfg["interaction"])
        self.depth = DepthEstimator(cfg["initial_depth_m"], cfg["min_depth_m"], cfg["max_depth_m"])
        self.backend = cfg["backend"]
        if self.backend == "visp":
            try:
                load_visp_module()
            except EyeInHandError as err:
                if not cfg["allow_backend_fallback"]:
                    raise EyeInHandError(f"{err} (or set ~allow_backend_fallback: true)") from None
                rospy.logwarn("visual servo: %s; falling back to the numpy backend", err)
                self.backend = "numpy"
        self._lock = threading.Lock()
        self._camera = None
        self._camera_problem = "no camera_info received yet"
        self._law: IbvsLaw | None = None
        self._active = False
        self._features: FruitFeatures | None = None
        self._features_received = None
        self._fruit_depth: PointStamped | None = None

        self.tf_buffer = tf2_ros.Buffer()
        self.tf_listener = tf2_ros.TransformListener(self.tf_buffer)
        self.twist_pub = rospy.Publisher("~camera_twist", TwistStamped, queue_size=1)
        rospy.Subscriber("camera_info", CameraInfo, self._on_camera_info, queue_size=1)
        rospy.Subscriber("fruit_depth", PointStamped, self._on_fruit_depth, queue_size=1)
        if cfg["streaming"]:
            rospy.Subscriber("features", FruitFeatures, self._on_features, queue_size=1)
            self._timer = rospy.Timer(rospy.Duration(1.0 / cfg["rate_hz"]), self._on_timer)
        self.service = rospy.Service("~request_servo_velocity_vector", RequestServoVelocityVector, self._on_request)
        rospy.loginfo("visual servo: ready (backend %s, %s gain, lambda %s, %s interaction matrix, Z0 %.2f m)",
                      self.backend, cfg["gain"], self.gain.lambda_ if cfg["gain"] == "constant" else "adaptive",
                      self.interaction.value, cfg["initial_depth_m"])

    # --- callbacks: store the latest message only --------------------------------------------------
    def _on_camera_info(self, msg: CameraInfo) -> None:
        try:
            camera = camera_info_to_model(msg).rectified()
        except InputError as err:
            with self._lock:
                self._camera, self._law, self._camera_problem = None, None, f"{err}: refusing to servo"
            rospy.logwarn_throttle(10.0, "visual servo: %s", self._camera_problem)
            return
        with self._lock:
            if camera == self._camera:
                return
            self._camera, self._camera_problem = camera, None
            self._law = None  # rebuilt for the new intrinsics at the next initialise
            active = self._active
            self._active = False
        rospy.loginfo("visual servo: calibration %dx%d fx %.1f fy %.1f cx %.1f cy %.1f px", camera.width,
                      camera.height, camera.fx, camera.fy, camera.cx, camera.cy)
        if active or self.cfg["auto_initialize"]:
            message = self.initialize()
            if message:
                rospy.logwarn("visual servo: %s", message)

    def _on_features(self, msg: FruitFeatures) -> None:
        with self._lock:
            self._features, self._features_received = msg, rospy.Time.now()

    def _on_fruit_depth(self, msg: PointStamped) -> None:
        with self._lock:
            self._fruit_depth = msg

    # --- the servo task ----------------------------------------------------------------------------
    def _camera_pose(self):
        """(position, quaternion) of camera_frame in base_frame, or None (throttled warning)."""
        try:
            tf = self.tf_buffer.lookup_transform(self.cfg["base_frame"], self.cfg["camera_frame"], rospy.Time(0),
                                                 rospy.Duration(self.cfg["tf_timeout_s"]))
        except TF_ERRORS as err:
            rospy.logwarn_throttle(10.0, "visual servo: no tf %s -> %s (%s); depth from the last estimate",
                                   self.cfg["base_frame"], self.cfg["camera_frame"], err)
            return None
        return transform_to_arrays(tf)

    def _measured_depth(self, now):
        """point.z of a fresh fruit_depth in camera_frame, else None."""
        with self._lock:
            msg = self._fruit_depth
        if msg is None:
            return None
        if msg.header.frame_id not in ("", self.cfg["camera_frame"]):
            rospy.logwarn_throttle(10.0, "visual servo: fruit_depth is in frame %r, expected %r; ignored",
                                   msg.header.frame_id, self.cfg["camera_frame"])
            return None
        if msg.header.stamp != rospy.Time() and (now - msg.header.stamp).to_sec() > self.cfg["depth_timeout_s"]:
            return None
        z = msg.point.z
        if not (math.isfinite(z) and z > 0.0):
            rospy.logwarn_throttle(10.0, "visual servo: fruit_depth z = %r m is not finite and > 0; ignored", z)
            return None
        return z

    def initialize(self) -> str:
        """Start a new task; returns '' or why it could not."""
        with self._lock:
            camera = self._camera
            if camera is None:
                return f"cannot initialise: {self._camera_problem}"
            try:
                law = IbvsLaw(LawSettings(camera, self.gain, self.interaction, self.cfg["pinv_threshold"]),
                              self.backend)
                law.set_desired([[camera.cx, camera.cy]], [self.cfg["initial_depth_m"]])
            except EyeInHandError as err:
                return f"cannot initialise: {err}"
            self._law = law
        pose = self._camera_pose()
        with self._lock:
            self.depth.reset(pose)
            self._active = True
        rospy.loginfo("visual servo: task initialised (desired feature %.1f, %.1f px, Z0 %.2f m, backend %s)",
                      camera.cx, camera.cy, self.cfg["initial_depth_m"], law.backend_name)
        return ""

    def stop(self) -> None:
        with self._lock:
            was_active, self._active = self._active, False
        if was_active:
            self.publish_zero(rospy.Time.now(), "task stopped")

    def cycle(self, u_px: float, v_px: float, depth_m: float | None, now):
        """One control step; returns (saturated velocity (6,), error (2,), depth estimate). Raises InputError."""
        with self._lock:
            law, active = self._law, self._active
        if not active or law is None:
            raise InputError("cycle before initialize: call the service with request_message 'initialize' first")
        if depth_m is None:
            depth_m = self._measured_depth(now)
        pose = self._camera_pose()
        with self._lock:
            estimate = self.depth.update(depth_m, pose)
        result = law.compute([[u_px, v_px]], [estimate.depth_m])
        velocity = saturate(result.velocity, self.cfg["max_linear_speed_mps"], self.cfg["max_angular_speed_rps"])
        return velocity, result.error, estimate

    # --- outputs -----------------------------------------------------------------------------------
    def _publish(self, velocity, stamp) -> None:
        msg = TwistStamped()
        msg.header.stamp = stamp
        msg.header.frame_id = self.cfg["camera_frame"]
        (msg.twist.linear.x, msg.twist.linear.y, msg.twist.linear.z,
         msg.twist.angular.x, msg.twist.angular.y, msg.twist.angular.z) = (float(c) for c in velocity)
        try:
            self.twist_pub.publish(msg)
        except rospy.ROSException as err:  # publisher already closed at shutdown
            rospy.logdebug("visual servo: twist not published: %s", err)

    def publish_zero(self, stamp, reason: str) -> None:
        rospy.logwarn_throttle(5.0, "visual servo: zero twist: %s", reason)
        self._publish(np.zeros(6), stamp)

    def _on_timer(self, _event) -> None:
        with self._lock:
            active, features, received = self._active, self._features, self._features_received
            camera = self._camera
        if not active:
            return
        now = rospy.Time.now()
        if camera is None:
            self.publish_zero(now, self._camera_problem)
            return
        if features is None:
            self.publish_zero(now, "no features received yet")
            return
        stamp = features.header.stamp if features.header.stamp != rospy.Time() else received
        age_s = (now - stamp).to_sec()
        if age_s > self.cfg["feature_timeout_s"]:
            self.publish_zero(now, f"features are {age_s:.2f} s old (timeout {self.cfg['feature_timeout_s']} s)")
            return
        if features.error or not features.found:
            self.publish_zero(stamp, f"feature lost ({features.error or 'no fruit found'})")
            return
        if (features.image_width, features.image_height) not in ((0, 0), (camera.width, camera.height)):
            self.publish_zero(stamp, f"features are from a {features.image_width}x{features.image_height} image, "
                                     f"the calibration is {camera.width}x{camera.height}")
            return
        try:
            velocity, _, _ = self.cycle(features.cog_x, features.cog_y, None, now)
        except EyeInHandError as err:
            self.publish_zero(stamp, str(err))
            return
        self._publish(velocity, stamp)

    def _on_request(self, req) -> RequestServoVelocityVectorResponse:
        res = RequestServoVelocityVectorResponse(initialized=self._active, found_vector=False,
                                                 servo_velocity_vector=[0.0] * 6, error="")
        if req.request_message == "initialize":
            res.error = self.initialize()
            res.initialized = not res.error
        elif req.request_message == "stop":
            self.stop()
            res.initialized = False
        elif req.request_message == "cycle":
            depth = None
            if req.depth != 0.0:
                if not (math.isfinite(req.depth) and req.depth > 0.0):
                    res.error = f"depth = {req.depth!r} m must be finite and > 0 (or 0 for the node's own estimate)"
                    rospy.logwarn("visual servo: %s", res.error)
                    return res
                depth = req.depth
            try:
                velocity, error, _ = self.cycle(req.feature_x, req.feature_y, depth, rospy.Time.now())
            except EyeInHandError as err:
                res.error = str(err)
                rospy.logwarn_throttle(2.0, "visual servo: cycle refused: %s", err)
                return res
            res.found_vector = True
            res.servo_velocity_vector = [float(c) for c in velocity]
            res.error_x, res.error_y = float(error[0]), float(error[1])
        else:
            res.error = f"unknown request_message {req.request_message!r}; expected one of {', '.join(REQUESTS)}"
            rospy.logwarn("visual servo: %s", res.error)
        res.initialized = self._active
        return res

    def shutdown(self) -> None:
        """Leave the arm safe: a last zero twist if a task was running."""
        self.stop()


def main() -> None:
    from eyeinhand.ros.node import main as node_main

    node_main("visual_servo_control_node", VisualServoControlNode)
