"""The evaluation's view of a running harvest: collects the state trace and ground truth, starts a cycle.

Used by ``eyeinhand harvest`` (and the rostests): it is the only ROS code that reads
``/sim/ground_truth``. The records go to :func:`eyeinhand.eval.scoring.score_cycle`, the same
function the offline bag scorer uses.
"""
from __future__ import annotations

import threading
import time

import rospy
from sensor_msgs.msg import CameraInfo
from std_msgs.msg import String

from eyeinhand.eval import messages
from eyeinhand.eval.scoring import score_cycle
from eyeinhand.msg import FruitFeatures, SimGroundTruth, State


class CycleMonitor:
    """Subscribes to the state machine, the ground truth and the camera calibration."""

    def __init__(self, state_topic: str = messages.STATE_TOPIC, truth_topic: str = messages.TRUTH_TOPIC,
                 camera_info_topic: str = messages.CAMERA_INFO_TOPIC):
        self._lock = threading.Condition()
        self.states = []
        self.truth = []
        self.features = []
        self.focal = None
        self.servo_result = None
        self.start_pub = rospy.Publisher("/state_machine_start", String, queue_size=1)
        self._subs = [rospy.Subscriber(state_topic, State, self._on_state, queue_size=50),
                      rospy.Subscriber(truth_topic, SimGroundTruth, self._on_truth, queue_size=200),
                      rospy.Subscriber(camera_info_topic, CameraInfo, self._on_info, queue_size=1),
                      rospy.Subscriber(messages.SERVO_RESULT_TOPIC, String, self._on_servo_result, queue_size=5),
                      rospy.Subscriber(messages.FEATURES_TOPIC, FruitFeatures, self._on_features, queue_size=50)]

    def _on_state(self, msg) -> None:
        with self._lock:
            self.states.append(messages.state_event(msg))
            self._lock.notify_all()

    def _on_truth(self, msg) -> None:
        with self._lock:
            self.truth.append(messages.truth_sample(msg))

    def _on_features(self, msg) -> None:
        with self._lock:
            self.features.append(messages.feature_sample(msg))

    def _on_servo_result(self, msg) -> None:
        with self._lock:
            self.servo_result = messages.servo_result(msg)

    def _on_info(self, msg) -> None:
        with self._lock:
            if self.focal is None and msg.K[0] > 0:
                self.focal = messages.focal_lengths(msg)

    def current(self) -> str | None:
        with self._lock:
            return self.states[-1].name if self.states else None

    def wait_for(self, predicate, timeout_wall_s: float) -> bool:
        """Wait (wall clock) until ``predicate(states)`` holds; False on timeout or shutdown."""
        deadline = time.monotonic() + timeout_wall_s
        with self._lock:
            while not predicate(self.states):
                remaining = deadline - time.monotonic()
                if remaining <= 0 or rospy.is_shutdown():
                    return False
                self._lock.wait(min(remaining, 0.2))
        return True

    def start_cycle(self, timeout_wall_s: float) -> bool:
        """Send 'start' on /state_machine_start until the machine leaves Ready."""
        deadline = time.monotonic() + timeout_wall_s
        count = len(self.states)
        while time.monotonic() < deadline and not rospy.is_shutdown():
            self.start_pub.publish(String(data="start"))
            if self.wait_for(lambda s: len(s) > count and any(e.name != "Ready" for e in s[count:]), 1.0):
                return True
        return False

    def run_cycle(self, ready_timeout_wall_s: float, cycle_timeout_wall_s: float) -> tuple[dict, str | None]:
        """Wait for Ready, start one cycle, wait until Ready again; returns (score, problem or None)."""
        t_wall = time.monotonic()
        if not self.wait_for(lambda s: bool(s) and s[-1].name == "Ready", ready_timeout_wall_s):
            return self.score(None), f"the state machine did not reach Ready within {ready_timeout_wall_s:.0f} s " \
                                     f"(last state {self.current()})"
        start_index = len(self.states)
        t_wall = time.monotonic()
        if not self.start_cycle(30.0):
            return self.score(None), "the cycle did not start within 30 s of sending 'start'"
        done = self.wait_for(lambda s: any(e.name == "Ready" for e in s[start_index + 1:]), cycle_timeout_wall_s)
        rospy.sleep(0.3)  # let the last ground-truth samples of the cycle arrive (sim time)
        wall = time.monotonic() - t_wall
        if not done:
            return self.score(wall), f"the cycle did not end within {cycle_timeout_wall_s:.0f} s (wall)"
        return self.score(wall), None

    def score(self, wall_time_s) -> dict:
        with self._lock:
            states, truth, focal, features = list(self.states), list(self.truth), self.focal, list(self.features)
        fx, fy = focal if focal is not None else (float("nan"), float("nan"))
        out = score_cycle(states, truth, fx, fy, wall_time_s, features)
        out["servo_result"] = self.servo_result
        return out
