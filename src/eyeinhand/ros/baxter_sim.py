"""baxter_sim: the pybullet Baxter shim with Baxter's own ROS interface (RSDK 1.2.0) and its hand camera.

The simulation runs in one thread; it owns the sim clock and publishes ``/clock`` at ``~clock_rate_hz``
(launch files set ``/use_sim_time``). Callbacks only store the latest message under a lock; the loop applies
them at the next step. Every stamp is sim time.

Parameters (``~name``, defaults and ranges in ``config/baxter_sim.yaml`` / ``eyeinhand.sim.simulator.SPEC``):
    ``~scene`` (str, scene YAML), ``~real_time_factor`` (1.0 = real time, 0 = as fast as possible),
    ``~step_s``, ``~renderer``, rates ``~clock_rate_hz``, ``~joint_state_rate_hz``, ``~robot_state_rate_hz``,
    ``~camera_rate_hz``, ``~ground_truth_rate_hz``, robot ``~start_enabled``, ``~command_timeout_s``,
    ``~speed_ratio``, ``~series_elastic``, ``~sea_stiffness``, ``~sea_damping``, camera ``~camera_*``, IK
    ``~ik_*``; ``~state_topic`` (str, the application's State topic that starts timed scene events).

Publishes:
    ``/clock`` (rosgraph_msgs/Clock), ``/robot/joint_states`` (sensor_msgs/JointState: position rad,
    velocity rad/s, effort Nm = 0), ``/robot/limb/right/endpoint_state`` (baxter_core_msgs/EndpointState
    of right_gripper in base), ``/robot/state`` (baxter_core_msgs/AssemblyState),
    ``/cameras/right_hand_camera/image`` (sensor_msgs/Image rgb8, frame eih_camera_optical) and
    ``/cameras/right_hand_camera/camera_info`` (sensor_msgs/CameraInfo), ``/robot/sim/started``
    (std_msgs/Empty, latched), ``/sim/ground_truth`` (eyeinhand/SimGroundTruth; evaluation only).

Subscribes:
    ``/robot/limb/right/joint_command`` (baxter_core_msgs/JointCommand, POSITION_MODE, VELOCITY_MODE;
    RAW_POSITION_MODE is treated as POSITION_MODE, TORQUE_MODE is not simulated),
    ``/robot/limb/right/set_speed_ratio`` (std_msgs/Float64, clipped to [0, 1] as on Baxter) and
    ``/robot/limb/right/joint_command_timeout`` (std_msgs/Float64, s, within the range of
    ``command_timeout_s``), ``/robot/set_super_enable``
    (std_msgs/Bool), ``/robot/set_super_stop`` and ``/robot/set_super_reset`` (std_msgs/Empty),
    ``~state_topic`` (eyeinhand/State), ``/sim/push_fruit`` (geometry_msgs/Vector3: move the target fruit by
    this offset in base, m).

Services:
    ``/ExternalTools/right/PositionKinematicsNode/IKService`` (baxter_core_msgs/SolvePositionIK), solved in a
    child process (``eyeinhand.sim.ik_process``) so that the loop keeps the GIL; ``~ik_budget_s`` CPU per
    pose, ``~ik_max_poses`` per request, poses outside the arm's reach rejected at once.

Bad input is rejected or clamped with a warning naming the value and what was expected, throttled per
cause (one line per kind of problem per 2 s wall); a rejected command or value changes nothing and the
arm never jumps (:mod:`eyeinhand.sim.commands`): a JointCommand with an unknown mode, a names/values
length mismatch, a non-finite value, a duplicate joint or a joint that is not on the right arm is
ignored whole; out-of-limit targets and velocities are clamped; a non-finite speed ratio and a command
timeout outside its range are ignored. The links never turn faster than Baxter's velocity limits,
whatever arrives (:mod:`eyeinhand.sim.joints`). IK: bad quaternions and unknown frames give RESULT_INVALID.
"""
from __future__ import annotations

import math
import threading
import time
from pathlib import Path

import numpy as np
import rospy
from baxter_core_msgs.msg import AssemblyState, EndpointState, JointCommand
from baxter_core_msgs.srv import SolvePositionIK, SolvePositionIKResponse
from geometry_msgs.msg import Point, Twist, Vector3
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import CameraInfo, Image, JointState
from std_msgs.msg import Bool, Empty, Float64, Header

from eyeinhand.config import PACKAGE_ROOT, Param
from eyeinhand.errors import ConfigError, InputError
from eyeinhand.geometry import matrix_to_quat
from eyeinhand.msg import SimGroundTruth, State
from eyeinhand.ros.conversions import array_to_image, arrays_to_pose, model_to_camera_info, pose_to_arrays
from eyeinhand.ros.params import read_private
from eyeinhand.sim.commands import Notice, Rejected
from eyeinhand.sim.description import RIGHT_ARM_JOINTS
from eyeinhand.sim.ik_process import IKProcess
from eyeinhand.sim.kinematics import RESULT_INVALID, Kinematics
from eyeinhand.sim.scene import Scene
from eyeinhand.sim.simulator import SPEC, Simulator

NODE_SPEC = [Param("state_topic", str, "application State topic that starts timed scene events")]
IK_FRAMES = ("base", "/base", "torso", "/torso")  # torso_t0 is a fixed identity joint: torso == base
MODES = {JointCommand.POSITION_MODE: "position", JointCommand.RAW_POSITION_MODE: "position",
         JointCommand.VELOCITY_MODE: "velocity"}


class BaxterSimNode:
    """The shim: builds the Simulator from parameters, runs it in a thread and speaks Baxter's API."""

    def __init__(self):
        self.params = read_private("baxter_sim", SPEC)
        # the IK child first, before pybullet and its renderer load into this process
        self.ik_solver = IKProcess(Kinematics.from_urdf(
            position_tolerance_m=self.params["ik_position_tolerance_m"],
            orientation_tolerance_rad=self.params["ik_orientation_tolerance_rad"]))
        self.node_params = read_private("baxter_sim", NODE_SPEC)
        scene_path = self.params["scene"]
        if scene_path and not Path(scene_path).is_absolute():
            scene_path = str(PACKAGE_ROOT / scene_path)
        self.scene = Scene.load(scene_path or None)
        # pybullet's EGL context belongs to the thread that created it: build and run the simulator in
        # the loop thread, and wait here until it exists (or failed, with its one-line error)
        self._ready = threading.Event()
        self._go = threading.Event()
        self._build_error: Exception | None = None
        self._stop = False
        self._thread = threading.Thread(target=self._run, name="baxter_sim", daemon=True)
        self._thread.start()
        self._ready.wait()
        if self._build_error is not None:
            raise self._build_error
        self._lock = threading.Lock()
        self._pending_command = None
        self._pending_speed_ratio = None
        self._pending_timeout = None
        self._pending_enable = None
        self._pending_states: list[str] = []
        self._pending_pushes: list[np.ndarray] = []
        self._q_snapshot = self.sim.joint_positions()
        self._warned: dict[str, float] = {}
        self._stopped_estop = False
        self.camera_info = model_to_camera_info(self.sim.camera)

        self.pub_clock = rospy.Publisher("/clock", Clock, queue_size=10)
        self.pub_joints = rospy.Publisher("/robot/joint_states", JointState, queue_size=10)
        self.pub_endpoint = rospy.Publisher("/robot/limb/right/endpoint_state", EndpointState, queue_size=10)
        self.pub_state = rospy.Publisher("/robot/state", AssemblyState, queue_size=10)
        self.pub_image = rospy.Publisher("/cameras/right_hand_camera/image", Image, queue_size=2)
        self.pub_info = rospy.Publisher("/cameras/right_hand_camera/camera_info", CameraInfo, queue_size=2)
        self.pub_truth = rospy.Publisher("/sim/ground_truth", SimGroundTruth, queue_size=10)
        self.pub_started = rospy.Publisher("/robot/sim/started", Empty, queue_size=1, latch=True)
        rospy.Subscriber("/robot/limb/right/joint_command", JointCommand, self._on_command, queue_size=1,
                         tcp_nodelay=True)
        rospy.Subscriber("/robot/limb/right/set_speed_ratio", Float64, self._on_speed_ratio, queue_size=1)
        rospy.Subscriber("/robot/limb/right/joint_command_timeout", Float64, self._on_timeout, queue_size=1)
        rospy.Subscriber("/robot/set_super_enable", Bool, self._on_enable, queue_size=10)
        rospy.Subscriber("/robot/set_super_stop", Empty, self._on_stop, queue_size=1)
        rospy.Subscriber("/robot/set_super_reset", Empty, self._on_reset, queue_size=1)
        rospy.Subscriber(self.node_params["state_topic"], State, self._on_state, queue_size=10)
        rospy.Subscriber("/sim/push_fruit", Vector3, self._on_push, queue_size=10)
        self.ik_service = rospy.Service("/ExternalTools/right/PositionKinematicsNode/IKService", SolvePositionIK,
                                        self._on_ik)
        rospy.loginfo("baxter_sim: scene %r, renderer %s, camera %dx%d at %.1f Hz, real_time_factor %.2f",
                      self.scene.name, self.sim.renderer_name, self.sim.camera.width, self.sim.camera.height,
                      self.params["camera_rate_hz"], self.params["real_time_factor"])
        self._go.set()

    # --- helpers ----------------------------------------------------------------------------------
    def _warn(self, cause: str, text: str, period_s: float = 2.0) -> None:
        """One warning per cause (kind of problem) per ``period_s`` of wall time."""
        now = time.monotonic()
        if now - self._warned.get(cause, -math.inf) >= period_s:
            self._warned[cause] = now
            rospy.logwarn("baxter_sim: %s", text)

    def _report(self, topic: str, notices: list[Notice]) -> None:
        for notice in notices:
            self._warn(f"{topic} {notice.cause}", f"{topic}: {notice.text}")

    # --- callbacks: store under the lock, the loop applies ------------------------------------------
    def _on_command(self, msg: JointCommand) -> None:
        with self._lock:
            self._pending_command = msg

    def _on_speed_ratio(self, msg: Float64) -> None:
        with self._lock:
            self._pending_speed_ratio = msg.data

    def _on_timeout(self, msg: Float64) -> None:
        with self._lock:
            self._pending_timeout = msg.data

    def _on_enable(self, msg: Bool) -> None:
        with self._lock:
            self._pending_enable = bool(msg.data)

    def _on_stop(self, _msg) -> None:
        with self._lock:
            self._stopped_estop = True
            self._pending_enable = False

    def _on_reset(self, _msg) -> None:
        with self._lock:
            self._stopped_estop = False
            self._pending_enable = False

    def _on_state(self, msg: State) -> None:
        with self._lock:
            self._pending_states.append(msg.name)

    def _on_push(self, msg: Vector3) -> None:
        offset = np.array([msg.x, msg.y, msg.z])
        if not np.isfinite(offset).all() or np.linalg.norm(offset) > 0.5:
            self._warn("push", f"ignored push {offset.tolist()} (finite, at most 0.5 m)")
            return
        with self._lock:
            self._pending_pushes.append(offset)

    # --- IK service --------------------------------------------------------------------------------
    def _on_ik(self, req):
        """SolvePositionIK, one answer per pose as on the robot: solved in the IK child process (the loop
        keeps the GIL), ``ik_budget_s`` of CPU per pose, at most ``ik_max_poses`` poses per request (Baxter
        documents no cap; the later poses get RESULT_INVALID, isValid false and no positions)."""
        with self._lock:
            current = self._q_snapshot.copy()
        resp = SolvePositionIKResponse()
        result_types = []
        cap = self.params["ik_max_poses"]
        if len(req.pose_stamp) > cap:
            self._warn("ik_cap", f"IK request with {len(req.pose_stamp)} poses: the poses after the first {cap} "
                                 "(ik_max_poses) are RESULT_INVALID")
        for i, ps in enumerate(req.pose_stamp):
            js = JointState(name=list(RIGHT_ARM_JOINTS))
            valid, kind = False, RESULT_INVALID
            frame = ps.header.frame_id
            if i >= cap:
                pass
            elif frame not in IK_FRAMES and frame != "":
                self._warn("ik_frame", f"IK pose {i}: unknown frame {frame!r} (use 'base'): RESULT_INVALID")
            else:
                position, quaternion = pose_to_arrays(ps.pose)
                seed = self._seed(req.seed_angles[i]) if i < len(req.seed_angles) else None
                try:
                    result = self.ik_solver.ik(position, quaternion, user_seed=seed, current=current,
                                               seed_mode=int(req.seed_mode),
                                               fallback_count=self.params["ik_fallback_seeds"],
                                               budget_s=self.params["ik_budget_s"])
                except InputError as err:
                    self._warn("ik_process", f"IK pose {i}: {err}: RESULT_INVALID")
                    result = None
                if result is not None and result.valid:
                    valid, kind = True, result.result_type
                    js.position = [float(v) for v in result.q]
                elif result is not None and ("quaternion" in result.reason or "position must" in result.reason):
                    self._warn("ik_input", f"IK pose {i}: {result.reason}: RESULT_INVALID")
                elif result is not None and "budget" in result.reason:
                    self._warn("ik_budget", f"IK pose {i}: {result.reason} (ik_budget_s): RESULT_INVALID")
            resp.joints.append(js)
            resp.isValid.append(valid)
            result_types.append(kind)
        resp.result_type = result_types
        return resp

    def _seed(self, js: JointState):
        if not js.position:
            return None
        if js.name:
            if len(js.name) != len(js.position):
                self._warn("ik_seed", "IK seed: name and position lengths differ; seed ignored")
                return None
            values = dict(zip(js.name, js.position))
            if not all(n in values for n in RIGHT_ARM_JOINTS):
                self._warn("ik_seed", "IK seed lacks some right-arm joints; seed ignored")
                return None
            return np.array([values[n] for n in RIGHT_ARM_JOINTS])
        return np.array(js.position) if len(js.position) == 7 else None

    # --- the simulation loop -------------------------------------------------------------------------
    def _apply_pending(self) -> None:
        with self._lock:
            cmd, self._pending_command = self._pending_command, None
            ratio, self._pending_speed_ratio = self._pending_speed_ratio, None
            timeout, self._pending_timeout = self._pending_timeout, None
            enable, self._pending_enable = self._pending_enable, None
            states, self._pending_states = self._pending_states, []
            pushes, self._pending_pushes = self._pending_pushes, []
            estop = self._stopped_estop
        if enable is not None:
            self.sim.set_enabled(enable and not estop)
        for name in states:
            self.sim.notify_state(name)
        for offset in pushes:
            self.sim.push_fruit(self.sim.scene.target_index, offset)
        for topic, value, apply in (("set_speed_ratio", ratio, self.sim.set_speed_ratio),
                                    ("joint_command_timeout", timeout, self.sim.set_command_timeout)):
            if value is not None:
                try:
                    self._report(topic, apply(value) or [])
                except Rejected as err:
                    self._warn(f"{topic} {err.cause}", f"{topic}: {err}")
        if cmd is not None:
            try:
                mode = MODES.get(cmd.mode)
                if mode is None:
                    raise Rejected("mode", f"unsupported mode {cmd.mode} (POSITION_MODE=1, VELOCITY_MODE=2, "
                                           "RAW_POSITION_MODE=4; TORQUE_MODE=3 is not simulated)")
                self._report("joint_command", self.sim.command(mode, cmd.names, cmd.command))
            except Rejected as err:
                self._warn(f"joint_command {err.cause}", f"joint_command rejected: {err}")

    def _run(self) -> None:
        """Thread body: build the simulator, wait for the ROS interface, then loop."""
        try:
            self.sim = Simulator(self.scene, self.params)
        except Exception as err:  # noqa: BLE001 - reported by the constructor in the main thread
            self._build_error = err if isinstance(err, ConfigError) else ConfigError(
                f"baxter_sim: cannot start the simulator: {type(err).__name__}: {err}")
            self._ready.set()
            return
        self._ready.set()
        while not self._go.wait(0.1):
            if self._stop or rospy.is_shutdown():
                self.sim.close()
                return
        try:
            self._loop()
        finally:
            self.sim.close()

    def _loop(self) -> None:
        p = self.params
        dt = p["step_s"]
        periods = {"clock": 1.0 / p["clock_rate_hz"], "joints": 1.0 / p["joint_state_rate_hz"],
                   "state": 1.0 / p["robot_state_rate_hz"], "camera": 1.0 / p["camera_rate_hz"],
                   "truth": 1.0 / p["ground_truth_rate_hz"]}
        due = dict.fromkeys(periods, 0.0)
        self.pub_started.publish(Empty())
        wall0, sim0 = time.monotonic(), self.sim.time_s
        while not rospy.is_shutdown() and not self._stop:
            try:
                self._apply_pending()
                self.sim.step(dt)
                t = self.sim.time_s
                stamp = rospy.Time.from_sec(t)
                if t + 1e-9 >= due["clock"]:
                    due["clock"] = t + periods["clock"]
                    self.pub_clock.publish(Clock(clock=stamp))
                with self._lock:
                    self._q_snapshot = self.sim.joint_positions()
                if t + 1e-9 >= due["joints"]:
                    due["joints"] += periods["joints"] * max(1, math.floor((t - due["joints"]) / periods["joints"]) + 1)
                    self._publish_joints(stamp)
                if t + 1e-9 >= due["state"]:
                    due["state"] = t + periods["state"]
                    self._publish_state()
                rendered = False
                truth_due = t + 1e-9 >= due["truth"] and self.pub_truth.get_num_connections() > 0
                if t + 1e-9 >= due["camera"]:
                    due["camera"] += periods["camera"]
                    if due["camera"] < t:   # never fall behind by more than one frame
                        due["camera"] = t + periods["camera"]
                    self._publish_image(stamp, segmentation=truth_due)
                    rendered = True
                if truth_due and (rendered or t - due["truth"] > periods["camera"]):
                    due["truth"] = t + periods["truth"]
                    self._publish_truth(stamp)
            except InputError as err:
                self._warn("loop", f"simulation step skipped: {err}")
            rtf = self.params["real_time_factor"]
            if rtf > 0:
                ahead = wall0 + (self.sim.time_s - sim0) / rtf - time.monotonic()
                if ahead > 0:
                    time.sleep(ahead)
                elif ahead < -0.5:  # far behind (slow machine): do not try to catch up in a burst
                    wall0, sim0 = time.monotonic(), self.sim.time_s

    def _publish_joints(self, stamp) -> None:
        names, pos, vel, eff = self.sim.joint_state()
        header = Header(stamp=stamp)
        self.pub_joints.publish(JointState(header=header, name=names, position=pos, velocity=vel, effort=eff))
        p, q = self.sim.endpoint_pose()
        twist = self.sim.endpoint_twist()
        msg = EndpointState(header=Header(stamp=stamp, frame_id="base"), pose=arrays_to_pose(p, q))
        msg.twist = Twist(linear=Vector3(*twist[:3]), angular=Vector3(*twist[3:]))
        self.pub_endpoint.publish(msg)

    def _publish_state(self) -> None:
        self.pub_state.publish(AssemblyState(ready=True, enabled=self.sim.enabled, stopped=self._stopped_estop,
                                             error=False, estop_button=AssemblyState.ESTOP_BUTTON_UNPRESSED,
                                             estop_source=AssemblyState.ESTOP_SOURCE_UNKNOWN if self._stopped_estop
                                             else AssemblyState.ESTOP_SOURCE_NONE))

    def _publish_image(self, stamp, segmentation: bool = False) -> None:
        rgb, _ = self.sim.render(segmentation=segmentation)  # the mask is kept for the ground truth
        header = Header(stamp=stamp, frame_id="eih_camera_optical")
        self.pub_image.publish(array_to_image(rgb, "rgb8", header))
        self.camera_info.header = header
        self.pub_info.publish(self.camera_info)

    def _publish_truth(self, stamp) -> None:
        gt = self.sim.ground_truth()
        pose = arrays_to_pose(gt.camera_pose[:3, 3], matrix_to_quat(gt.camera_pose[:3, :3]))
        self.pub_truth.publish(SimGroundTruth(
            header=Header(stamp=stamp, frame_id="base"), scene=self.scene.name, fruit_centre=Point(*gt.fruit_centre),
            fruit_radius=gt.fruit_radius_m, visible_fraction=gt.visible_fraction, fruit_in_view=gt.in_view,
            fruit_distance=gt.fruit_distance_m, stem_contact=gt.stem_contact, camera_pose=pose))

    def shutdown(self) -> None:
        """Stop the loop (the arm holds: nothing moves without the loop) and free pybullet."""
        self._stop = True
        if self._thread.is_alive():
            self._thread.join(timeout=2.0)
        self.ik_solver.close()


def build() -> BaxterSimNode:
    try:
        return BaxterSimNode()
    except ImportError as err:
        raise ConfigError(f"baxter_sim: cannot start the simulator: {err}") from None
