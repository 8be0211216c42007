"""What the harvest states need from the world, as an abstract interface (implemented by ROS or a fake)."""
from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np


class HarvestFault(Exception):
    """A fault that sends the machine through Error (a dead node, a failed move); the message is the cause."""


@dataclass(frozen=True)
class Features:
    """Fruit features of one image (the fields of eyeinhand/FruitFeatures that the states use)."""

    stamp_s: float
    found: bool
    cog_x: float = 0.0
    cog_y: float = 0.0
    size_px: int = 0
    bbox: tuple[int, int, int, int] = (0, 0, 0, 0)
    image_width: int = 640
    image_height: int = 480

    @property
    def coverage(self) -> float:
        """Fraction of the image covered by the fruit region."""
        return self.size_px / float(max(1, self.image_width * self.image_height))


@dataclass(frozen=True)
class MoveOutcome:
    reached: bool
    message: str = ""
    preempted: bool = False


class MoveHandle(ABC):
    """A running MoveArm goal."""

    @abstractmethod
    def done(self) -> bool: ...

    @abstractmethod
    def outcome(self) -> MoveOutcome: ...

    @abstractmethod
    def cancel(self) -> None: ...


class HarvestPorts(ABC):
    """The outside world of the harvest states. Times are in the robot's clock (sim time in simulation)."""

    @abstractmethod
    def now(self) -> float:
        """Current time, s."""

    @abstractmethod
    def sleep(self, seconds: float) -> None:
        """Sleep on the robot's clock."""

    @abstractmethod
    def shutdown_requested(self) -> bool: ...

    @abstractmethod
    def paused(self) -> bool:
        """True while a pause request holds the arm."""

    @abstractmethod
    def take_start_request(self) -> str | None:
        """The pending start request (its text), consumed; None when there is none."""

    @abstractmethod
    def missing_requirements(self) -> list[str]:
        """Names of required nodes/services/topics not available yet (empty when all are there)."""

    @abstractmethod
    def hand_eye(self) -> np.ndarray:
        """tip_T_camera: the camera optical frame in the end-effector frame (4x4)."""

    @abstractmethod
    def endpoint(self) -> np.ndarray | None:
        """base_T_tip now (4x4), None when unknown."""

    @abstractmethod
    def endpoint_at(self, stamp_s: float) -> np.ndarray | None:
        """base_T_tip at (or nearest to) ``stamp_s``."""

    @abstractmethod
    def move_to(self, base_T_tip: np.ndarray) -> MoveHandle:
        """Start a pre-emptable move of the end effector."""

    @abstractmethod
    def reachable(self, base_T_tip: np.ndarray) -> bool:
        """Whether the robot's IK finds joint angles for this end-effector pose."""

    @abstractmethod
    def send_servo_goal(self, base_T_tip: np.ndarray) -> None:
        """Stream one servo goal (the arm follows in small joint steps)."""

    @abstractmethod
    def stop_servo(self) -> None:
        """End the servo stream now: the arm decelerates to rest (the robot controller's damped stop) and holds."""

    @abstractmethod
    def servo_status(self) -> str:
        """The robot control node's servo status: idle, tracking, or ik_failed: reason."""

    @abstractmethod
    def controller_heartbeat(self) -> float | None:
        """When the robot controller (robot_control_right_arm) last showed it is alive, robot clock, s; None before.

        Its servo status is latched (it stays "tracking" after the node died), so liveness comes from a
        stream the controller keeps publishing while it runs.
        """

    @abstractmethod
    def latest_features(self) -> Features | None:
        """The newest features received (None before the first)."""

    def camera_silent_s(self) -> float | None:
        """How long the camera has sent nothing (its camera_info comes with every image), s; None when unknown.

        Tells a dead camera from a dead detection when the features stop."""
        return None

    @abstractmethod
    def servo_initialize(self) -> None:
        """Start a new servo task (raises HarvestFault when the servo node does not answer)."""

    @abstractmethod
    def servo_velocity(self, features: Features, depth_m: float) -> np.ndarray:
        """Camera velocity (vx, vy, vz, wx, wy, wz) in the optical frame from one feature; HarvestFault on failure."""

    @abstractmethod
    def camera_intrinsics(self) -> tuple[float, float, float]:
        """(fx, cx, cy) of the hand camera, px, from its calibration."""

    @abstractmethod
    def fruit_depth(self) -> float | None:
        """A fresh metric depth of the fruit centre along the optical axis, m, or None."""

    @abstractmethod
    def log(self, level: str, message: str) -> None:
        """Log one line; level is debug, info, warn or error."""

    def depth_frames(self, since_s: float) -> list:
        """Metric depth frames (:class:`eyeinhand.viewplan.grid.DepthFrame`) stamped after ``since_s``, oldest
        first: the kinematic SLAM keyframes with the detector's fruit region. [] where no depth source runs (the
        paper's graph); only the view planner (config/transitions_views.yaml) needs them."""
        return []

    def show_map(self, grid) -> None:
        """Show the view planner's occupancy grid (:class:`eyeinhand.viewplan.grid.OccupancyGrid`), e.g. in rviz;
        nothing by default."""
        return None
