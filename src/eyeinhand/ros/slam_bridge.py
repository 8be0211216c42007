"""slam_bridge: LSD-SLAM keyframes -> one PointCloud2 in the robot's base frame, and the fruit's depth.

Parameters (defaults and ranges in config/slam_bridge.yaml)
    ~scaledDepthVarTH, ~absDepthVarTH (float), ~minNearSupport (int), ~sparsifyFactor (int): the
    LSD-SLAM viewer's point filter (near support not applied to pixels the node's publishFilter kept).
    ~cloud_frame (str): frame of the cloud (base); ~slam_frame (str): frame of the keyframe poses
    (kinematic mode: base); ~camera_frame (str): optical frame of the images.
    ~max_points (int), ~publish_rate_hz (Hz), ~fruit_depth_rate_hz (Hz), ~fruit_depth_min_points (int),
    ~metric (bool): keyframes are metric (kinematic mode); required for fruit_depth. ~tf_timeout_s (s).
    ~ee_frame (str), ~path_max_points (int), ~path_min_step_m (m): the end-effector path marker (metric only).

Subscribes
    lsd_slam/keyframes (eyeinhand/Keyframe), lsd_slam/graph (eyeinhand/KeyframeGraph),
    image (sensor_msgs/Image) and camera_info (sensor_msgs/CameraInfo): the rectified hand camera,
    for the fruit mask (eyeinhand.detection.detect).

Publishes
    slam_pointcloud (sensor_msgs/PointCloud2, fields x y z rgb intensity, in cloud_frame): all
    keyframes' filtered points, re-transformed when the graph moves keyframes.
    fruit_depth (geometry_msgs/PointStamped, in the image's frame): the fruit centre ray at the
    robust depth of the metric map inside the detection mask (point.z = depth, m).
    ~markers (visualization_msgs/MarkerArray, in cloud_frame): ns ee_path (LINE_STRIP of ee_frame
    positions from tf) and ns servo_target (SPHERE at the fruit found by fruit_depth).

Malformed keyframes/graphs are dropped with one throttled line; no NaN/inf point is published.
"""
from __future__ import annotations

import threading

import numpy as np
import rospy
import tf2_ros
from geometry_msgs.msg import Point, PointStamped
from sensor_msgs.msg import CameraInfo, Image, PointCloud2, PointField
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from eyeinhand.config import Param
from eyeinhand.errors import InputError
from eyeinhand.msg import Keyframe as KeyframeMsg
from eyeinhand.msg import KeyframeGraph
from eyeinhand.ros.conversions import camera_info_to_model, image_to_rgb, lookup_matrix
from eyeinhand.ros.lsd_slam import msg_to_graph, msg_to_keyframe
from eyeinhand.ros.params import read_private
from eyeinhand.slam.bridge import CloudMap
from eyeinhand.slam.messages import ViewerFilter

SPEC = (
    Param("scaledDepthVarTH", float, "relative depth variance threshold", 0.0, 1e6),
    Param("absDepthVarTH", float, "absolute depth variance threshold", 0.0, 1e6),
    Param("minNearSupport", int, "consistent 3x3 neighbours needed (0..8)", 0, 8),
    Param("sparsifyFactor", int, "keep one point in this many", 1, 1000),
    Param("cloud_frame", str, "frame of slam_pointcloud"),
    Param("slam_frame", str, "frame of the keyframe poses"),
    Param("camera_frame", str, "optical frame of the images"),
    Param("max_points", int, "cap of the merged cloud", 1, 10_000_000),
    Param("publish_rate_hz", float, "cloud rate, Hz", 0.1, 50.0),
    Param("fruit_depth_rate_hz", float, "fruit depth rate, Hz", 0.1, 50.0),
    Param("fruit_depth_min_points", int, "map points in the mask needed for fruit_depth", 1, 100000),
    Param("metric", bool, "keyframes are metric (kinematic mode)"),
    Param("tf_timeout_s", float, "tf lookup timeout, s", 0.0, 5.0),
    Param("ee_frame", str, "end-effector frame drawn as a path (right_gripper)"),
    Param("path_max_points", int, "length of the end-effector path marker", 2, 100000),
    Param("path_min_step_m", float, "minimum end-effector motion before a path point is added, m", 0.0, 1.0),
)

_FIELDS = [PointField("x", 0, PointField.FLOAT32, 1), PointField("y", 4, PointField.FLOAT32, 1),
           PointField("z", 8, PointField.FLOAT32, 1), PointField("rgb", 12, PointField.FLOAT32, 1),
           PointField("intensity", 16, PointField.FLOAT32, 1)]
_DTYPE = np.dtype([("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("rgb", "<u4"), ("intensity", "<f4")])


def cloud_to_msg(points: np.ndarray, grey: np.ndarray, frame_id: str, stamp) -> PointCloud2:
    """(N, 3) float points and (N,) uint8 grey -> PointCloud2 (x y z rgb intensity); non-finite rows dropped."""
    ok = np.isfinite(points).all(axis=1)
    points, grey = points[ok], grey[ok]
    rec = np.zeros(len(points), _DTYPE)
    rec["x"], rec["y"], rec["z"] = points[:, 0], points[:, 1], points[:, 2]
    g = grey.astype(np.uint32)
    rec["rgb"] = (g << 16) | (g << 8) | g
    rec["intensity"] = grey.astype(np.float32)
    msg = PointCloud2(height=1, width=len(points), fields=_FIELDS, is_bigendian=False, point_step=_DTYPE.itemsize,
                      row_step=_DTYPE.itemsize * len(points), is_dense=True, data=rec.tobytes())
    msg.header.frame_id = frame_id
    msg.header.stamp = stamp
    return msg


class SlamBridgeNode:
    """Keyframes -> /slam_pointcloud, and fruit_depth (interface in the module docstring)."""

    def __init__(self):
        self.p = read_private("slam_bridge", SPEC)
        self.name = rospy.get_name()
        flt = ViewerFilter(self.p["scaledDepthVarTH"], self.p["absDepthVarTH"], self.p["minNearSupport"],
                           self.p["sparsifyFactor"])
        self.map = CloudMap(flt, self.p["max_points"])
        self._lock = threading.Lock()
        self._image: Image | None = None
        self._info: CameraInfo | None = None
        self._detector = None
        self.tf_buffer = tf2_ros.Buffer(cache_time=rospy.Duration(30.0))
        self.tf_listener = tf2_ros.TransformListener(self.tf_buffer)
        self.cloud_pub = rospy.Publisher("slam_pointcloud", PointCloud2, queue_size=2, latch=True)
        self.depth_pub = rospy.Publisher("fruit_depth", PointStamped, queue_size=5)
        self.marker_pub = rospy.Publisher("~markers", MarkerArray, queue_size=2)
        self._path: list[np.ndarray] = []
        self._target: np.ndarray | None = None
        self.kf_sub = rospy.Subscriber("lsd_slam/keyframes", KeyframeMsg, self._on_keyframe, queue_size=50)
        self.graph_sub = rospy.Subscriber("lsd_slam/graph", KeyframeGraph, self._on_graph, queue_size=5)
        self.info_sub = rospy.Subscriber("camera_info", CameraInfo, self._on_info, queue_size=1)
        self.image_sub = rospy.Subscriber("image", Image, self._on_image, queue_size=1, buff_size=1 << 24)
        self.cloud_timer = rospy.Timer(rospy.Duration(1.0 / self.p["publish_rate_hz"]), self._publish_cloud)
        self.depth_timer = rospy.Timer(rospy.Duration(1.0 / self.p["fruit_depth_rate_hz"]), self._fruit_depth)
        self._published_version = -1

    # keyframes and graphs are decoded on arrival (cheap: one filter pass per keyframe)
    def _on_keyframe(self, msg: KeyframeMsg) -> None:
        try:
            data = msg_to_keyframe(msg)
            with self._lock:
                self.map.add_keyframe(data)
        except (InputError, ValueError) as err:
            rospy.logwarn_throttle(5.0, f"{self.name}: keyframe {msg.id} dropped: {err}")

    def _on_graph(self, msg: KeyframeGraph) -> None:
        try:
            with self._lock:
                self.map.update_graph(msg_to_graph(msg))
        except (InputError, ValueError) as err:
            rospy.logwarn_throttle(5.0, f"{self.name}: graph dropped: {err}")

    def _on_image(self, msg: Image) -> None:
        with self._lock:
            self._image = msg

    def _on_info(self, msg: CameraInfo) -> None:
        with self._lock:
            self._info = msg

    def _lookup(self, target: str, source: str, stamp) -> np.ndarray | None:
        try:
            return lookup_matrix(self.tf_buffer, target, source, stamp, self.p["tf_timeout_s"])
        except InputError as err:
            rospy.logwarn_throttle(5.0, f"{self.name}: {err}")
            return None

    def _publish_cloud(self, _event=None) -> None:
        self._publish_markers()
        with self._lock:
            if self.map.version == self._published_version:
                return
            version = self.map.version
            points, grey = self.map.cloud()
        if self.p["cloud_frame"] != self.p["slam_frame"]:
            tf = self._lookup(self.p["cloud_frame"], self.p["slam_frame"], rospy.Time(0))
            if tf is None:
                return
            points = (points @ tf[:3, :3].T + tf[:3, 3]).astype(np.float32)
        self.cloud_pub.publish(cloud_to_msg(points, grey, self.p["cloud_frame"], rospy.Time.now()))
        self._published_version = version

    def _publish_markers(self) -> None:
        """The end-effector path (LINE_STRIP) and the servo target (the fruit from fruit_depth), in cloud_frame.

        Metric maps only: a monocular map's frame has no transform to the robot.
        """
        if not self.p["metric"]:
            return
        ee = self._lookup(self.p["cloud_frame"], self.p["ee_frame"], rospy.Time(0))
        if ee is not None and (not self._path or np.linalg.norm(ee[:3, 3] - self._path[-1]) >= self.p[
                "path_min_step_m"]):
            self._path.append(ee[:3, 3].copy())
            del self._path[:-self.p["path_max_points"]]
        markers = MarkerArray()
        stamp = rospy.Time.now()
        if len(self._path) >= 2:
            path = Marker(type=Marker.LINE_STRIP, action=Marker.ADD, ns="ee_path", id=0)
            path.header.frame_id, path.header.stamp = self.p["cloud_frame"], stamp
            path.pose.orientation.w = 1.0
            path.scale.x = 0.005
            path.color = ColorRGBA(1.0, 0.6, 0.0, 1.0)
            path.points = [Point(*map(float, p)) for p in self._path]
            markers.markers.append(path)
        if self._target is not None:
            target = Marker(type=Marker.SPHERE, action=Marker.ADD, ns="servo_target", id=1)
            target.header.frame_id, target.header.stamp = self.p["cloud_frame"], stamp
            target.pose.position = Point(*map(float, self._target))
            target.pose.orientation.w = 1.0
            target.scale.x = target.scale.y = target.scale.z = 0.03
            target.color = ColorRGBA(0.0, 1.0, 1.0, 0.8)
            markers.markers.append(target)
        if markers.markers:
            self.marker_pub.publish(markers)

    def _fruit_depth(self, _event=None) -> None:
        if not self.p["metric"]:
            return
        with self._lock:
            msg, self._image = self._image, None
            info = self._info
            empty = not self.map.keyframes
        if msg is None or info is None or empty:
            return
        try:
            camera = camera_info_to_model(info).rectified()
            rgb = image_to_rgb(msg)
            if (rgb.shape[1], rgb.shape[0]) != (camera.width, camera.height):
                raise InputError(f"image is {rgb.shape[1]}x{rgb.shape[0]}, camera_info {camera.width}x{camera.height}")
            if self._detector is None:
                from eyeinhand.detection import default_detector  # built once, on first use
                self._detector = default_detector()
            features = self._detector.detect(rgb, want_masks=True)
        except InputError as err:
            rospy.logwarn_throttle(5.0, f"{self.name}: fruit depth skipped: {err}")
            return
        mask = getattr(features, "mask", None)
        if not features.found or mask is None:
            return
        frame = msg.header.frame_id or self.p["camera_frame"]
        pose = self._lookup(self.p["slam_frame"], frame, msg.header.stamp)
        if pose is None:
            return
        with self._lock:
            try:
                result = self.map.fruit_depth(mask, camera, pose, min_points=self.p["fruit_depth_min_points"])
            except InputError as err:
                rospy.logwarn_throttle(5.0, f"{self.name}: fruit depth skipped: {err}")
                return
        if result is None or not np.isfinite(result.point_cam).all():
            return
        target = pose[:3, :3] @ result.point_cam + pose[:3, 3]  # slam_frame
        if self.p["cloud_frame"] != self.p["slam_frame"]:
            tf = self._lookup(self.p["cloud_frame"], self.p["slam_frame"], rospy.Time(0))
            target = None if tf is None else tf[:3, :3] @ target + tf[:3, 3]
        self._target = target
        out = PointStamped()
        out.header.stamp = msg.header.stamp
        out.header.frame_id = frame
        out.point.x, out.point.y, out.point.z = (float(v) for v in result.point_cam)
        self.depth_pub.publish(out)

    def shutdown(self) -> None:
        self.cloud_timer.shutdown()
        self.depth_timer.shutdown()
