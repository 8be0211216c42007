"""world_model: fruit hypotheses in base fused from the fruit detections of many views, kept per plant in SQLite.

The fusion is eyeinhand.world.model.WorldModel (ROS-free); this node feeds it and serves its map.

Parameters (defaults and ranges in config/world_model.yaml)
    The fusion's (eyeinhand.world.model.SPEC): ~centre_sigma_px (px), ~centre_sigma_fraction,
    ~depth_sigma_m (m), ~depth_sigma_fraction, ~nominal_radius_m (m), ~size_depth_sigma_fraction,
    ~min_ray_spread_deg (deg), ~association_gate, ~merge_gate (sigma), ~drop_after_misses (views),
    ~visibility_margin_px (px), ~visibility_max_range_m (m), ~revisit_sigma_m (m), ~stem_gate_m (m),
    ~stem_angle_gate_deg (deg), ~stem_extent_margin_m (m), ~border_margin_px (px),
    ~cut_centre_sigma_fraction, ~overlap_merge_fraction, ~confirm_min_seen (frames),
    ~confirm_radius_range_m (m), ~confirm_max_sigma_m (m), ~plant_position_m (m, launch arg
    plant_position), ~plant_radius_m (m).
    The node's: ~plant_id (str), ~db_path (str, the SQLite map file), ~load_on_start (bool: start
    from the plant's stored map), ~base_frame (str), ~tf_timeout_s (s), ~update_rate_hz (Hz),
    ~queue_size (messages), ~save_period_s (s), ~marker_alpha.

Subscribes
    fruit_detections (eyeinhand/FruitDetections): every fruit region and stem of one image (remap to
    fruit_detection_node/detections); header.frame_id is the image's optical frame, looked up in tf
    (base_frame <- frame) at header.stamp.
    camera_info (sensor_msgs/CameraInfo): the intrinsics of those images (the rectified camera's P).

Publishes
    ~map (eyeinhand/WorldMap, latched, in base_frame): every fruit and stem, after each update.
    ~markers (visualization_msgs/MarkerArray, latched, in base_frame): ns fruits (a SPHERE per fruit,
    its diameter, coloured by status: seen orange, attempted yellow, harvested green, failed red,
    unreachable grey), ns labels (TEXT_VIEW_FACING "id status"), ns stems (CYLINDER); a DELETEALL first.

Services
    ~query (eyeinhand/QueryWorldMap): the fruits with one of the given statuses (all when none); each
    says whether the map's evidence confirms it (``confirmed``, what a plant session plans with).
    ~set_status (eyeinhand/SetFruitStatus): sets a fruit's status (an id merged into another reaches the
    fruit that absorbed it) and saves the map file before the reply.

The map file is written on every status change, every save_period_s when the map changed, and at
shutdown, each write one transaction. A corrupt map file or one of a newer version stops the node
with one fatal line and is left untouched. Bad detections (NaN, impossible sizes, mismatched arrays)
are dropped with one throttled line; the map keeps every record it had.
"""
from __future__ import annotations

import collections
import math
import threading
import time

import numpy as np
import rospy
import tf2_ros
from geometry_msgs.msg import Point
from sensor_msgs.msg import CameraInfo
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from eyeinhand.config import Param
from eyeinhand.errors import EyeInHandError, InputError
from eyeinhand.msg import FruitDetections, FruitHypothesis, StemObstacle, WorldMap
from eyeinhand.ros.conversions import camera_info_to_model, lookup_matrix
from eyeinhand.ros.params import read_private
from eyeinhand.srv import QueryWorldMap, QueryWorldMapResponse, SetFruitStatus, SetFruitStatusResponse
from eyeinhand.world import model as world
from eyeinhand.world.store import MapStore

NODE_SPEC = (
    Param("plant_id", str, "key of the plant in the map file"),
    Param("db_path", str, "the SQLite map file"),
    Param("load_on_start", bool, "start from the plant's stored map"),
    Param("base_frame", str, "frame of the map and the markers"),
    Param("tf_timeout_s", float, "tf lookup timeout, s", 0.0, 10.0),
    Param("update_rate_hz", float, "fusion and publishing rate, Hz", 0.1, 100.0),
    Param("queue_size", int, "detection messages kept for the next update", 1, 10000),
    Param("save_period_s", float, "period of saving a changed map, s", 0.1, 3600.0),
    Param("marker_alpha", float, "opacity of the fruit spheres", 0.0, 1.0),
)

STATUS_COLOURS = {"seen": (1.0, 0.5, 0.0), "attempted": (1.0, 1.0, 0.0), "harvested": (0.0, 0.8, 0.0),
                  "failed": (1.0, 0.0, 0.0), "unreachable": (0.5, 0.5, 0.5)}


def detections_from_msg(msg: FruitDetections) -> list[world.Detection]:
    """eyeinhand/FruitDetections -> Detection records; InputError when the arrays do not line up."""
    count = len(msg.centre_x)
    arrays = {"centre_y": msg.centre_y, "area_px": msg.area_px, "bbox_x": msg.bbox_x, "bbox_y": msg.bbox_y,
              "bbox_width": msg.bbox_width, "bbox_height": msg.bbox_height, "ripeness": msg.ripeness}
    wrong = [name for name, values in arrays.items() if len(values) != count]
    if wrong or len(msg.depth) not in (0, count):
        raise InputError(f"detection arrays of different lengths ({count} centres; {', '.join(wrong) or 'depth'} "
                         "differ)")
    depth = msg.depth or (0.0,) * count
    return [world.Detection((msg.centre_x[i], msg.centre_y[i]), msg.area_px[i],
                            (msg.bbox_x[i], msg.bbox_y[i], msg.bbox_width[i], msg.bbox_height[i]), msg.ripeness[i],
                            None if depth[i] == 0.0 else depth[i]) for i in range(count)]


def stems_from_msg(msg: FruitDetections) -> list[world.StemDetection]:
    """The stem detections of an eyeinhand/FruitDetections; InputError when their arrays do not line up."""
    count = len(msg.stem_start_x)
    arrays = {"stem_start_y": msg.stem_start_y, "stem_end_x": msg.stem_end_x, "stem_end_y": msg.stem_end_y,
              "stem_width_px": msg.stem_width_px}
    wrong = [name for name, values in arrays.items() if len(values) != count]
    if wrong:
        raise InputError(f"stem arrays of different lengths ({count} starts; {', '.join(wrong)} differ)")
    return [world.StemDetection((msg.stem_start_x[i], msg.stem_start_y[i]), (msg.stem_end_x[i], msg.stem_end_y[i]),
                                msg.stem_width_px[i]) for i in range(count)]


def fruit_to_msg(fruit: world.FruitHypothesis) -> FruitHypothesis:
    return FruitHypothesis(id=fruit.id, position=Point(*map(float, fruit.position)),
                           covariance=[float(v) for v in np.ravel(fruit.covariance)], radius=float(fruit.radius_m),
                           ripeness=fruit.ripeness, times_seen=fruit.times_seen,
                           views=[Point(*v.camera_position) for v in fruit.views], status=fruit.status,
                           reason=fruit.reason, confirmed=fruit.confirmed,
                           last_update=rospy.Time.from_sec(max(fruit.last_update_s, 0.0)))


def stem_to_msg(stem: world.Stem) -> StemObstacle:
    return StemObstacle(id=stem.id, start=Point(*map(float, stem.start)), end=Point(*map(float, stem.end)),
                        radius=float(stem.radius_m))


def _z_to(direction: np.ndarray) -> tuple[float, float, float, float]:
    """Quaternion (x, y, z, w) turning +z onto ``direction`` (a unit vector)."""
    z = np.array([0.0, 0.0, 1.0])
    axis = np.cross(z, direction)
    s = float(np.linalg.norm(axis))
    if s < 1e-9:
        return (0.0, 0.0, 0.0, 1.0) if direction[2] > 0 else (1.0, 0.0, 0.0, 0.0)
    angle = math.atan2(s, float(z @ direction))
    x, y, zz = axis / s * math.sin(angle / 2)
    return float(x), float(y), float(zz), math.cos(angle / 2)


def markers_of(fruits, stems, frame_id: str, stamp, alpha: float) -> MarkerArray:
    """The map as rviz markers (namespaces in the module docstring), after one DELETEALL."""
    out = MarkerArray(markers=[Marker(action=Marker.DELETEALL)])
    out.markers[0].header.frame_id = frame_id
    for fruit in fruits:
        position = Point(*map(float, fruit.position))
        sphere = Marker(type=Marker.SPHERE, action=Marker.ADD, ns="fruits", id=fruit.id)
        sphere.pose.position = position
        sphere.scale.x = sphere.scale.y = sphere.scale.z = 2.0 * float(fruit.radius_m)
        sphere.color = ColorRGBA(*STATUS_COLOURS[fruit.status], alpha)
        label = Marker(type=Marker.TEXT_VIEW_FACING, action=Marker.ADD, ns="labels", id=fruit.id,
                       text=f"{fruit.id} {fruit.status}")
        label.pose.position = Point(position.x, position.y, position.z + 1.5 * float(fruit.radius_m))
        label.scale.z = 0.03
        label.color = ColorRGBA(1.0, 1.0, 1.0, 1.0)
        out.markers += [sphere, label]
    for stem in stems:
        axis = stem.end - stem.start
        length = float(np.linalg.norm(axis))
        cylinder = Marker(type=Marker.CYLINDER, action=Marker.ADD, ns="stems", id=stem.id)
        cylinder.pose.position = Point(*map(float, 0.5 * (stem.start + stem.end)))
        (cylinder.pose.orientation.x, cylinder.pose.orientation.y, cylinder.pose.orientation.z,
         cylinder.pose.orientation.w) = _z_to(axis / length)
        cylinder.scale.x = cylinder.scale.y = 2.0 * float(stem.radius_m)
        cylinder.scale.z = length
        cylinder.color = ColorRGBA(0.4, 0.8, 0.2, 1.0)
        out.markers.append(cylinder)
    for marker in out.markers[1:]:
        marker.header.frame_id, marker.header.stamp = frame_id, stamp
        if marker.type != Marker.CYLINDER:
            marker.pose.orientation.w = 1.0
    return out


class WorldModelNode:
    """Detections -> the plant's world map, its markers, the query and status services (module docstring)."""

    def __init__(self):
        self.p = read_private("world_model", NODE_SPEC)
        self.name = rospy.get_name()
        self.model = world.WorldModel(read_private("world_model", world.SPEC))
        self.store = MapStore(self.p["db_path"])
        if self.p["load_on_start"]:
            fruits, stems = self.store.load(self.p["plant_id"])
            self.model.restore(fruits, stems)
            rospy.loginfo(f"{self.name}: plant {self.p['plant_id']}: {len(fruits)} fruits and {len(stems)} stems "
                          f"from {self.store.path}")
        self._lock = threading.Lock()           # the queue and camera_info
        self._model_lock = threading.Lock()     # the model and the store
        self._queue: collections.deque = collections.deque(maxlen=self.p["queue_size"])
        self._info: CameraInfo | None = None
        self._dirty = False
        self._stamp = rospy.Time(0)
        self.tf_buffer = tf2_ros.Buffer(cache_time=rospy.Duration(60.0))
        self.tf_listener = tf2_ros.TransformListener(self.tf_buffer)
        self.map_pub = rospy.Publisher("~map", WorldMap, queue_size=1, latch=True)
        self.marker_pub = rospy.Publisher("~markers", MarkerArray, queue_size=1, latch=True)
        self.info_sub = rospy.Subscriber("camera_info", CameraInfo, self._on_info, queue_size=1)
        self.detections_sub = rospy.Subscriber("fruit_detections", FruitDetections, self._on_detections,
                                               queue_size=self.p["queue_size"])
        self.query_srv = rospy.Service("~query", QueryWorldMap, self._query)
        self.status_srv = rospy.Service("~set_status", SetFruitStatus, self._set_status)
        with self._model_lock:
            self._publish()
        self.update_timer = rospy.Timer(rospy.Duration(1.0 / self.p["update_rate_hz"]), self._update)
        self.save_timer = rospy.Timer(rospy.Duration(self.p["save_period_s"]), self._save_if_changed)

    def _on_info(self, msg: CameraInfo) -> None:
        with self._lock:
            self._info = msg

    def _on_detections(self, msg: FruitDetections) -> None:
        with self._lock:
            self._queue.append(msg)

    def _camera_pose(self, msg: FruitDetections) -> np.ndarray | None:
        """base_T_camera at the message's stamp (tf2 waits up to tf_timeout_s), None with a throttled warning."""
        try:
            return lookup_matrix(self.tf_buffer, self.p["base_frame"], msg.header.frame_id, msg.header.stamp,
                                 self.p["tf_timeout_s"])
        except InputError as err:
            rospy.logwarn_throttle(5.0, f"{self.name}: detections at {msg.header.stamp.to_sec():.3f} s skipped: {err}")
            return None

    def _update(self, _event=None) -> None:
        with self._lock:
            pending = list(self._queue)
            self._queue.clear()
            info = self._info
        if not pending:
            return
        if info is None:
            rospy.logwarn_throttle(5.0, f"{self.name}: {len(pending)} detection messages skipped: no camera_info yet")
            return
        changed = False
        for msg in pending:
            try:
                camera = camera_info_to_model(info).rectified()
                if (msg.image_width, msg.image_height) != (camera.width, camera.height):
                    raise InputError(f"detections of a {msg.image_width}x{msg.image_height} image, camera_info "
                                     f"{camera.width}x{camera.height}")
                detections, stems = detections_from_msg(msg), stems_from_msg(msg)
                base_T_camera = self._camera_pose(msg)
                if base_T_camera is None:
                    continue
                with self._model_lock:
                    self.model.update(world.View(msg.header.stamp.to_sec(), base_T_camera, camera), detections, stems)
                    self._stamp = max(self._stamp, msg.header.stamp)
                changed = True
            except InputError as err:
                rospy.logwarn_throttle(5.0, f"{self.name}: detections at {msg.header.stamp.to_sec():.3f} s "
                                            f"dropped: {err}")
        if changed:
            with self._model_lock:
                self._dirty = True
                self._publish()

    def _publish(self) -> None:
        """The map and the markers (the caller holds the model lock)."""
        fruits, stems = self.model.fruits(), self.model.stems()
        stamp = self._stamp if not self._stamp.is_zero() else rospy.Time.now()
        out = WorldMap(plant_id=self.p["plant_id"], fruits=[fruit_to_msg(f) for f in fruits],
                       stems=[stem_to_msg(s) for s in stems])
        out.header.frame_id, out.header.stamp = self.p["base_frame"], stamp
        self.map_pub.publish(out)
        self.marker_pub.publish(markers_of(fruits, stems, self.p["base_frame"], stamp, self.p["marker_alpha"]))

    def _save(self) -> None:
        """Write the plant's map (the caller holds the model lock); raises MapFileError or OSError."""
        self.store.save(self.p["plant_id"], self.model.fruits(), self.model.stems(), time.time())
        self._dirty = False

    def _save_if_changed(self, _event=None) -> None:
        with self._model_lock:
            if not self._dirty:
                return
            try:
                self._save()
            except (EyeInHandError, OSError) as err:
                rospy.logerr_throttle(30.0, f"{self.name}: map not saved to {self.store.path}: {err}")

    def _query(self, req) -> QueryWorldMapResponse:
        with self._model_lock:
            try:
                fruits = self.model.fruits(list(req.statuses) or None)
            except InputError as err:
                return QueryWorldMapResponse(fruits=[], error=str(err))
            return QueryWorldMapResponse(fruits=[fruit_to_msg(f) for f in fruits], error="")

    def _set_status(self, req) -> SetFruitStatusResponse:
        with self._model_lock:
            try:
                before = self.model.fruit(req.id)
                self.model.set_status(req.id, req.status, req.reason, rospy.Time.now().to_sec())
            except InputError as err:
                return SetFruitStatusResponse(success=False, error=str(err))
            try:
                self._save()
            except (EyeInHandError, OSError) as err:
                self.model.set_status(before.id, before.status, before.reason, before.last_update_s)
                return SetFruitStatusResponse(success=False, error=f"status not set: {err}")
            self._publish()
        rospy.loginfo(f"{self.name}: fruit {req.id} is {req.status}" + (f" ({req.reason})" if req.reason else ""))
        return SetFruitStatusResponse(success=True, error="")

    def shutdown(self) -> None:
        self.update_timer.shutdown()
        self.save_timer.shutdown()
        self._save_if_changed()
        with self._model_lock:
            self.store.close()
