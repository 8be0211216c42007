"""lsd_slam: semi-dense direct SLAM on the hand camera (paper 2.1.6, 4.3), our Python LSD-SLAM.

Parameters (defaults and ranges in config/lsd_slam.yaml)
    ~mode (str): monocular (relative scale, LSD-SLAM) or kinematic (poses from tf, metric depth).
    ~width, ~height (int, px): working resolution (the 640x480 input is box-averaged to it).
    ~minUseGrad, ~cameraPixelNoise, ~KFUsageWeight, ~KFDistWeight, ~useSubpixelStereo,
    ~depthSmoothingFactor, ~trackingMinLevel, ~trackingMaxLevel: LSD-SLAM's parameters.
    ~shiftedWindows, ~propagationMaxDiff, ~fillHoles, ~edgeAwareFill, ~trackingEdgeRatio, ~trackingEdgeRadius,
    ~publishFilter, ~publishMinSupport, ~publishMaxRelStd, ~publishEdgeRatio, ~publishEdgeRadius: our stereo,
    propagation, hole-filling, tracking and keyframe-message variants (see config/lsd_slam.yaml).
    ~kinematic_refine (bool), ~kinematic_refine_max_m (m), ~kinematic_initial_depth_m (m).
    ~monocularInit (two_view | random), ~initMinFlowPx (px), ~initMaxFrames (int): how a monocular map
    starts (two_view publishes no pose until its corner geometry is solved: 0.55-0.6 s on the bench scans).
    ~lost_reinit_frames (int), ~seed (int).
    ~world_frame (str): pose frame in kinematic mode (base); ~camera_frame (str): eih_camera_optical.
    ~tf_timeout_s (s), ~keyframe_rate_hz (Hz), ~stats_period_s (s).

Subscribes
    image (sensor_msgs/Image, rgb8/bgr8/mono8), camera_info (sensor_msgs/CameraInfo): remap to the
    rectified hand camera. tf world_frame -> camera_frame at the image stamp (kinematic mode).

Publishes
    ~pose (geometry_msgs/PoseStamped): camera-to-world of every tracked frame (kinematic: in
    world_frame; monocular: in the first keyframe's frame, named ``lsd_slam_world``).
    ~keyframes (eyeinhand/Keyframe, LSD layout): the current keyframe after depth updates (at most
    keyframe_rate_hz in ROS time, so sim time under /use_sim_time) and each keyframe once more when it
    is finished.
    ~graph (eyeinhand/KeyframeGraph, LSD layout): all keyframe poses and constraints, on each new keyframe.

Each image is processed as it arrives, by one worker thread; an image that arrives while the worker
is busy replaces the waiting one (the older one is dropped and counted). Every ~stats_period_s the node
logs how many images it processed and dropped.

Bad input (no camera_info yet, a resolution change, tf gaps, lost tracking, textureless views) is
logged as one throttled line; the frame is skipped or the map re-initialised, and no NaN is published.
"""
from __future__ import annotations

import math
import threading

import numpy as np
import rospy
import tf2_ros
from geometry_msgs.msg import PoseStamped
from sensor_msgs.msg import CameraInfo, Image

from eyeinhand.config import Param
from eyeinhand.errors import InputError
from eyeinhand.msg import Keyframe as KeyframeMsg
from eyeinhand.msg import KeyframeGraph
from eyeinhand.ros.conversions import camera_info_to_model, image_to_rgb, lookup_matrix, matrix_to_pose_stamped
from eyeinhand.ros.params import read_private
from eyeinhand.slam import messages
from eyeinhand.slam.system import SLAM_SPEC, SlamSystem, slam_params

NODE_SPEC = (
    Param("world_frame", str, "frame of ~pose in kinematic mode"),
    Param("camera_frame", str, "camera optical frame (tf target)"),
    Param("tf_timeout_s", float, "tf lookup timeout, s", 0.0, 5.0),
    Param("keyframe_rate_hz", float, "maximum ~keyframes rate, Hz", 0.1, 100.0),
    Param("stats_period_s", float, "period of the processed/dropped images log line, s of ROS time", 1.0, 3600.0),
)
MONOCULAR_FRAME = "lsd_slam_world"


# --- message conversions (the bridge uses them too) -------------------------------------------------------
def keyframe_to_msg(data: messages.KeyframeData) -> KeyframeMsg:
    return KeyframeMsg(id=data.id, time=data.time, isKeyframe=data.is_keyframe,
                       camToWorld=[float(v) for v in data.cam_to_world], fx=data.fx, fy=data.fy, cx=data.cx,
                       cy=data.cy, height=data.height, width=data.width, pointcloud=data.pointcloud)


def msg_to_keyframe(msg: KeyframeMsg) -> messages.KeyframeData:
    if len(msg.camToWorld) != 7:
        raise InputError(f"keyframe {msg.id}: camToWorld needs 7 values, got {len(msg.camToWorld)}")
    return messages.KeyframeData(msg.id, msg.time, msg.isKeyframe, np.asarray(msg.camToWorld, np.float64), msg.fx,
                                 msg.fy, msg.cx, msg.cy, msg.height, msg.width, bytes(msg.pointcloud))


def graph_to_msg(data: messages.GraphData) -> KeyframeGraph:
    return KeyframeGraph(numFrames=data.num_frames, frameData=data.frame_data, numConstraints=data.num_constraints,
                         constraintsData=data.constraints_data)


def msg_to_graph(msg: KeyframeGraph) -> messages.GraphData:
    return messages.GraphData(msg.numFrames, bytes(msg.frameData), msg.numConstraints, bytes(msg.constraintsData))


def keyframe_data(kf, is_keyframe: bool = True) -> messages.KeyframeData:
    """A SLAM keyframe (eyeinhand.slam.system.Keyframe) -> message fields."""
    idepth, var, grey = kf.arrays()
    cam = kf.camera
    return messages.make_keyframe(kf.id, kf.stamp, kf.cam_to_world, (cam.fx, cam.fy, cam.cx, cam.cy), idepth, var,
                                  grey, is_keyframe, prefiltered=kf.prefiltered)


class LsdSlamNode:
    """The ROS face of :class:`eyeinhand.slam.system.SlamSystem` (interface in the module docstring)."""

    def __init__(self):
        spec = tuple(SLAM_SPEC) + NODE_SPEC
        values = read_private("lsd_slam", spec)
        self.slam_params = slam_params({p.name: values[p.name] for p in SLAM_SPEC}, where=rospy.get_name())
        self.p = values
        self.kinematic = self.slam_params["mode"] == "kinematic"
        self.name = rospy.get_name()
        self.tf_buffer = tf2_ros.Buffer(cache_time=rospy.Duration(30.0))
        self.tf_listener = tf2_ros.TransformListener(self.tf_buffer)
        self.slam: SlamSystem | None = None
        self._lock = threading.Lock()
        self._new_image = threading.Condition(self._lock)
        self._stopping = False
        self._image: Image | None = None
        self._info: CameraInfo | None = None
        self._camera = None
        self._last_kf_pub = -math.inf  # ROS time of the last ~keyframes message, s
        self._published_final: set[int] = set()
        self._warned: set[str] = set()  # causes of non-finite output already warned about
        self.frames_processed = 0
        self.images_dropped = 0
        self._stats = (0, 0)  # (processed, dropped) at the last stats line
        self.pose_pub = rospy.Publisher("~pose", PoseStamped, queue_size=10)
        self.keyframe_pub = rospy.Publisher("~keyframes", KeyframeMsg, queue_size=20)
        self.graph_pub = rospy.Publisher("~graph", KeyframeGraph, queue_size=5, latch=True)
        self.info_sub = rospy.Subscriber("camera_info", CameraInfo, self._on_info, queue_size=1)
        self.image_sub = rospy.Subscriber("image", Image, self._on_image, queue_size=1, buff_size=1 << 24)
        self.worker = threading.Thread(target=self._work, name="lsd_slam_worker", daemon=True)
        self.worker.start()
        self.stats_timer = rospy.Timer(rospy.Duration(self.p["stats_period_s"]), self._log_stats)
        rospy.loginfo("%s: %s mode at %dx%d", self.name, self.slam_params["mode"], self.slam_params["width"],
                      self.slam_params["height"])

    # callbacks only store the latest message; the worker takes it
    def _on_image(self, msg: Image) -> None:
        with self._lock:
            if self._image is not None:
                self.images_dropped += 1
            self._image = msg
            self._new_image.notify()

    def _work(self) -> None:
        while True:
            with self._lock:
                self._new_image.wait_for(lambda: self._image is not None or self._stopping)
                if self._stopping:
                    return
            self._step()

    def _log_stats(self, _event=None) -> None:
        with self._lock:
            processed, dropped = self.frames_processed, self.images_dropped
        p0, d0 = self._stats
        self._stats = (processed, dropped)
        rospy.loginfo(f"{self.name}: {processed - p0} images processed, {dropped - d0} dropped in the last "
                      f"{self.p['stats_period_s']:g} s")

    def _on_info(self, msg: CameraInfo) -> None:
        with self._lock:
            self._info = msg

    def _camera_pose(self, stamp) -> np.ndarray | None:
        try:
            return lookup_matrix(self.tf_buffer, self.p["world_frame"], self.p["camera_frame"], stamp,
                                 self.p["tf_timeout_s"])
        except InputError as err:
            rospy.logwarn_throttle(5.0, f"{self.name}: no camera pose at the image stamp ({err}); frame skipped")
            return None

    def _update_camera(self, info: CameraInfo | None) -> bool:
        if info is None:
            rospy.logwarn_throttle(5.0, f"{self.name}: no camera_info received yet; images are skipped")
            return False
        try:
            camera = camera_info_to_model(info).rectified()
        except InputError as err:
            rospy.logwarn_throttle(5.0, f"{self.name}: camera_info rejected: {err}")
            return False
        if camera != self._camera:
            if self._camera is not None:
                rospy.logwarn(f"{self.name}: camera changed to {camera.width}x{camera.height}; map re-initialised")
            self._camera = camera
            self.slam = SlamSystem(self.slam_params, camera)
            self._published_final.clear()
        return True

    def _step(self) -> None:
        with self._lock:
            msg, self._image = self._image, None
            info = self._info
        if msg is None or rospy.is_shutdown():
            return
        if not self._update_camera(info):
            return
        try:
            rgb = image_to_rgb(msg)
            pose_wc = None
            if self.kinematic:
                pose_wc = self._camera_pose(msg.header.stamp)
                if pose_wc is None:
                    return
            result = self.slam.process(rgb, msg.header.stamp.to_sec(), pose_wc)
        except InputError as err:
            rospy.logwarn_throttle(5.0, f"{self.name}: image rejected: {err}")
            return
        with self._lock:
            self.frames_processed += 1
        if result.message:
            rospy.logwarn_throttle(2.0, f"{self.name}: {result.message}")
        if result.info:
            rospy.loginfo_throttle(2.0, f"{self.name}: {result.info}")
        if result.pose_wc is not None and self._finite("pose", result.pose_wc):
            frame = self.p["world_frame"] if self.kinematic else MONOCULAR_FRAME
            self.pose_pub.publish(matrix_to_pose_stamped(result.pose_wc, frame, msg.header.stamp))
        self._publish_map(result)

    def _finite(self, cause: str, values) -> bool:
        """True if ``values`` are all finite; else warn once for ``cause`` (the node keeps serving)."""
        if np.isfinite(values).all():
            return True
        if cause not in self._warned:
            self._warned.add(cause)
            rospy.logwarn(f"{self.name}: non-finite {cause} not published (further ones are dropped silently)")
        return False

    def _kf_finite(self, kf) -> bool:
        # camToWorld goes out as float32: a finite float64 Sim(3) can still overflow there
        with np.errstate(over="ignore", invalid="ignore"):
            values = kf.cam_to_world.to_lsd()
        return self._finite("keyframe camToWorld", values)

    def _publish_map(self, result) -> None:
        slam = self.slam
        if result.new_keyframe:
            # the finished keyframes' final depth maps, once each, then the graph (finite poses only)
            for kf in slam.keyframes:
                if kf.final is not None and kf.id not in self._published_final:
                    self._published_final.add(kf.id)
                    if self._kf_finite(kf):
                        self.keyframe_pub.publish(keyframe_to_msg(keyframe_data(kf)))
            frames = [(kf.id, kf.cam_to_world) for kf in slam.keyframes if self._kf_finite(kf)]
            self.graph_pub.publish(graph_to_msg(messages.make_graph(frames, slam.constraints)))
        # the cap holds in ROS time (sim time under /use_sim_time), whatever the real-time factor;
        # a clock that jumps back (a bag played again) starts the interval afresh
        now = rospy.get_time()
        if now < self._last_kf_pub:
            self._last_kf_pub = now - 1.0 / self.p["keyframe_rate_hz"]
        if result.keyframe is not None and (result.new_keyframe or now - self._last_kf_pub >= 1.0 / self.p[
                "keyframe_rate_hz"]):
            if self._kf_finite(result.keyframe):
                self.keyframe_pub.publish(keyframe_to_msg(keyframe_data(result.keyframe)))
            self._last_kf_pub = now

    def shutdown(self) -> None:
        self.stats_timer.shutdown()
        with self._lock:
            self._stopping = True
            self._new_image.notify()
