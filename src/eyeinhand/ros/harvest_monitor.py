"""The evaluation's view of a running harvest: collects the state trace and ground truth, starts a cycle.

Used by ``eyeinhand harvest`` (:mod:`eyeinhand.ros.harvest_runner`) and the rostests: it is the only
ROS code that reads ``/sim/ground_truth``. The cycle logic (which events are the started cycle, when
it ended, how) is the ROS-free :class:`eyeinhand.eval.cycle_watch.CycleWatch`; this class only wires
it to the topics. The records go to :func:`eyeinhand.eval.cycle_score.score_cycle`, the same
function the offline bag scorer uses.
"""
from __future__ import annotations

import rospy
from sensor_msgs.msg import CameraInfo
from std_msgs.msg import String

from eyeinhand.eval import messages
from eyeinhand.eval.cycle_watch import CycleWatch
from eyeinhand.msg import FruitFeatures, SimGroundTruth, State


class CycleMonitor(CycleWatch):
    """Subscribes to the state machine, the ground truth, the features and the camera calibration."""

    def __init__(self, state_topic: str = messages.STATE_TOPIC, truth_topic: str = messages.TRUTH_TOPIC,
                 camera_info_topic: str = messages.CAMERA_INFO_TOPIC):
        super().__init__()
        self.start_pub = rospy.Publisher("/state_machine_start", String, queue_size=1)
        self._subs = [
            rospy.Subscriber(state_topic, State, lambda m: self.add_state(messages.state_event(m)), queue_size=50),
            rospy.Subscriber(truth_topic, SimGroundTruth, lambda m: self.add_truth(messages.truth_sample(m)),
                             queue_size=200),
            rospy.Subscriber(camera_info_topic, CameraInfo, self._on_info, queue_size=1),
            rospy.Subscriber(messages.SERVO_RESULT_TOPIC, String,
                             lambda m: self.set_servo_result(messages.servo_result(m)), queue_size=5),
            rospy.Subscriber(messages.FEATURES_TOPIC, FruitFeatures,
                             lambda m: self.add_feature(messages.feature_sample(m)), queue_size=50)]
        rospy.on_shutdown(self.close)

    def _on_info(self, msg) -> None:
        if msg.K[0] > 0:
            self.set_focal(messages.focal_lengths(msg))

    def now(self) -> float:
        return rospy.get_time()

    def request_start(self) -> None:
        self.start_pub.publish(String(data="start"))
