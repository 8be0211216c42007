"""``robot_control_right_arm``: pre-emptable moves and servo streaming for Baxter's right arm.

Paper sections 2.1.5 and 3.3.1. The node speaks Baxter's own interface, so the same code drives the
pybullet shim and the real robot.

Action
    ``robot_control_right_arm`` (eyeinhand/MoveArm): goal PoseStamped of ``right_gripper`` in any tf
    frame -> Baxter IK -> quintic joint-space move within ``speed_ratio`` x the velocity limits, its command
    moved against the links' ringing (``move_damping_gain_s``). Feedback ``distance_to_goal`` (m) at
    ``feedback_rate_hz``; a cancel freezes the joint command at once (damped for ``stop_damping_s``); the goal
    aborts with the reason when tf, IK or settling fails, and when its client's connection closes (the arm
    decelerates to rest, as below).
Subscribed
    ``robot/joint_states`` (sensor_msgs/JointState), ``robot/limb/right/endpoint_state``
    (baxter_core_msgs/EndpointState), ``servo_set_goal`` (geometry_msgs/PoseStamped, streamed at
    >= 20 Hz), ``camera_twist`` (geometry_msgs/TwistStamped in the camera optical frame), ``servo_stop``
    (std_msgs/Empty: its sender ends the stream now). A stream that is stopped, or whose sender closed its
    connection or was silent for ``servo_goal_timeout_s`` (by the messages' stamps), ends: the joint command
    decelerates from the measured joints to rest over ``servo_stop_s``, damped for ``stop_damping_s``; the
    next goal starts a new stream.
Published
    ``robot/limb/right/joint_command`` (baxter_core_msgs/JointCommand, POSITION_MODE, at
    ``command_rate_hz``, faster than the robot's 0.2 s timeout), ``robot/limb/right/set_speed_ratio``
    (std_msgs/Float64, latched: the robot's position-mode speed, the larger of ``speed_ratio`` and
    ``servo_speed_ratio``, at start and on resume, so that the robot's own limit does not lag the planned
    moves), ``~servo_status`` (std_msgs/String: ``idle``, ``tracking`` or ``ik_failed: ...``).
Services
    ``request_right_endpoint_state`` (eyeinhand/RequestEndpointState); ``~suspend`` (std_srvs/SetBool, between
    the trials of a persistent benchmark run, while the simulator resets the arm): true stops every joint
    command (refused while a MoveArm goal runs; the robot's command timeout then holds the arm), false resumes
    by holding the arm where the first joint state stamped after the call puts it, as at start-up;
    uses ``ExternalTools/right/PositionKinematicsNode/IKService`` (baxter_core_msgs/SolvePositionIK).
Parameters
    see config/robot_control.yaml (each documented there, with units).
"""
from __future__ import annotations

import threading
import time

import actionlib
import numpy as np
import rospy
import tf2_ros
from baxter_core_msgs.msg import EndpointState, JointCommand
from baxter_core_msgs.srv import SolvePositionIK, SolvePositionIKRequest
from geometry_msgs.msg import PoseStamped, TwistStamped
from sensor_msgs.msg import JointState
from std_msgs.msg import Empty, Float64, String
from std_srvs.srv import SetBool, SetBoolResponse

from eyeinhand.arm import poses, servo, trajectory
from eyeinhand.config import Param
from eyeinhand.errors import ConfigError, InputError
from eyeinhand.geometry import check_quaternion, pose_from_matrix
from eyeinhand.msg import MoveArmAction, MoveArmFeedback, MoveArmResult
from eyeinhand.ros import conversions
from eyeinhand.ros.params import read_private
from eyeinhand.ros.services import PersistentService
from eyeinhand.srv import RequestEndpointState, RequestEndpointStateResponse

SPEC = [
    Param("joint_names", list, "the 7 right-arm joints, in command order"),
    Param("velocity_limits_radps", list, "per-joint velocity limits, rad/s (Baxter URDF)"),
    Param("speed_ratio", float, "fraction of the velocity limits used by MoveArm moves", 0.01, 1.0),
    Param("move_damping_gain_s", float, "a MoveArm move's joint command offset against the measured joint velocity's "
          "excess over the trajectory's, per rad/s (damps the links' ringing), s", 0.0, 1.0),
    Param("servo_speed_ratio", float, "fraction of the velocity limits allowed while servo streaming", 0.01, 1.0),
    Param("command_rate_hz", float, "joint command rate, Hz (> 5 Hz: the robot holds after 0.2 s)", 10.0, 500.0),
    Param("feedback_rate_hz", float, "MoveArm feedback rate, Hz", 10.0, 100.0),
    Param("position_tolerance_m", float, "goal reached when the gripper is this close, m", 0.0005, 0.1),
    Param("orientation_tolerance_rad", float, "and its orientation this close, rad", 0.001, 1.0),
    Param("settle_timeout_s", float, "time allowed after the trajectory to reach tolerance, s", 0.1, 30.0),
    Param("settle_speed_mps", float, "and the gripper must move slower than this (the links still swing), m/s",
          0.0001, 1.0),
    Param("ik_wait_s", float, "how long to wait for the IK service to appear, s", 0.1, 60.0),
    Param("tf_timeout_s", float, "tf lookup timeout, s", 0.01, 5.0),
    Param("base_frame", str, "the robot's base frame"),
    Param("tip_frame", str, "the end-effector frame MoveArm and servo goals refer to"),
    Param("servo_rate_hz", float, "rate of IK solves for streamed servo goals, Hz", 5.0, 100.0),
    Param("servo_goal_timeout_s", float, "the servo stream (goals or twists) silent this long, or its sender gone: "
          "the arm stops, s", 0.05, 5.0),
    Param("servo_stop_s", float, "a servo stop decelerates the joint command from the measured joints and their "
          "velocity to rest, linearly over this long, s", 0.0, 2.0),
    Param("stop_damping_s", float, "for this long from a stop's start the command also moves against the measured "
          "joint velocity's excess over the planned deceleration (damps the links' ringing), s", 0.0, 5.0),
    Param("stop_damping_gain_s", float, "joint command offset per rad/s of that excess, s", 0.0, 1.0),
    Param("max_linear_speed_mps", float, "saturation of camera twists, linear, m/s", 0.001, 1.0),
    Param("max_angular_speed_radps", float, "saturation of camera twists, angular, rad/s", 0.001, 3.0),
    Param("max_goal_lead_m", float, "an integrated twist goal leads the measured pose by at most this, m",
          0.001, 0.5),
    Param("state_timeout_s", float, "joint/endpoint states older than this make the arm hold, s", 0.05, 5.0),
    Param("start_state_wait_s", float, "a MoveArm goal waits this long for the first fresh joint and endpoint "
          "states, s (wall)", 0.1, 120.0),
    Param("publish_hand_eye", bool, "publish tip_frame -> camera_frame on /tf_static (real robot)"),
    Param("camera_frame", str, "the eye-in-hand camera's optical frame"),
    Param("hand_eye_pose", list, "camera_frame in tip_frame: [x y z qx qy qz qw], m"),
]


def load_config() -> dict:
    cfg = read_private("robot_control", SPEC)
    if len(cfg["joint_names"]) != 7 or len(cfg["velocity_limits_radps"]) != 7:
        raise ConfigError(f"{rospy.get_name()}: joint_names and velocity_limits_radps need 7 entries each")
    if any(not isinstance(v, (int, float)) or v <= 0 for v in cfg["velocity_limits_radps"]):
        raise ConfigError(f"{rospy.get_name()}: velocity_limits_radps must be positive numbers")
    return cfg


class RobotControlNode:
    """The robot control node; see the module docstring for its interface."""

    def __init__(self, cfg: dict | None = None):
        self.cfg = cfg or load_config()
        self.names = list(self.cfg["joint_names"])
        self.limits = np.asarray(self.cfg["velocity_limits_radps"], dtype=float)
        self._lock = threading.Lock()
        self._state_arrived = threading.Condition(self._lock)  # notified on every joint/endpoint state
        self._joints: np.ndarray | None = None
        self._joint_velocities: np.ndarray | None = None
        self._joints_stamp = rospy.Time(0)
        self._endpoint: np.ndarray | None = None  # base_T_tip 4x4
        self._endpoint_twist = None
        self._endpoint_stamp = rospy.Time(0)
        self._command: np.ndarray | None = None
        self._action_active = False
        self._servo_goal: np.ndarray | None = None  # base_T_tip wanted by the servo stream
        self._servo_goal_stamp = rospy.Time(0)
        self._servo_sender = ""  # the node streaming servo goals or twists
        self._stop: tuple[rospy.Time, np.ndarray, np.ndarray] | None = None  # a servo stop under way: start, q, dq
        self._stops = 0  # servo stops so far: an IK answer for a goal from before the last one is dropped
        self._servo_target: np.ndarray | None = None  # joints solved for it
        self._twist_goal: np.ndarray | None = None
        self._twist_stamp: rospy.Time | None = None
        self._hand_eye: dict[str, np.ndarray] = {}
        self._last_tick: rospy.Time | None = None
        self._status = ""
        self._suspended = False  # ~suspend: no joint command until resumed
        self._resume_after = rospy.Time(0)  # ... and then only from a joint state stamped after the resume

        self.tf_buffer = tf2_ros.Buffer()
        self.tf_listener = tf2_ros.TransformListener(self.tf_buffer)
        self.ik_name = "ExternalTools/right/PositionKinematicsNode/IKService"
        self.ik = PersistentService(self.ik_name, SolvePositionIK)
        self.command_pub = rospy.Publisher("robot/limb/right/joint_command", JointCommand, queue_size=1,
                                           tcp_nodelay=True)
        self.status_pub = rospy.Publisher("~servo_status", String, queue_size=1, latch=True)
        self.speed_ratio_pub = rospy.Publisher("robot/limb/right/set_speed_ratio", Float64, queue_size=1, latch=True)
        self._publish_speed_ratio()
        rospy.Subscriber("robot/joint_states", JointState, self._on_joints, queue_size=1, tcp_nodelay=True)
        rospy.Subscriber("robot/limb/right/endpoint_state", EndpointState, self._on_endpoint, queue_size=1,
                         tcp_nodelay=True)
        self._stream_subs = (rospy.Subscriber("servo_set_goal", PoseStamped, self._on_servo_goal, queue_size=1),
                             rospy.Subscriber("camera_twist", TwistStamped, self._on_camera_twist, queue_size=1))
        rospy.Subscriber("servo_stop", Empty, self._on_servo_stop, queue_size=1, tcp_nodelay=True)
        rospy.Service("request_right_endpoint_state", RequestEndpointState, self._on_request_endpoint)
        rospy.Service("~suspend", SetBool, self._on_suspend)
        if self.cfg["publish_hand_eye"]:
            self._publish_hand_eye()
        self.server = actionlib.SimpleActionServer("robot_control_right_arm", MoveArmAction,
                                                   execute_cb=self._execute_move, auto_start=False)
        self._set_status("idle")
        self.command_timer = rospy.Timer(rospy.Duration(1.0 / self.cfg["command_rate_hz"]), self._on_command_tick)
        self._servo_thread = threading.Thread(target=self._servo_loop, name="servo_ik", daemon=True)
        self._servo_thread.start()
        self.server.start()
        rospy.loginfo("%s: ready (IK %s, speed ratio %.2f, servo ratio %.2f)", rospy.get_name(),
                      rospy.resolve_name(self.ik_name), self.cfg["speed_ratio"], self.cfg["servo_speed_ratio"])

    def _publish_hand_eye(self) -> None:
        values = [float(v) for v in self.cfg["hand_eye_pose"]]
        if len(values) != 7:
            raise ConfigError(f"{rospy.get_name()}: hand_eye_pose needs 7 numbers [x y z qx qy qz qw]")
        try:
            q = check_quaternion(values[3:], "hand_eye_pose orientation")
        except InputError as err:
            raise ConfigError(f"{rospy.get_name()}: {err}") from None
        self._static_broadcaster = tf2_ros.StaticTransformBroadcaster()
        self._static_broadcaster.sendTransform(conversions.arrays_to_transform_stamped(
            values[:3], q, self.cfg["tip_frame"], self.cfg["camera_frame"], rospy.Time.now()))

    # --- inputs -----------------------------------------------------------------------------------
    def _on_joints(self, msg: JointState) -> None:
        index = {name: i for i, name in enumerate(msg.name)}
        if not all(name in index for name in self.names) or len(msg.position) != len(msg.name):
            return  # another limb's or a partial message
        q = np.array([msg.position[index[name]] for name in self.names])
        if not np.isfinite(q).all():
            rospy.logwarn_throttle(5.0, "%s: joint_states with non-finite positions ignored", rospy.get_name())
            return
        velocity = np.array([msg.velocity[index[name]] for name in self.names]) \
            if len(msg.velocity) == len(msg.name) else np.zeros(len(self.names))
        with self._lock:
            self._joints = q
            self._joint_velocities = np.where(np.isfinite(velocity), velocity, 0.0)
            self._joints_stamp = msg.header.stamp if msg.header.stamp else rospy.Time.now()
            if self._command is None and not self._suspended and self._joints_stamp > self._resume_after:
                self._command = q.copy()  # start by holding where the arm is
            self._state_arrived.notify_all()

    def _on_endpoint(self, msg: EndpointState) -> None:
        try:
            transform = conversions.pose_to_matrix(msg.pose, "endpoint")
        except InputError as err:
            rospy.logwarn_throttle(5.0, "%s: endpoint_state ignored: %s", rospy.get_name(), err)
            return
        with self._lock:
            self._endpoint = transform
            self._endpoint_twist = msg.twist
            self._endpoint_stamp = msg.header.stamp if msg.header.stamp else rospy.Time.now()
            self._state_arrived.notify_all()

    def _on_servo_goal(self, msg: PoseStamped) -> None:
        try:
            goal = self._to_base(msg)
        except InputError as err:
            rospy.logwarn_throttle(2.0, "%s: servo_set_goal ignored: %s", rospy.get_name(), err)
            return
        with self._lock:
            self._servo_goal = goal
            self._servo_goal_stamp = self._stream_stamp(msg)
            self._servo_sender = msg._connection_header["callerid"]
            self._twist_goal = None

    def _on_camera_twist(self, msg: TwistStamped) -> None:
        lin, ang = msg.twist.linear, msg.twist.angular
        twist = [lin.x, lin.y, lin.z, ang.x, ang.y, ang.z]
        try:
            twist = servo.saturate_twist(twist, self.cfg["max_linear_speed_mps"], self.cfg["max_angular_speed_radps"])
            tip_T_cam = self._hand_eye_of(msg.header.frame_id or self.cfg["tip_frame"])
        except InputError as err:
            rospy.logwarn_throttle(2.0, "%s: camera_twist ignored: %s", rospy.get_name(), err)
            return
        now = rospy.Time.now()
        with self._lock:
            measured = self._endpoint
            if measured is None:
                return
            fresh = self._twist_stamp is not None and (now - self._twist_stamp).to_sec() < self.cfg[
                "servo_goal_timeout_s"]
            base = self._twist_goal if (fresh and self._twist_goal is not None) else measured
            dt = (now - self._twist_stamp).to_sec() if fresh else 1.0 / self.cfg["servo_rate_hz"]
            self._twist_stamp = now
        if not np.any(twist):
            goal = measured  # a zero twist means hold here
        else:
            goal = servo.camera_twist_to_ee_pose(base, tip_T_cam, twist, max(dt, 0.0))
            goal = servo.clamp_lead(goal, measured, self.cfg["max_goal_lead_m"])
        with self._lock:
            self._twist_goal = goal
            self._servo_goal = goal
            self._servo_goal_stamp = self._stream_stamp(msg)
            self._servo_sender = msg._connection_header["callerid"]

    def _on_servo_stop(self, msg: Empty) -> None:
        sender = msg._connection_header["callerid"]
        with self._lock:
            if self._action_active or self._servo_goal is None:
                return  # no stream runs: nothing to stop
            self._stop_arm(rospy.Time.now())
        rospy.loginfo("%s: servo stream stopped by %s: the arm stops", rospy.get_name(), sender)

    def _on_suspend(self, req) -> SetBoolResponse:
        with self._lock:
            if req.data and self._action_active:
                return SetBoolResponse(success=False, message="a MoveArm goal is running: not suspended")
            self._suspended = bool(req.data)
            if self._suspended:  # forget the arm's command and every stream: nothing is commanded
                self._command = self._servo_goal = self._servo_target = self._twist_goal = self._stop = None
            else:
                self._resume_after = rospy.Time.now()
        if not req.data:
            self._publish_speed_ratio()  # a reset robot starts again at its default speed ratio
        text = "suspended: no joint commands" if req.data else "resumed: holding the arm where it is"
        rospy.loginfo("%s: %s", rospy.get_name(), text)
        return SetBoolResponse(success=True, message=text)

    def _on_request_endpoint(self, req) -> RequestEndpointStateResponse:
        with self._lock:
            endpoint, twist, stamp = self._endpoint, self._endpoint_twist, self._endpoint_stamp
        if endpoint is None:
            return RequestEndpointStateResponse(valid=False)
        pose = conversions.matrix_to_pose_stamped(endpoint, self.cfg["base_frame"], stamp)
        return RequestEndpointStateResponse(valid=True, pose=pose, twist=twist)

    # --- helpers ----------------------------------------------------------------------------------
    def _publish_speed_ratio(self) -> None:
        """Set the robot's position-mode speed ratio to the fastest this node plans (Baxter's default is 0.3)."""
        self.speed_ratio_pub.publish(Float64(data=max(self.cfg["speed_ratio"], self.cfg["servo_speed_ratio"])))

    @staticmethod
    def _stream_stamp(msg) -> rospy.Time:
        """When a streamed goal or twist was sent: its header stamp, never later than its arrival (0 = arrival)."""
        now = rospy.Time.now()
        stamp = msg.header.stamp
        return stamp if stamp and stamp < now else now

    def _stream_problem(self, now: rospy.Time) -> str | None:
        """Why the servo stream is dead (silent for servo_goal_timeout_s, or its sender's connection closed), or
        None while it lives. Called with ``self._lock`` held and a servo goal set."""
        sender = self._servo_sender
        if not any(c.callerid_pub == sender for sub in self._stream_subs for c in sub.impl.connections):
            return f"its sender {sender} closed the connection"
        silent = (now - self._servo_goal_stamp).to_sec()
        if silent > self.cfg["servo_goal_timeout_s"]:
            return f"no goal from {sender} for {silent:.2f} s"
        return None

    def _lookup(self, target: str, source: str) -> np.ndarray:
        return conversions.lookup_matrix(self.tf_buffer, target, source, rospy.Time(0), self.cfg["tf_timeout_s"])

    def _hand_eye_of(self, frame: str) -> np.ndarray:
        if frame == self.cfg["tip_frame"]:
            return np.eye(4)
        if frame not in self._hand_eye:
            self._hand_eye[frame] = self._lookup(self.cfg["tip_frame"], frame)  # static: cache it
        return self._hand_eye[frame]

    def _to_base(self, msg: PoseStamped) -> np.ndarray:
        goal = conversions.pose_to_matrix(msg.pose, "goal")
        frame = msg.header.frame_id or self.cfg["base_frame"]
        if frame != self.cfg["base_frame"]:
            goal = self._lookup(self.cfg["base_frame"], frame) @ goal
        return goal

    def _solve_ik(self, goal: np.ndarray, seed: np.ndarray | None) -> np.ndarray:
        """Joint angles for ``goal`` (base_T_tip) from Baxter's IK service; InputError when none exist."""
        p, q = pose_from_matrix(goal)
        req = SolvePositionIKRequest()
        req.pose_stamp.append(conversions.arrays_to_pose_stamped(p, q, self.cfg["base_frame"], rospy.Time.now()))
        if seed is not None:
            req.seed_angles.append(JointState(name=list(self.names), position=list(seed)))
        req.seed_mode = SolvePositionIKRequest.SEED_AUTO
        try:
            resp = self.ik(req)
        except (rospy.ServiceException, rospy.ROSException) as err:
            raise InputError(f"IK service {rospy.resolve_name(self.ik_name)} failed: {err}") from None
        joints = conversions.ik_first_solution(resp)
        if joints is None:
            raise InputError(f"IK found no solution for position ({p[0]:.3f}, {p[1]:.3f}, {p[2]:.3f}) m, "
                             f"orientation ({q[0]:.3f}, {q[1]:.3f}, {q[2]:.3f}, {q[3]:.3f}) in "
                             f"{self.cfg['base_frame']}")
        solution = dict(zip(joints.name, joints.position))
        missing = [n for n in self.names if n not in solution]
        if missing:
            raise InputError(f"IK answer lacks joint(s) {', '.join(missing)}")
        return np.array([solution[n] for n in self.names])

    def _client_problem(self) -> str | None:
        """Why the active MoveArm goal's client is gone (its goal connection closed), or None while it is there."""
        header = getattr(getattr(self.server.current_goal, "goal", None), "_connection_header", None)
        if not header:
            return None
        client = header["callerid"]
        if any(c.callerid_pub == client for c in self.server.action_server.goal_sub.impl.connections):
            return None
        return f"its client {client} closed the connection"

    def _state(self):
        with self._lock:
            joints, endpoint = self._joints, self._endpoint
            age = (rospy.Time.now() - self._joints_stamp).to_sec()
        return joints, endpoint, age

    def _state_problem(self) -> str | None:
        """What keeps the robot state from being usable (missing or stale input), None when it is fresh.

        Called with ``self._lock`` held.
        """
        now, timeout = rospy.Time.now(), self.cfg["state_timeout_s"]
        if self._joints is None:
            return "no joint_states received yet"
        if self._endpoint is None:
            return "no endpoint_state received yet"
        if self._joints_stamp <= self._resume_after:
            return "no joint_states since the node resumed (~suspend false)"
        for topic, stamp in (("joint_states", self._joints_stamp), ("endpoint_state", self._endpoint_stamp)):
            age = (now - stamp).to_sec()
            if age > timeout:
                return f"{topic} {age:.2f} s old (at most {timeout:.2f} s)"
        return None

    def _wait_for_state(self) -> str | None:
        """Wait (``start_state_wait_s``, wall) until joint and endpoint states are fresh: a goal may arrive
        before the first state at start-up. Returns None when they are, else what was still missing."""
        deadline = time.monotonic() + self.cfg["start_state_wait_s"]
        logged = False
        with self._lock:
            problem = self._state_problem()
            while problem is not None and not rospy.is_shutdown():
                left = deadline - time.monotonic()
                if left <= 0:
                    break
                if not logged:
                    rospy.loginfo("%s: MoveArm goal waits up to %.1f s for the robot state: %s", rospy.get_name(),
                                  left, problem)
                    logged = True
                self._state_arrived.wait(min(left, 0.1))  # also re-checks ages as sim time advances
                problem = self._state_problem()
        return problem

    def _endpoint_speed(self) -> float:
        """The gripper's linear speed from the last endpoint_state, m/s (inf before the first one)."""
        with self._lock:
            twist = self._endpoint_twist
        if twist is None:
            return float("inf")
        return float(np.linalg.norm([twist.linear.x, twist.linear.y, twist.linear.z]))

    def _hold(self, measured: bool = False) -> None:
        """Stop: freeze the joint command where it is, moved against the links' ringing for stop_damping_s
        (``measured``: command the measured joints instead, undamped, as their velocity is not to be trusted).

        Freezing the command stops Baxter's motors at once; the series-elastic links settle on it.
        Commanding the lagging measured angles instead would pull the motors back and make the links swing.
        """
        with self._lock:
            if self._command is None or (measured and self._joints is not None):
                self._command = None if self._joints is None else self._joints.copy()
            self._servo_target = None
            self._servo_goal = None
            self._twist_goal = None
            self._stop = None
            if not measured and self._command is not None:  # a stop at rest from the frozen command, damped
                self._stop = (rospy.Time.now(), self._command.copy(), np.zeros(len(self.names)))

    def _stop_arm(self, now: rospy.Time) -> None:
        """Stop the arm when the source of what it follows died (a servo stream, a move's client): the joint command
        starts from the measured joints and decelerates from their velocity to rest over servo_stop_s
        (:meth:`_stopping_command`).

        Holding the last command instead lets the arm run on to the last goal (up to max_goal_lead_m ahead);
        holding the measured joints stops the motors at once and the series-elastic links ring about them, which the
        damping (stop_damping_s, stop_damping_gain_s) takes out.
        Called with ``self._lock`` held.
        """
        if self._joints is not None:
            velocity = self._joint_velocities if self._joint_velocities is not None else np.zeros(len(self.names))
            self._stop = (now, self._joints.copy(), velocity.copy())
        self._stops += 1
        self._servo_target = None
        self._servo_goal = None
        self._twist_goal = None

    def _stopping_command(self, now: rospy.Time) -> np.ndarray:
        """The joint command ``now`` of the stop under way (:func:`trajectory.damped_stop` from q0 at dq0, against
        the measured joint velocities).

        Called with ``self._lock`` held; the stop ends (the command stays at rest) after servo_stop_s and
        stop_damping_s.
        """
        start, q0, dq0 = self._stop
        elapsed = (now - start).to_sec()
        period, damping = self.cfg["servo_stop_s"], self.cfg["stop_damping_s"]
        velocity = self._joint_velocities if self._joint_velocities is not None else dq0 * 0.0
        gain = self.cfg["stop_damping_gain_s"] if elapsed < damping else 0.0
        if elapsed >= max(period, damping):
            self._stop = None
            gain = 0.0
        return trajectory.damped_stop(q0, dq0, elapsed, period, velocity, gain)

    def _set_status(self, text: str) -> None:
        if text != self._status:
            self._status = text
            self.status_pub.publish(String(data=text))

    # --- control ----------------------------------------------------------------------------------
    def _on_command_tick(self, event) -> None:
        now = rospy.Time.now()
        dt = (now - self._last_tick).to_sec() if self._last_tick is not None else 0.0
        self._last_tick = now
        dt = min(max(dt, 0.0), 2.0 / self.cfg["command_rate_hz"])
        stopped = None
        with self._lock:
            if self._command is None:
                return
            if not self._action_active and self._servo_goal is not None:
                stopped = self._stream_problem(now)
                if stopped is not None:
                    self._stop_arm(now)
                elif self._servo_target is not None:
                    self._stop = None
                    self._command = trajectory.limit_step(self._command, self._servo_target,
                                                          self.limits * self.cfg["servo_speed_ratio"], dt)
            if self._stop is not None and not self._action_active:
                self._command = self._stopping_command(now)
            command = self._command.copy()
        if stopped is not None:
            rospy.loginfo("%s: servo stream ended (%s): the arm stops", rospy.get_name(), stopped)
        self.command_pub.publish(JointCommand(mode=JointCommand.POSITION_MODE, command=list(command),
                                              names=list(self.names)))

    def _servo_loop(self) -> None:
        rate = rospy.Rate(self.cfg["servo_rate_hz"])
        while not rospy.is_shutdown():
            try:
                self._servo_step()
                rate.sleep()
            except rospy.ROSInterruptException:
                return
            except rospy.ROSTimeMovedBackwardsException:
                continue

    def _servo_step(self) -> None:
        now = rospy.Time.now()
        with self._lock:
            goal, stops = self._servo_goal, self._stops
            fresh = goal is not None and (now - self._servo_goal_stamp).to_sec() < self.cfg["servo_goal_timeout_s"]
            joints = self._joints
            active = self._action_active
        if active or joints is None:
            return
        if not fresh:
            with self._lock:
                self._servo_target = None
            if self._status != "idle":
                self._set_status("idle")
            return
        try:
            target = self._solve_ik(goal, joints)
        except InputError as err:
            with self._lock:
                self._servo_target = None
            self._set_status(f"ik_failed: {err}")
            rospy.logwarn_throttle(2.0, "%s: servo goal not reachable, holding: %s", rospy.get_name(), err)
            return
        with self._lock:
            if not self._action_active and self._stops == stops:  # not for a stream stopped meanwhile
                self._servo_target = target
        self._set_status("tracking")

    def _execute_move(self, goal_msg) -> None:
        result = MoveArmResult(goal_reached=False, message="")
        name = rospy.get_name()
        problem = "the node is suspended (~suspend)" if self._suspended else self._wait_for_state()
        if problem is not None:
            result.message = (f"no fresh robot state after {self.cfg['start_state_wait_s']:.1f} s: {problem}; "
                              "is the robot or the simulator running?")
            rospy.logwarn("%s: MoveArm aborted: %s", name, result.message)
            self.server.set_aborted(result, result.message)
            return
        joints, _, _ = self._state()
        try:
            goal = self._to_base(goal_msg.goal_pose)
            q_goal = self._solve_ik(goal, joints)
        except InputError as err:
            result.message = str(err)
            rospy.logwarn("%s: MoveArm aborted: %s", name, result.message)
            self.server.set_aborted(result, result.message)
            return
        with self._lock:
            self._action_active = True
            self._stop = None
            self._servo_target = None
            self._servo_goal = None
            start = self._command.copy() if self._command is not None else joints
        try:
            self._follow(trajectory.plan(start, q_goal, self.limits, self.cfg["speed_ratio"]), goal, result)
        finally:
            with self._lock:
                self._action_active = False

    def _follow(self, traj: trajectory.JointTrajectory, goal: np.ndarray, result: MoveArmResult) -> None:
        name = rospy.get_name()
        rate = rospy.Rate(self.cfg["command_rate_hz"])
        feedback_period = 1.0 / self.cfg["feedback_rate_hz"]
        t0 = rospy.Time.now()
        last_feedback = None
        while True:
            if self.server.is_preempt_requested() or rospy.is_shutdown():
                self._hold()
                result.message = "preempted: the arm holds its current position"
                self.server.set_preempted(result, result.message)
                return
            gone = self._client_problem()
            if gone is not None:  # nobody follows this move any more: it dies with its source, as the servo stream
                with self._lock:
                    self._stop_arm(rospy.Time.now())
                result.message = f"{gone}: the arm stops"
                rospy.logwarn("%s: MoveArm aborted: %s", name, result.message)
                self.server.set_aborted(result, result.message)
                return
            now = rospy.Time.now()
            elapsed = (now - t0).to_sec()
            with self._lock:  # the trajectory, moved against the links' ringing about it (also while it settles)
                velocity = self._joint_velocities if self._joint_velocities is not None else traj.velocity(elapsed)
                self._command = trajectory.damped(traj.sample(elapsed), traj.velocity(elapsed), velocity,
                                                  self.cfg["move_damping_gain_s"])
            _, endpoint, age = self._state()
            distance = poses.position_distance(endpoint, goal) if endpoint is not None else float("nan")
            if last_feedback is None or (now - last_feedback).to_sec() >= feedback_period * 0.9:
                self.server.publish_feedback(MoveArmFeedback(distance_to_goal=distance))
                last_feedback = now
            if age > self.cfg["state_timeout_s"]:
                self._hold()
                result.message = f"robot state stopped arriving ({age:.2f} s old) during the move"
                rospy.logwarn("%s: MoveArm aborted: %s", name, result.message)
                self.server.set_aborted(result, result.message)
                return
            if elapsed >= traj.duration_s:
                angle = poses.angle_distance(endpoint, goal)
                if (distance <= self.cfg["position_tolerance_m"] and angle <= self.cfg["orientation_tolerance_rad"]
                        and self._endpoint_speed() <= self.cfg["settle_speed_mps"]):
                    result.goal_reached = True
                    self.server.set_succeeded(result)
                    return
                if elapsed > traj.duration_s + self.cfg["settle_timeout_s"]:
                    result.message = (f"did not settle: {distance * 1000:.1f} mm and {angle:.3f} rad from the goal, "
                                      f"moving at {self._endpoint_speed() * 1000:.0f} mm/s, "
                                      f"{self.cfg['settle_timeout_s']:.1f} s after the trajectory ended")
                    rospy.logwarn("%s: MoveArm aborted: %s", name, result.message)
                    self.server.set_aborted(result, result.message)
                    return
            try:
                rate.sleep()
            except rospy.ROSTimeMovedBackwardsException:
                pass
            except rospy.ROSInterruptException:
                continue

    def shutdown(self) -> None:
        """Leave the arm holding its measured position."""
        self._hold()
