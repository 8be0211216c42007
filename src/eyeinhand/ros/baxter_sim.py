"""baxter_sim: the pybullet Baxter shim with Baxter's own ROS interface (RSDK 1.2.0) and its hand camera.

The simulation runs in one thread. ``~clock`` picks its time base: ``sim`` (it owns the clock, publishes
``/clock`` at ``~clock_rate_hz`` and stamps with sim time; needs ``/use_sim_time`` true; runs at
``~real_time_factor``) or ``wall`` (paced to real time, stamps from the wall clock, no ``/clock``; needs
``/use_sim_time`` false, as on a real Baxter, so the SDK's start-up deadlines hold on a fresh node). On the
wall clock a camera frame due while the loop lags real time by more than a frame period is dropped.
Arm callbacks only store the latest message under a lock; the loop applies them at the next step; the
gripper and digital IO commands change their state under the lock at once.

Parameters (``~name``, defaults and ranges in ``config/baxter_sim.yaml`` / ``eyeinhand.sim.simulator.SPEC``):
    ``~scene`` (str, scene YAML), ``~real_time_factor`` (1.0 = real time, 0 = as fast as possible),
    ``~step_s``, ``~renderer``, rates ``~clock_rate_hz``, ``~joint_state_rate_hz``, ``~robot_state_rate_hz``,
    ``~camera_rate_hz``, ``~ground_truth_rate_hz``, robot ``~start_enabled``, ``~command_timeout_s``,
    ``~speed_ratio``, ``~series_elastic``, ``~sea_stiffness``, ``~sea_damping``, camera ``~camera_*``, IK
    ``~ik_*``; ``~state_topic`` (str, the application's State topic that starts timed scene events and sets the
    camera's rate), ``~camera_idle_rate_hz`` and ``~camera_idle_states`` (the camera's rate while the application
    waits, :mod:`eyeinhand.sim.camera_schedule`), ``~clock`` (sim or wall).

Publishes:
    ``/clock`` (rosgraph_msgs/Clock; sim clock only), ``/robot/joint_states`` (sensor_msgs/JointState of
    both arms and head_pan: position rad, velocity rad/s, effort Nm = 0), ``/robot/limb/right/endpoint_state``
    and ``/robot/limb/left/endpoint_state`` (baxter_core_msgs/EndpointState of <side>_gripper in base; the left
    arm is parked), at ``~robot_state_rate_hz``: ``/robot/state`` (baxter_core_msgs/AssemblyState: ready only
    while enabled and not stopped; a software stop sets estop_button and estop_source UNKNOWN),
    ``/robot/end_effector/right_gripper/state`` and ``properties`` (the stand-in gripper of
    :mod:`eyeinhand.sim.peripherals`), ``/robot/head/head_state`` (pan 0, the head does not move),
    ``/robot/digital_io/<name>/state`` and ``/robot/navigators/<location>_navigator/state``,
    ``/cameras/right_hand_camera/image`` (sensor_msgs/Image rgb8, frame eih_camera_optical; rendered only
    while it has a subscriber) and ``/cameras/right_hand_camera/camera_info`` (sensor_msgs/CameraInfo),
    ``/robot/sim/started`` (std_msgs/Empty, latched), ``/sim/ground_truth`` (eyeinhand/SimGroundTruth; evaluation only).

Subscribes:
    ``/robot/limb/right/joint_command`` (baxter_core_msgs/JointCommand, POSITION_MODE, VELOCITY_MODE;
    RAW_POSITION_MODE is treated as POSITION_MODE, TORQUE_MODE is not simulated),
    ``/robot/limb/right/set_speed_ratio`` (std_msgs/Float64, clipped to [0, 1] as on Baxter) and
    ``/robot/limb/right/joint_command_timeout`` (std_msgs/Float64, s, within the range of
    ``command_timeout_s``), ``/robot/set_super_enable``
    (std_msgs/Bool), ``/robot/set_super_stop`` and ``/robot/set_super_reset`` (std_msgs/Empty),
    ``~state_topic`` (eyeinhand/State), ``/sim/push_fruit`` (geometry_msgs/Vector3: move the target fruit by
    this offset in base, m), ``/sim/camera/exposure_ms`` (std_msgs/Float64: the hand camera's exposure from the
    next frame on, ms, within the range of ``camera_exposure_ms``; image_acquisition's exposure control),
    ``/robot/end_effector/right_gripper/command`` (EndEffectorCommand),
    ``/robot/digital_io/command`` (DigitalOutputCommand: the navigator lights).

Services:
    ``/ExternalTools/right/PositionKinematicsNode/IKService`` (baxter_core_msgs/SolvePositionIK), solved in a
    child process (``eyeinhand.sim.ik_process``) so that the loop keeps the GIL; ``~ik_budget_s`` CPU per
    pose, ``~ik_max_poses`` per request, poses outside the arm's reach rejected at once.
    ``/ExternalTools/left/PositionKinematicsNode/IKService``: the same solver on the left chain (base ->
    left_gripper), seeded at the parked angles; nothing moves the left arm, so a solution is an answer only.
    ``/cameras/list`` (right_hand_camera only), ``/cameras/open`` and ``/cameras/close``
    (start and stop its images; requested settings are not applied), ``/cameras/reset`` (std_srvs/Empty).
    ``/sim/harvest`` (std_srvs/Trigger): the harvest action (``Simulator.harvest``): the fruit the camera is
    centred on at the stand-off (``~harvest_max_lateral_m``, ``~harvest_max_distance_m``) comes off the plant;
    success says whether one did, message names the fruit. Each call is also published on
    ``/sim/harvest_events`` (std_msgs/String, JSON: time_s, fruit, kind, lateral_m, distance_m, detached;
    evaluation only, like the ground truth).
    ``/sim/reset_scene`` (eyeinhand/ResetScene): the next trial without relaunching (``Simulator.reset_scene``):
    the scene file (with ``seed`` >= 0 replacing its seed) replaces the plant, the arm is back at its start
    posture at rest, pending joint commands are dropped, the camera opens again with the new scene's exposure,
    and the gripper and digital IO start over (a software stop stays: only ``/robot/set_super_reset`` clears
    it); ``time_s`` is the sim time of the reset. A scene file that cannot be read or is invalid changes
    nothing: success false and the one-line reason.

Bad input is rejected or clamped with a warning naming the value and what was expected, throttled per
cause (one line per kind of problem per 2 s wall); a rejected command or value changes nothing and the
arm never jumps (:mod:`eyeinhand.sim.commands`): a JointCommand with an unknown mode, a names/values
length mismatch, a non-finite value, a duplicate joint or a joint that is not on the right arm is
ignored whole; out-of-limit targets and velocities are clamped; a non-finite speed ratio and a command
timeout outside its range are ignored. The links never turn faster than Baxter's velocity limits,
whatever arrives (:mod:`eyeinhand.sim.joints`). IK: bad quaternions and unknown frames give RESULT_INVALID.
"""
from __future__ import annotations

import json
import math
import threading
import time
from pathlib import Path

import numpy as np
import rospy
from baxter_core_msgs.msg import (
    AssemblyState,
    DigitalIOState,
    DigitalOutputCommand,
    EndEffectorCommand,
    EndEffectorProperties,
    EndEffectorState,
    EndpointState,
    HeadState,
    JointCommand,
    NavigatorState,
)
from baxter_core_msgs.srv import (
    CloseCamera,
    CloseCameraResponse,
    ListCameras,
    ListCamerasResponse,
    OpenCamera,
    OpenCameraResponse,
    SolvePositionIK,
    SolvePositionIKResponse,
)
from geometry_msgs.msg import Point, Twist, Vector3
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import CameraInfo, Image, JointState
from std_msgs.msg import Bool, Empty, Float64, Header, String
from std_srvs.srv import Empty as EmptyService
from std_srvs.srv import EmptyResponse, Trigger, TriggerResponse

from eyeinhand.config import PACKAGE_ROOT, Param, load_yaml
from eyeinhand.errors import ConfigError, EyeInHandError, InputError
from eyeinhand.geometry import matrix_to_quat
from eyeinhand.msg import SimGroundTruth, State
from eyeinhand.ros.conversions import array_to_image, arrays_to_pose, model_to_camera_info, pose_to_arrays
from eyeinhand.ros.params import read_private
from eyeinhand.sim.camera_schedule import CameraSchedule
from eyeinhand.sim.commands import Notice, Rejected
from eyeinhand.sim.description import LEFT_ARM_JOINTS, RIGHT_ARM_JOINTS
from eyeinhand.sim.ik_process import IKProcess
from eyeinhand.sim.kinematics import RESULT_INVALID, Kinematics
from eyeinhand.sim.peripherals import NAVIGATORS, DigitalIO, EStop, StandInGripper
from eyeinhand.sim.scene import Scene
from eyeinhand.sim.simulator import SPEC, Simulator
from eyeinhand.srv import ResetScene, ResetSceneResponse

NODE_SPEC = [Param("state_topic", str, "application State topic that starts timed scene events"),
             Param("clock", str, "time base: sim (own clock on /clock) or wall (real time)", choices=("sim", "wall")),
             Param("camera_idle_rate_hz", float, "frame rate while the application waits (camera_idle_states), Hz",
                   0.0, 120.0),
             Param("camera_idle_states", list, "application states in which the camera runs at camera_idle_rate_hz")]
CAMERA = "right_hand_camera"   # the one camera of this simulator (Baxter also has left_hand_camera, head_camera)
EXPOSURE_RANGE_MS = next((p.low, p.high) for p in SPEC if p.name == "camera_exposure_ms")
ENODEV = 19                    # OpenCamera/CloseCamera err for a camera that is not there
IK_FRAMES = ("base", "/base", "torso", "/torso")  # torso_t0 is a fixed identity joint: torso == base
HARVEST_WAIT_S = 2.0           # wall time the /sim/harvest service waits for the loop, s
RESET_WAIT_S = 60.0            # wall time /sim/reset_scene waits for the loop to build the new world, s
MODES = {JointCommand.POSITION_MODE: "position", JointCommand.RAW_POSITION_MODE: "position",
         JointCommand.VELOCITY_MODE: "velocity"}


def package_path(path: str) -> str:
    """``path`` made absolute against the package's folder when it is relative ('' stays '')."""
    return str(PACKAGE_ROOT / path) if path and not Path(path).is_absolute() else path


class BaxterSimNode:
    """The shim: builds the Simulator from parameters, runs it in a thread and speaks Baxter's API."""

    def __init__(self):
        self.params = read_private("baxter_sim", SPEC)
        # the IK child first, before pybullet and its renderer load into this process
        tolerances = {"position_tolerance_m": self.params["ik_position_tolerance_m"],
                      "orientation_tolerance_rad": self.params["ik_orientation_tolerance_rad"]}
        self.ik_solver = IKProcess(Kinematics.from_urdf(joints=RIGHT_ARM_JOINTS, **tolerances))
        self.left_ik_solver = IKProcess(Kinematics.from_urdf(joints=LEFT_ARM_JOINTS, **tolerances))
        self.node_params = read_private("baxter_sim", NODE_SPEC)
        self.wall_clock = self.node_params["clock"] == "wall"
        self._check_clock(rospy.get_param("/use_sim_time", False))
        self.scene = Scene.load(package_path(self.params["scene"]) or None)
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
        self._pending_harvests: list[tuple[threading.Event, list]] = []  # (done, [HarvestResult]) for the loop
        self._pending_reset: tuple[Scene, threading.Event, list] | None = None  # (scene, done, [error or None])
        self._q_snapshot = self.sim.joint_positions()
        self._warned: dict[str, float] = {}
        self.estop = EStop()
        self.gripper = StandInGripper()
        self.digital_io = DigitalIO()
        self.camera_open = True
        self.camera_info = model_to_camera_info(self.sim.camera)
        self.camera_schedule = CameraSchedule(self.params["camera_rate_hz"], self.node_params["camera_idle_rate_hz"],
                                              self.node_params["camera_idle_states"])

        self.pub_clock = None if self.wall_clock else rospy.Publisher("/clock", Clock, queue_size=10)
        self.pub_joints = rospy.Publisher("/robot/joint_states", JointState, queue_size=10)
        self.pub_endpoint = rospy.Publisher("/robot/limb/right/endpoint_state", EndpointState, queue_size=10)
        self.pub_left_endpoint = rospy.Publisher("/robot/limb/left/endpoint_state", EndpointState, queue_size=10)
        gripper_ns = "/robot/end_effector/right_gripper/"
        self.pub_gripper_state = rospy.Publisher(gripper_ns + "state", EndEffectorState, queue_size=10)
        self.pub_gripper_properties = rospy.Publisher(gripper_ns + "properties", EndEffectorProperties, queue_size=10)
        self.pub_head = rospy.Publisher("/robot/head/head_state", HeadState, queue_size=10)
        self.pub_io = {name: rospy.Publisher(f"/robot/digital_io/{name}/state", DigitalIOState, queue_size=10)
                       for name, _, _ in self.digital_io.states()}
        self.pub_navigators = {loc: rospy.Publisher(f"/robot/navigators/{loc}_navigator/state", NavigatorState,
                                                    queue_size=10) for loc in NAVIGATORS}
        self.pub_state = rospy.Publisher("/robot/state", AssemblyState, queue_size=10)
        self.pub_image = rospy.Publisher("/cameras/right_hand_camera/image", Image, queue_size=2)
        self.pub_info = rospy.Publisher("/cameras/right_hand_camera/camera_info", CameraInfo, queue_size=2)
        self.pub_truth = rospy.Publisher("/sim/ground_truth", SimGroundTruth, queue_size=10)
        self.pub_started = rospy.Publisher("/robot/sim/started", Empty, queue_size=1, latch=True)
        self.pub_harvest = rospy.Publisher("/sim/harvest_events", String, queue_size=20)
        rospy.Subscriber("/robot/limb/right/joint_command", JointCommand, self._on_command, queue_size=1,
                         tcp_nodelay=True)
        rospy.Subscriber("/robot/limb/right/set_speed_ratio", Float64, self._on_speed_ratio, queue_size=1)
        rospy.Subscriber("/robot/limb/right/joint_command_timeout", Float64, self._on_timeout, queue_size=1)
        rospy.Subscriber("/robot/set_super_enable", Bool, self._on_enable, queue_size=10)
        rospy.Subscriber("/robot/set_super_stop", Empty, self._on_stop, queue_size=1)
        rospy.Subscriber("/robot/set_super_reset", Empty, self._on_reset, queue_size=1)
        rospy.Subscriber(self.node_params["state_topic"], State, self._on_state, queue_size=10)
        rospy.Subscriber("/sim/push_fruit", Vector3, self._on_push, queue_size=10)
        rospy.Subscriber("/sim/camera/exposure_ms", Float64, self._on_exposure, queue_size=10)
        rospy.Subscriber(gripper_ns + "command", EndEffectorCommand, self._on_gripper_command, queue_size=10)
        rospy.Subscriber("/robot/digital_io/command", DigitalOutputCommand, self._on_digital_output, queue_size=10)
        self.ik_service = rospy.Service("/ExternalTools/right/PositionKinematicsNode/IKService", SolvePositionIK,
                                        self._on_ik)
        self.left_ik_service = rospy.Service("/ExternalTools/left/PositionKinematicsNode/IKService", SolvePositionIK,
                                             self._on_left_ik)
        self.camera_services = [rospy.Service("/cameras/list", ListCameras, lambda _req: ListCamerasResponse([CAMERA])),
                                rospy.Service("/cameras/open", OpenCamera, self._on_open_camera),
                                rospy.Service("/cameras/close", CloseCamera, self._on_close_camera),
                                rospy.Service("/cameras/reset", EmptyService, lambda _req: EmptyResponse())]
        self.harvest_service = rospy.Service("/sim/harvest", Trigger, self._on_harvest)
        self.reset_service = rospy.Service("/sim/reset_scene", ResetScene, self._on_reset_scene)
        rospy.loginfo("baxter_sim: scene %r, renderer %s, camera %dx%d at %.1f Hz, %s",
                      self.scene.name, self.sim.renderer_name, self.sim.camera.width, self.sim.camera.height,
                      self.params["camera_rate_hz"], "wall clock (real time, no /clock)" if self.wall_clock
                      else f"sim clock on /clock, real_time_factor {self.params['real_time_factor']:.2f}")
        self._go.set()

    # --- helpers ----------------------------------------------------------------------------------
    def _check_clock(self, use_sim_time) -> None:
        """The clock mode must agree with /use_sim_time, else every other node would wait or misread stamps."""
        if self.wall_clock and use_sim_time:
            raise ConfigError("baxter_sim: clock 'wall' publishes no /clock, but /use_sim_time is true: set "
                              "/use_sim_time false or clock sim (baxter_sim.launch clock:=sim)")
        if not self.wall_clock and not use_sim_time:
            raise ConfigError("baxter_sim: clock 'sim' stamps everything with sim time from 0 s, but /use_sim_time "
                              "is not true: set /use_sim_time true or clock wall (baxter_sim.launch clock:=wall)")
        if self.wall_clock and self.params["real_time_factor"] != 1.0:
            raise ConfigError(f"baxter_sim: clock 'wall' runs at real time; real_time_factor must be 1.0, got "
                              f"{self.params['real_time_factor']} (use clock sim to run slower or faster)")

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
            self.estop.stop()
            self._pending_enable = False

    def _on_reset(self, _msg) -> None:
        with self._lock:
            self.estop.reset()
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

    def _on_exposure(self, msg: Float64) -> None:
        value = float(msg.data)
        if not (math.isfinite(value) and EXPOSURE_RANGE_MS[0] <= value <= EXPOSURE_RANGE_MS[1]):
            self._warn("exposure", f"ignored exposure {value} ms (expected {EXPOSURE_RANGE_MS[0]:g}-"
                                   f"{EXPOSURE_RANGE_MS[1]:g} ms)")
            return
        with self._lock:
            self.sim.exposure_ms = value

    def _on_harvest(self, _req) -> TriggerResponse:
        """The harvest action, done by the loop at its next step (the simulator is single-threaded)."""
        done, slot = threading.Event(), []
        with self._lock:
            self._pending_harvests.append((done, slot))
        if not done.wait(HARVEST_WAIT_S) or not slot:
            return TriggerResponse(success=False,
                                   message=f"the simulation loop did not answer within {HARVEST_WAIT_S} s")
        result = slot[0]
        self.pub_harvest.publish(String(data=json.dumps(
            {"time_s": result.time_s, "fruit": result.fruit, "kind": result.kind, "lateral_m": result.lateral_m,
             "distance_m": result.distance_m, "detached": result.detached})))
        rospy.loginfo("baxter_sim: harvest: %s", result.message)
        return TriggerResponse(success=result.detached, message=result.message)

    def _on_reset_scene(self, req) -> ResetSceneResponse:
        """The next trial's scene, built by the loop at its next step; a bad scene file changes nothing."""
        try:
            data = load_yaml(Path(package_path(req.scene_file)))
            if req.seed >= 0:
                data["seed"] = int(req.seed)
            scene = Scene.from_dict(data, source=Path(req.scene_file).name)
        except (EyeInHandError, OSError, ValueError, TypeError) as err:
            rospy.logwarn("baxter_sim: reset_scene refused: %s", err)
            return ResetSceneResponse(success=False, message=f"scene {req.scene_file!r} refused: {err}")
        done, slot = threading.Event(), []
        with self._lock:
            if self._pending_reset is not None:
                return ResetSceneResponse(success=False, message="another reset_scene is under way")
            self._pending_reset = (scene, done, slot)
        if not done.wait(RESET_WAIT_S) or not slot:
            return ResetSceneResponse(success=False,
                                      message=f"the simulation loop did not reset within {RESET_WAIT_S:.0f} s")
        if slot[0] is not None:
            return ResetSceneResponse(success=False, message=slot[0])
        rospy.loginfo("baxter_sim: scene reset to %r (seed %d)", scene.name, scene.seed)
        return ResetSceneResponse(success=True, message=f"scene {scene.name} (seed {scene.seed})", time_s=slot[1])

    def _reset_scene(self, scene: Scene) -> str | None:
        """In the loop: rebuild the world for ``scene`` and start the robot's parts over; an error or None."""
        try:
            self.sim.reset_scene(scene)
        except Exception as err:  # noqa: BLE001 - pybullet's errors are plain; the loop must go on
            return f"the new world could not be built: {type(err).__name__}: {err}"
        self.scene = scene
        with self._lock:
            self._pending_command = self._pending_speed_ratio = self._pending_timeout = None
            self._pending_pushes = []
            self._q_snapshot = self.sim.joint_positions()
            self.gripper = StandInGripper()
            self.digital_io = DigitalIO()
            self.camera_open = True
        return None

    # peripherals: applied under the lock at once (the loop only reads them)
    def _on_gripper_command(self, msg: EndEffectorCommand) -> None:
        try:
            with self._lock:
                notices = self.gripper.handle(msg.command, msg.args, msg.sender, msg.sequence)
            self._report("gripper command", notices)
        except Rejected as err:
            self._warn(f"gripper {err.cause}", f"gripper command ignored: {err}")

    def _on_digital_output(self, msg: DigitalOutputCommand) -> None:
        try:
            with self._lock:
                self.digital_io.set_output(msg.name, msg.value)
        except Rejected as err:
            self._warn(err.cause, str(err))

    def _on_open_camera(self, req):
        """The hand camera streams at its configured mode (config/baxter_sim.yaml): the requested
        resolution, rate and controls are not applied (a warning says so)."""
        if req.name != CAMERA:
            self._warn("open camera", f"/cameras/open: no camera {req.name!r} in this simulator (only {CAMERA})")
            return OpenCameraResponse(err=ENODEV)
        s = req.settings
        if (s.width, s.height) != (self.sim.camera.width, self.sim.camera.height) or s.controls:
            self._warn("open camera settings", f"/cameras/open {CAMERA}: {s.width}x{s.height} at {s.fps} fps with "
                       f"{len(s.controls)} control(s) not applied; it streams {self.sim.camera.width}x"
                       f"{self.sim.camera.height} at {self.params['camera_rate_hz']} Hz")
        self.camera_open = True
        return OpenCameraResponse(err=0)

    def _on_close_camera(self, req):
        if req.name != CAMERA:
            return CloseCameraResponse(err=ENODEV)
        self.camera_open = False   # no images until /cameras/open
        return CloseCameraResponse(err=0)

    # --- IK service --------------------------------------------------------------------------------
    def _on_ik(self, req):
        with self._lock:
            current = self._q_snapshot.copy()
        return self._solve_ik(req, self.ik_solver, RIGHT_ARM_JOINTS, "right_gripper", current)

    def _on_left_ik(self, req):
        """The left arm's IK, by the same solver on the left chain, seeded at its parked angles. Nothing moves
        the left arm (it has no joint command here): a solution is an answer only."""
        return self._solve_ik(req, self.left_ik_solver, LEFT_ARM_JOINTS, "left_gripper",
                              np.asarray(self.params["left_positions"], float))

    def _solve_ik(self, req, solver: IKProcess, joints, link: str, current: np.ndarray):
        """SolvePositionIK for one arm, one answer per pose as on the robot: solved in the arm's IK child process
        (the loop keeps the GIL), ``ik_budget_s`` of CPU per pose, at most ``ik_max_poses`` poses per request
        (Baxter documents no cap; the later poses get RESULT_INVALID, isValid false and no positions)."""
        side = link.split("_")[0]
        resp = SolvePositionIKResponse()
        result_types = []
        cap = self.params["ik_max_poses"]
        if len(req.pose_stamp) > cap:
            self._warn("ik_cap", f"{side} IK request with {len(req.pose_stamp)} poses: the poses after the first {cap} "
                                 "(ik_max_poses) are RESULT_INVALID")
        for i, ps in enumerate(req.pose_stamp):
            js = JointState(name=list(joints))
            valid, kind = False, RESULT_INVALID
            frame = ps.header.frame_id
            if i >= cap:
                pass
            elif frame not in IK_FRAMES and frame != "":
                self._warn("ik_frame", f"{side} IK pose {i}: unknown frame {frame!r} (use 'base'): RESULT_INVALID")
            else:
                position, quaternion = pose_to_arrays(ps.pose)
                seed = self._seed(req.seed_angles[i], joints) if i < len(req.seed_angles) else None
                try:
                    result = solver.ik(position, quaternion, user_seed=seed, current=current,
                                       seed_mode=int(req.seed_mode), link=link,
                                       fallback_count=self.params["ik_fallback_seeds"],
                                       budget_s=self.params["ik_budget_s"])
                except InputError as err:
                    self._warn("ik_process", f"{side} IK pose {i}: {err}: RESULT_INVALID")
                    result = None
                if result is not None and result.valid:
                    valid, kind = True, result.result_type
                    js.position = [float(v) for v in result.q]
                elif result is not None and ("quaternion" in result.reason or "position must" in result.reason):
                    self._warn("ik_input", f"{side} IK pose {i}: {result.reason}: RESULT_INVALID")
                elif result is not None and "budget" in result.reason:
                    self._warn("ik_budget", f"{side} IK pose {i}: {result.reason} (ik_budget_s): RESULT_INVALID")
            resp.joints.append(js)
            resp.isValid.append(valid)
            result_types.append(kind)
        resp.result_type = result_types
        return resp

    def _seed(self, js: JointState, joints):
        if not js.position:
            return None
        if js.name:
            if len(js.name) != len(js.position):
                self._warn("ik_seed", "IK seed: name and position lengths differ; seed ignored")
                return None
            values = dict(zip(js.name, js.position))
            if not all(n in values for n in joints):
                self._warn("ik_seed", "IK seed lacks some of the arm's joints; seed ignored")
                return None
            return np.array([values[n] for n in joints])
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
            harvests, self._pending_harvests = self._pending_harvests, []
            reset, self._pending_reset = self._pending_reset, None
            stopped = self.estop.stopped
        if reset is not None:  # the commands that came before it belong to the previous trial
            scene, done, slot = reset
            slot += [self._reset_scene(scene), self.sim.time_s]
            done.set()
            cmd = ratio = timeout = None
            pushes = []
        if enable is not None:
            self.sim.set_enabled(enable and not stopped)
        for name in states:
            self.sim.notify_state(name)
            self.camera_schedule.note_state(name)
        for offset in pushes:
            self.sim.push_fruit(self.sim.scene.target_index, offset)
        for done, slot in harvests:
            slot.append(self.sim.harvest())
            done.set()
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
        due = dict.fromkeys(("clock", "joints", "state", "truth"), 0.0)
        self.pub_started.publish(Empty())
        rtf = 1.0 if self.wall_clock else self.params["real_time_factor"]
        wall0, sim0 = time.monotonic(), self.sim.time_s
        epoch = time.time() - self.sim.time_s   # wall clock: stamp = epoch + sim time, re-anchored on a slip
        while not rospy.is_shutdown() and not self._stop:
            try:
                self._apply_pending()
                self.sim.step(dt)
                t = self.sim.time_s
                stamp = rospy.Time.from_sec(epoch + t if self.wall_clock else t)
                if not self.wall_clock and t + 1e-9 >= due["clock"]:
                    due["clock"] = t + periods["clock"]
                    self.pub_clock.publish(Clock(clock=stamp))
                with self._lock:
                    self._q_snapshot = self.sim.joint_positions()
                if t + 1e-9 >= due["joints"]:
                    due["joints"] += periods["joints"] * max(1, math.floor((t - due["joints"]) / periods["joints"]) + 1)
                    self._publish_joints(stamp)
                if t + 1e-9 >= due["state"]:
                    due["state"] = t + periods["state"]
                    self._publish_state(stamp)
                rendered = False
                truth_due = t + 1e-9 >= due["truth"] and self.pub_truth.get_num_connections() > 0
                # on the wall clock a frame due while the loop lags real time by more than a frame period is
                # dropped (as a loaded camera driver drops frames), so the arm keeps real time
                if self.camera_schedule.due(t) and self.camera_open and not (
                        self.wall_clock and time.monotonic() - (wall0 + t - sim0) > periods["camera"]):
                    if self.pub_image.get_num_connections() > 0:   # render only for someone
                        self._publish_image(stamp, segmentation=truth_due)
                        rendered = True
                    elif self.pub_info.get_num_connections() > 0:
                        self._publish_info(Header(stamp=stamp, frame_id="eih_camera_optical"))
                if truth_due and (rendered or t - due["truth"] > periods["camera"]):
                    due["truth"] = t + periods["truth"]
                    self._publish_truth(stamp)
            except InputError as err:
                self._warn("loop", f"simulation step skipped: {err}")
            if rtf > 0:
                ahead = wall0 + (self.sim.time_s - sim0) / rtf - time.monotonic()
                if ahead > 0:
                    time.sleep(ahead)
                elif ahead < -0.5:  # far behind (slow machine): do not try to catch up in a burst
                    wall0, sim0 = time.monotonic(), self.sim.time_s
                    epoch = time.time() - self.sim.time_s

    def _publish_joints(self, stamp) -> None:
        names, pos, vel, eff = self.sim.joint_state()
        header = Header(stamp=stamp)
        self.pub_joints.publish(JointState(header=header, name=names, position=pos, velocity=vel, effort=eff))
        p, q = self.sim.endpoint_pose()
        twist = self.sim.endpoint_twist()
        msg = EndpointState(header=Header(stamp=stamp, frame_id="base"), pose=arrays_to_pose(p, q))
        msg.twist = Twist(linear=Vector3(*twist[:3]), angular=Vector3(*twist[3:]))
        self.pub_endpoint.publish(msg)
        self.pub_left_endpoint.publish(EndpointState(header=Header(stamp=stamp, frame_id="base"),
                                                     pose=arrays_to_pose(*self.sim.left_endpoint)))

    def _publish_state(self, stamp) -> None:
        """/robot/state and the other parts' states (gripper, head, digital IO, navigators)."""
        with self._lock:
            state = self.estop.fields(self.sim.enabled)
            gripper = self.gripper.state()
            io = self.digital_io.states()
            navigators = {loc: self.digital_io.navigator(loc) for loc in NAVIGATORS}
        self.pub_state.publish(AssemblyState(**state))
        self.pub_gripper_state.publish(EndEffectorState(timestamp=stamp, **gripper))
        self.pub_gripper_properties.publish(EndEffectorProperties(**self.gripper.properties()))
        # the head does not move here: pan stays at head_pan's 0 rad and panning is not enabled
        self.pub_head.publish(HeadState(pan=0.0, isTurning=False, isNodding=False, isPanEnabled=False))
        for name, value, input_only in io:
            self.pub_io[name].publish(DigitalIOState(state=DigitalIOState.ON if value else DigitalIOState.OFF,
                                                     isInputOnly=input_only))
        for loc, fields in navigators.items():
            self.pub_navigators[loc].publish(NavigatorState(**fields))

    def _publish_image(self, stamp, segmentation: bool = False) -> None:
        rgb, _ = self.sim.render(segmentation=segmentation)  # the mask is kept for the ground truth
        header = Header(stamp=stamp, frame_id="eih_camera_optical")
        self.pub_image.publish(array_to_image(rgb, "rgb8", header))
        self._publish_info(header)

    def _publish_info(self, header: Header) -> None:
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
        self.left_ik_solver.close()


def build() -> BaxterSimNode:
    try:
        return BaxterSimNode()
    except ImportError as err:
        raise ConfigError(f"baxter_sim: cannot start the simulator: {err}") from None
