"""``application_control_node``: the coordinating state machine of the harvest cycle (paper 2.1.1, 3.3.5).

The states live in :mod:`eyeinhand.harvest.states` (ROS-free); this module implements their ports
with ROS and runs the machine in a worker thread.

Published
    ``~current_state`` (eyeinhand/State, latched): on every transition (Error carries the cause as
    its description). ``~servo_result`` (std_msgs/String, latched JSON): how the last servo ended.
    ``~graph_dot`` (std_msgs/String, latched): the state machine in Graphviz DOT.
    ``~occupancy_markers`` (visualization_msgs/MarkerArray, latched): PlanView's occupancy grid in ``base``,
    occupied cells (leaf, stem) green, fruit cells red, after each map update.
Subscribed
    ``/state_machine_start`` (std_msgs/String, as in the 2015 code; data "start"), ``~change_state``
    (eyeinhand/ChangeState: force a state by label), ``features`` (eyeinhand/FruitFeatures),
    ``camera_info`` (sensor_msgs/CameraInfo), ``fruit_depth`` (geometry_msgs/PointStamped, optional),
    ``robot/limb/right/endpoint_state`` (baxter_core_msgs/EndpointState),
    ``robot_control_right_arm/servo_status`` (std_msgs/String), ``robot_control_right_arm/status``
    (actionlib_msgs/GoalStatusArray: the MoveArm server's 5 Hz status, the controller's heartbeat),
    ``lsd_slam/keyframes`` (eyeinhand/Keyframe, optional: kinematic SLAM's metric depth, the view planner's
    map; with the detector's fruit box of the nearest features, config/views.yaml);
    the plant session's (``detections``, the world map): :mod:`eyeinhand.ros.plant_ports`.
Services
    ``~start`` (std_srvs/Trigger), ``~pause_request`` (eyeinhand/PauseRequest: the arm holds while
    paused), ``~reset`` (eyeinhand/ResetScene, in Ready only: the next trial of a persistent benchmark run, see
    :meth:`ApplicationControlNode.reset`; ``seed`` is the simulator's business and not used here);
    uses ``request_servo_velocity_vector`` (eyeinhand/RequestServoVelocityVector).
    ``ExternalTools/right/PositionKinematicsNode/IKService`` (baxter_core_msgs/SolvePositionIK): only
    to check that a candidate servo approach is reachable.
Actions used
    ``robot_control_right_arm`` (eyeinhand/MoveArm); streams ``servo_set_goal`` (PoseStamped); ``servo_stop``
    (std_msgs/Empty) ends the stream at once when the features go stale (the controller's damped stop).
Parameters
    config/application_control.yaml (documented there); ``~camera_frame``, ``~tip_frame`` name the
    frames of the hand-eye transform; the plant session's: config/plant_session.yaml.
"""
from __future__ import annotations

import collections
import json
import math
import threading

import actionlib
import numpy as np
import rosgraph
import rospy
import tf2_ros
from actionlib_msgs.msg import GoalStatus, GoalStatusArray
from baxter_core_msgs.msg import EndpointState
from baxter_core_msgs.srv import SolvePositionIK, SolvePositionIKRequest
from geometry_msgs.msg import Point, PointStamped, PoseStamped
from sensor_msgs.msg import CameraInfo
from std_msgs.msg import ColorRGBA, Empty, String
from std_srvs.srv import Trigger, TriggerResponse
from visualization_msgs.msg import Marker, MarkerArray

from eyeinhand.errors import EyeInHandError, InputError
from eyeinhand.fsm import FSMError
from eyeinhand.harvest import plant_session, settings, views
from eyeinhand.harvest.machine import build_machine, initial_userdata
from eyeinhand.harvest.ports import Features, HarvestFault, MoveHandle, MoveOutcome
from eyeinhand.msg import ChangeState, FruitFeatures, MoveArmAction, MoveArmGoal, State
from eyeinhand.msg import Keyframe as KeyframeMsg
from eyeinhand.ros import conversions
from eyeinhand.ros.lsd_slam import msg_to_keyframe
from eyeinhand.ros.params import read_private
from eyeinhand.ros.plant_ports import RosPlantPorts
from eyeinhand.ros.services import PersistentService
from eyeinhand.srv import (
    PauseRequest,
    PauseRequestResponse,
    RequestServoVelocityVector,
    ResetScene,
    ResetSceneResponse,
)
from eyeinhand.viewplan.frames import keyframe_depth_frame
from eyeinhand.viewplan.grid import FRUIT, OCCUPIED

START_WORDS = ("start",)
TERMINAL = (GoalStatus.SUCCEEDED, GoalStatus.ABORTED, GoalStatus.PREEMPTED, GoalStatus.REJECTED,
            GoalStatus.RECALLED, GoalStatus.LOST)


class RosMove(MoveHandle):
    """A MoveArm goal sent through actionlib; ``done`` raises HarvestFault when the server dies meanwhile.

    actionlib servers publish their status at 5 Hz (actionlib_status_frequency): a server whose status was
    silent for ``silence_s`` (ROS time, s: controller_timeout_s) while the goal is active is taken for dead."""

    def __init__(self, client: actionlib.SimpleActionClient, target: np.ndarray, frame: str, silence_s: float):
        self.client = client
        self.silence_s = silence_s
        goal = MoveArmGoal(goal_pose=conversions.matrix_to_pose_stamped(target, frame, rospy.Time.now()))
        self._done = threading.Event()
        self._result = None
        self._state = None
        client.send_goal(goal, done_cb=self._on_done)

    def _on_done(self, state, result):
        self._state, self._result = state, result
        self._done.set()

    def server_problem(self) -> str | None:
        """Why the action server looks dead (its status connection closed, or no status heartbeat), or None."""
        action_client = self.client.action_client
        status = action_client.last_status_msg
        if status is None:
            return "it never published its status"
        server = status._connection_header["callerid"]
        if not any(c.callerid_pub == server for c in action_client.status_sub.impl.connections):
            return f"its node {server} closed the connection"
        silent = (rospy.Time.now() - status.header.stamp).to_sec()
        if silent > self.silence_s:
            return f"no status heartbeat from {server} for {silent:.1f} s"
        return None

    def done(self) -> bool:
        if self._done.is_set():
            return True
        problem = self.server_problem()
        if problem is not None:
            self.client.cancel_goal()  # in case it was only frozen: it must not resume the move
            raise HarvestFault(f"MoveArm server {rospy.resolve_name(self.client.action_client.ns)} died during "
                               f"the move: {problem}")
        return False

    def outcome(self) -> MoveOutcome:
        result = self._result
        message = (result.message if result is not None else "") or self.client.get_goal_status_text()
        if self._state == GoalStatus.SUCCEEDED and result is not None and result.goal_reached:
            return MoveOutcome(True, message)
        return MoveOutcome(False, message or f"MoveArm ended in state {self._state}",
                           preempted=self._state in (GoalStatus.PREEMPTED, GoalStatus.RECALLED))

    def cancel(self) -> None:
        if not self._done.is_set():
            self.client.cancel_goal()


class RosPorts(RosPlantPorts):
    """The harvest states' ports implemented with ROS topics, services, actions and tf (with the plant session's)."""

    def __init__(self, cfg: dict, camera_frame: str, tip_frame: str, base_frame: str):
        self.cfg = cfg
        self.camera_frame, self.tip_frame, self.base_frame = camera_frame, tip_frame, base_frame
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._paused = threading.Event()
        self._starts: collections.deque[str] = collections.deque()
        self._features: Features | None = None
        self._camera: tuple[float, float, float] | None = None
        self._camera_heard: float | None = None  # when the last camera_info arrived, s
        self._depth: tuple[float, float] | None = None  # (stamp, z)
        self._endpoints: collections.deque = collections.deque(maxlen=cfg["endpoint_history"])
        self._status = "idle"
        self._controller_heartbeat: float | None = None
        self._hand_eye: np.ndarray | None = None
        self._views = views.settings()
        self._recent_features: collections.deque = collections.deque(maxlen=self._views["features_kept"])
        self._depth_frames: collections.deque = collections.deque(maxlen=self._views["depth_frames_kept"])
        self.tf_buffer = tf2_ros.Buffer()
        self.tf_listener = tf2_ros.TransformListener(self.tf_buffer)
        self.master = rosgraph.Master(rospy.get_name())
        self.move_client = actionlib.SimpleActionClient("robot_control_right_arm", MoveArmAction)
        self.servo_service_name = "request_servo_velocity_vector"
        self.servo_service = PersistentService(self.servo_service_name, RequestServoVelocityVector)
        self.ik_service_name = "ExternalTools/right/PositionKinematicsNode/IKService"
        self.ik_service = PersistentService(self.ik_service_name, SolvePositionIK)
        self.goal_pub = rospy.Publisher("servo_set_goal", PoseStamped, queue_size=1)
        self.stop_pub = rospy.Publisher("servo_stop", Empty, queue_size=1, tcp_nodelay=True)
        self.map_pub = rospy.Publisher("~occupancy_markers", MarkerArray, queue_size=1, latch=True)
        rospy.Subscriber("features", FruitFeatures, self._on_features, queue_size=1)
        rospy.Subscriber("camera_info", CameraInfo, self._on_camera_info, queue_size=1)
        rospy.Subscriber("fruit_depth", PointStamped, self._on_depth, queue_size=1)
        rospy.Subscriber("robot/limb/right/endpoint_state", EndpointState, self._on_endpoint, queue_size=1)
        rospy.Subscriber("robot_control_right_arm/servo_status", String, self._on_status, queue_size=1)
        # the MoveArm server's status (5 Hz while the node runs): robot_control_right_arm's heartbeat
        rospy.Subscriber("robot_control_right_arm/status", GoalStatusArray, self._on_controller_status, queue_size=1)
        rospy.Subscriber("lsd_slam/keyframes", KeyframeMsg, self._on_keyframe, queue_size=20)
        self.init_plant(cfg["plant"])

    # --- inputs -----------------------------------------------------------------------------------
    def _on_features(self, msg: FruitFeatures) -> None:
        stamp = msg.header.stamp.to_sec() if msg.header.stamp else rospy.get_time()
        values = (msg.cog_x, msg.cog_y)
        found = bool(msg.found) and not msg.error and all(math.isfinite(v) for v in values)
        features = Features(stamp, found, msg.cog_x, msg.cog_y, int(msg.size_px),
                            (msg.bbox_x, msg.bbox_y, msg.bbox_width, msg.bbox_height),
                            int(msg.image_width) or 640, int(msg.image_height) or 480)
        with self._lock:
            self._features = features
            self._recent_features.append(features)

    def _on_keyframe(self, msg: KeyframeMsg) -> None:
        """A metric SLAM keyframe -> a depth frame, its fruit marked by the box of the features nearest in time."""
        with self._lock:
            recent = list(self._recent_features)
        near = min(recent, key=lambda f: abs(f.stamp_s - msg.time), default=None)
        gap_s = self._views["keyframe_feature_gap_s"]
        if near is not None and not (near.found and abs(near.stamp_s - msg.time) <= gap_s):
            near = None
        try:
            frame = keyframe_depth_frame(msg_to_keyframe(msg), near.bbox if near else None,
                                         (near.image_width, near.image_height) if near else (640, 480))
        except (InputError, ValueError) as err:
            rospy.logwarn_throttle(10.0, "%s: keyframe ignored: %s", rospy.get_name(), err)
            return
        with self._lock:
            self._depth_frames.append(frame)

    def _on_camera_info(self, msg: CameraInfo) -> None:
        with self._lock:
            self._camera_heard = rospy.get_time()  # the camera is alive, calibrated or not
        try:
            camera = conversions.camera_info_to_model(msg).rectified()
        except InputError as err:
            rospy.logwarn_throttle(10.0, "%s: camera_info ignored: %s", rospy.get_name(), err)
            return
        with self._lock:
            self._camera = (camera.fx, camera.cx, camera.cy)

    def _on_depth(self, msg: PointStamped) -> None:
        if msg.header.frame_id not in ("", self.camera_frame):
            rospy.logwarn_throttle(10.0, "%s: fruit_depth in frame %r ignored (expected %r)", rospy.get_name(),
                                   msg.header.frame_id, self.camera_frame)
            return
        with self._lock:
            self._depth = (rospy.get_time(), msg.point.z)

    def _on_endpoint(self, msg: EndpointState) -> None:
        try:
            pose = conversions.pose_to_matrix(msg.pose, "endpoint")
        except InputError:
            return
        stamp = msg.header.stamp.to_sec() if msg.header.stamp else rospy.get_time()
        with self._lock:
            self._endpoints.append((stamp, pose))

    def _on_status(self, msg: String) -> None:
        with self._lock:
            self._status = msg.data

    def _on_controller_status(self, msg: GoalStatusArray) -> None:
        with self._lock:
            self._controller_heartbeat = rospy.get_time()

    # --- control of the node ----------------------------------------------------------------------
    def request_start(self, text: str) -> None:
        """Queue a start; one already waiting absorbs it (a sender repeating its request while the machine is slow
        to leave Ready must not start a second cycle after the first)."""
        with self._lock:
            if not self._starts:
                self._starts.append(text)

    def set_paused(self, pause: bool) -> None:
        (self._paused.set if pause else self._paused.clear)()

    def stop(self) -> None:
        self._stop.set()

    def reset(self) -> None:
        """Forget the previous trial: queued starts, the last features, depth, endpoint states and SLAM frames
        (the next come from the new scene)."""
        with self._lock:
            self._starts.clear()
            self._features = None
            self._recent_features.clear()
            self._depth = None
            self._endpoints.clear()
            self._depth_frames.clear()

    # --- ports ------------------------------------------------------------------------------------
    def now(self) -> float:
        return rospy.get_time()

    def sleep(self, seconds: float) -> None:
        try:
            rospy.sleep(seconds)
        except rospy.ROSTimeMovedBackwardsException:
            pass
        except rospy.ROSInterruptException:
            self._stop.set()

    def shutdown_requested(self) -> bool:
        return self._stop.is_set() or rospy.is_shutdown()

    def paused(self) -> bool:
        return self._paused.is_set()

    def take_start_request(self) -> str | None:
        with self._lock:
            return self._starts.popleft() if self._starts else None

    def missing_requirements(self) -> list[str]:
        try:
            publishers, _, services = self.master.getSystemState()
        except Exception as err:  # master unreachable: socket errors of several kinds
            return [f"ROS master ({err})"]
        nodes = {n for _, names in publishers for n in names} | {n for _, names in services for n in names}
        topics = {t for t, names in publishers if names}
        service_names = {s for s, _ in services}
        missing = [f"node {n}" for n in self.cfg["required_nodes"] if n not in nodes]
        missing += [f"service {s}" for s in self.cfg["required_services"] if s not in service_names]
        missing += [f"service {s} (the plant session's)" for s in self.plant_services if s not in service_names]
        missing += [f"topic {t}" for t in self.cfg["required_topics"] if t not in topics]
        if not self.move_client.wait_for_server(rospy.Duration(0.05)):
            missing.append("action server robot_control_right_arm")
        if self._camera is None:
            missing.append("a calibrated camera_info")
        with self._lock:
            have_endpoint, have_features = bool(self._endpoints), self._features is not None
        if not have_endpoint:
            missing.append("data on robot/limb/right/endpoint_state")
        if not have_features:
            missing.append("data on features (fruit detection)")
        try:
            self.hand_eye()
        except HarvestFault as err:
            missing.append(str(err))
        return missing

    def hand_eye(self) -> np.ndarray:
        if self._hand_eye is None:
            try:
                self._hand_eye = conversions.lookup_matrix(self.tf_buffer, self.tip_frame, self.camera_frame,
                                                           rospy.Time(0), self.cfg["tf_timeout_s"])
            except InputError as err:
                raise HarvestFault(f"hand-eye transform: {err}") from None
        return self._hand_eye

    def endpoint(self) -> np.ndarray | None:
        with self._lock:
            return self._endpoints[-1][1].copy() if self._endpoints else None

    def endpoint_at(self, stamp_s: float) -> np.ndarray | None:
        with self._lock:
            history = list(self._endpoints)
        if not history:
            return None
        best = min(history, key=lambda item: abs(item[0] - stamp_s))
        return best[1].copy()

    def move_to(self, base_T_tip: np.ndarray) -> MoveHandle:
        if not self.move_client.wait_for_server(rospy.Duration(2.0)):
            raise HarvestFault("MoveArm action server robot_control_right_arm is not available")
        return RosMove(self.move_client, base_T_tip, self.base_frame, self.cfg["controller_timeout_s"])

    def reachable(self, base_T_tip: np.ndarray) -> bool:
        req = SolvePositionIKRequest(seed_mode=SolvePositionIKRequest.SEED_AUTO)
        req.pose_stamp.append(conversions.matrix_to_pose_stamped(base_T_tip, self.base_frame, rospy.Time.now()))
        try:
            resp = self.ik_service(req)
        except (rospy.ServiceException, rospy.ROSException) as err:
            raise HarvestFault(f"IK service {rospy.resolve_name(self.ik_service_name)} failed: {err}") from None
        return conversions.ik_first_solution(resp) is not None

    def send_servo_goal(self, base_T_tip: np.ndarray) -> None:
        self.goal_pub.publish(conversions.matrix_to_pose_stamped(base_T_tip, self.base_frame, rospy.Time.now()))

    def stop_servo(self) -> None:
        self.stop_pub.publish(Empty())

    def servo_status(self) -> str:
        with self._lock:
            return self._status

    def controller_heartbeat(self) -> float | None:
        with self._lock:
            return self._controller_heartbeat

    def latest_features(self) -> Features | None:
        with self._lock:
            return self._features

    def camera_silent_s(self) -> float | None:
        with self._lock:
            heard = self._camera_heard
        return None if heard is None else rospy.get_time() - heard

    def _call_servo(self, request: str, features: Features | None = None, depth: float = 0.0):
        try:
            if features is None:
                resp = self.servo_service(request_message=request)
            else:
                resp = self.servo_service(request_message=request, feature_x=features.cog_x,
                                          feature_y=features.cog_y, depth=depth)
        except (rospy.ServiceException, rospy.ROSException) as err:
            raise HarvestFault(f"visual servo service {rospy.resolve_name(self.servo_service_name)} failed: "
                               f"{err}") from None
        if resp.error:
            raise HarvestFault(f"visual servo {request}: {resp.error}")
        return resp

    def servo_initialize(self) -> None:
        self._call_servo("initialize")

    def servo_velocity(self, features: Features, depth_m: float) -> np.ndarray:
        resp = self._call_servo("cycle", features, depth_m)
        if not resp.found_vector or len(resp.servo_velocity_vector) != 6:
            raise HarvestFault("visual servo cycle returned no velocity vector")
        return np.asarray(resp.servo_velocity_vector, dtype=float)

    def camera_intrinsics(self) -> tuple[float, float, float]:
        with self._lock:
            if self._camera is None:
                raise HarvestFault("no calibrated camera_info received")
            return self._camera

    def fruit_depth(self) -> float | None:
        with self._lock:
            depth = self._depth
        if depth is None or rospy.get_time() - depth[0] > self.cfg["fruit_depth_timeout_s"]:
            return None
        return depth[1] if math.isfinite(depth[1]) and depth[1] > 0 else None

    def show_map(self, grid) -> None:
        markers = MarkerArray()
        for ns, state, colour in (("occupied", OCCUPIED, (0.2, 0.8, 0.2)), ("fruit", FRUIT, (0.9, 0.1, 0.1))):
            marker = Marker(type=Marker.CUBE_LIST, action=Marker.ADD, ns=ns, id=0)
            marker.header.frame_id, marker.header.stamp = self.base_frame, rospy.Time.now()
            marker.pose.orientation.w = 1.0
            marker.scale.x = marker.scale.y = marker.scale.z = grid.resolution
            marker.color = ColorRGBA(*colour, 0.8)
            marker.points = [Point(*map(float, c)) for c in grid.cells(state)]
            markers.markers.append(marker)
        self.map_pub.publish(markers)

    def depth_frames(self, since_s: float) -> list:
        with self._lock:
            return [f for f in self._depth_frames if f.stamp_s > since_s]

    def log(self, level: str, message: str) -> None:
        {"debug": rospy.logdebug, "info": rospy.loginfo, "warn": rospy.logwarn,
         "error": rospy.logerr}.get(level, rospy.loginfo)("%s: %s", rospy.get_name(), message)


class ApplicationControlNode:
    """The application control node; see the module docstring for its interface."""

    def __init__(self):
        cfg = settings.placed(read_private("application_control", settings.SPEC))
        cfg["plant"] = read_private("plant_session", plant_session.SPEC)  # the plant session's (its own file)
        self.cfg = cfg
        camera_frame = rospy.get_param("~camera_frame", "eih_camera_optical")
        tip_frame = rospy.get_param("~tip_frame", "right_gripper")
        base_frame = rospy.get_param("~base_frame", "base")
        self.ports = RosPorts(cfg, camera_frame, tip_frame, base_frame)
        try:
            self.machine = build_machine(self.ports, cfg, log=lambda m: rospy.logerr("%s: %s", rospy.get_name(), m))
        except (EyeInHandError, FSMError) as err:
            raise EyeInHandError(f"{rospy.get_name()}: {err}") from None
        if plant_session.uses_plant_session(self.machine.states):  # ColdBoot waits for the world model too
            self.ports.plant_services = [rospy.resolve_name(n) for n in plant_session.required_services(cfg["plant"])]
        self.state_pub = rospy.Publisher("~current_state", State, queue_size=10, latch=True)
        self.result_pub = rospy.Publisher("~servo_result", String, queue_size=1, latch=True)
        self.dot_pub = rospy.Publisher("~graph_dot", String, queue_size=1, latch=True)
        self.dot_pub.publish(String(data=self.machine.to_dot("application_control")))
        self.machine.register_start_cb(self._on_state)
        self.machine.register_transition_cb(self._on_transition)
        rospy.Subscriber("/state_machine_start", String, self._on_start_msg, queue_size=10)
        rospy.Subscriber("~change_state", ChangeState, self._on_change_state, queue_size=10)
        rospy.Service("~start", Trigger, self._on_start_srv)
        rospy.Service("~pause_request", PauseRequest, self._on_pause)
        rospy.Service("~reset", ResetScene, self._on_reset)
        self.thread = threading.Thread(target=self._run, name="state_machine", daemon=True)
        self.thread.start()

    def _on_state(self, label: str, userdata) -> None:
        description = self.machine.description_of(label)
        if label == "Error":
            description = str(userdata.get("error_cause") or "unknown cause")  # the cause, for logs and scoring
        msg = State(name=label, description=description)
        msg.header.stamp = rospy.Time.now()
        self.state_pub.publish(msg)
        rospy.loginfo("%s: state %s", rospy.get_name(), label)

    def _on_transition(self, from_label: str, outcome: str, to: str) -> None:
        if from_label in ("VisualServo", "LookAndMove") and outcome == "goal reached":
            result = dict(self.machine.userdata.get("servo_result") or {})
            if self.machine.userdata.get("view_search"):  # PlanView / MoveToSee before the servo
                result["view_search"] = self.machine.userdata.get("view_search")
            self.result_pub.publish(String(data=json.dumps(result)))
            rospy.loginfo("%s: visual servo ended: %s", rospy.get_name(), result)

    def _run(self) -> None:
        try:
            outcome = self.machine.execute()
            rospy.loginfo("%s: state machine ended: %s", rospy.get_name(), outcome)
        except FSMError as err:
            rospy.logerr("%s: state machine stopped: %s", rospy.get_name(), err)

    def _on_start_msg(self, msg: String) -> None:
        text = msg.data.strip()
        if text.lower() not in START_WORDS:
            rospy.logwarn("%s: /state_machine_start %r ignored; send 'start'", rospy.get_name(), msg.data[:60])
            return
        self._start(text)

    def _on_start_srv(self, req) -> TriggerResponse:
        accepted, message = self._start("start (service)")
        return TriggerResponse(success=accepted, message=message)

    def _start(self, text: str) -> tuple[bool, str]:
        label = self.machine.current_label()
        if label not in ("Ready", "ColdBoot"):
            message = f"start ignored: a cycle is running (state {label})"
            rospy.logwarn("%s: %s", rospy.get_name(), message)
            return False, message
        self.ports.request_start(text)
        return True, "cycle started" if label == "Ready" else "start queued until ColdBoot is done"

    def _on_change_state(self, msg: ChangeState) -> None:
        try:
            self.machine.request_transition(msg.state_label)
        except FSMError as err:
            rospy.logwarn("%s: change_state ignored: %s", rospy.get_name(), err)
            return
        rospy.loginfo("%s: forced change to %s", rospy.get_name(), msg.state_label)

    def _on_pause(self, req) -> PauseRequestResponse:
        self.ports.set_paused(bool(req.pause))
        text = "paused: the arm holds" if req.pause else "resumed"
        rospy.loginfo("%s: %s", rospy.get_name(), text)
        return PauseRequestResponse(paused=self.ports.paused(), message=text)

    def _on_reset(self, req) -> ResetSceneResponse:
        try:
            message = self.reset(req.scene_file)
        except EyeInHandError as err:
            rospy.logwarn("%s: reset refused: %s", rospy.get_name(), err)
            return ResetSceneResponse(success=False, message=f"reset refused: {err}", time_s=rospy.get_time())
        rospy.loginfo("%s: %s", rospy.get_name(), message)
        return ResetSceneResponse(success=True, message=message, time_s=rospy.get_time())

    def reset(self, scene_file: str) -> str:
        """The next trial in the same launch (in Ready only): the parameters read again (a benchmark sets a trial's
        approach speed or target tracking there), the plant position and home pose from ``scene_file``, the
        userdata as before the first cycle, the inputs of the previous trial dropped, and ``~servo_result``
        cleared (JSON null). EyeInHandError, changing nothing, when a cycle runs, the scene is bad or the
        transition table would change (that needs a new launch)."""
        label = self.machine.current_label()
        if label != "Ready":
            raise InputError(f"a cycle is running (state {label}): reset in Ready")
        cfg = settings.placed({**read_private("application_control", settings.SPEC), "scene_file": scene_file})
        if cfg["transitions_file"] != self.cfg["transitions_file"]:
            raise InputError(f"transitions_file {cfg['transitions_file']!r} differs from the running machine's "
                             f"{self.cfg['transitions_file']!r}: that needs a new launch")
        self.cfg.update(cfg)  # the states share this dict
        self.machine.userdata.update(initial_userdata())
        self.ports.reset()
        self.result_pub.publish(String(data="null"))
        return (f"reset for {scene_file}: plant at {cfg['plant_position_m']}, approach_max_speed_mps "
                f"{cfg['approach_max_speed_mps']:g}, track_target {cfg['track_target']}")

    def shutdown(self) -> None:
        self.ports.stop()
        self.machine.request_preempt()
