"""The simulator's IK service handler (baxter_sim._on_ik) and its IK child process, without a ROS master."""
import threading

import numpy as np
import pytest
import rospy
from baxter_core_msgs.srv import SolvePositionIKRequest

from eyeinhand import config
from eyeinhand.errors import InputError
from eyeinhand.ros.baxter_sim import BaxterSimNode
from eyeinhand.ros.conversions import arrays_to_pose_stamped
from eyeinhand.sim.description import RIGHT_ARM_JOINTS
from eyeinhand.sim.ik_process import IKProcess
from eyeinhand.sim.kinematics import RESULT_INVALID, SEED_CURRENT, Kinematics

UNTUCK = np.array([0.08, -1.0, 1.19, 1.94, -0.67, 1.03, 0.5])


@pytest.fixture(scope="module")
def kin():
    return Kinematics.from_urdf()


class CountingSolver:
    """The in-process solver in place of the child process, counting the poses it is asked to solve."""

    def __init__(self, kin):
        self.kin, self.calls = kin, 0

    def ik(self, *args, **kwargs):
        self.calls += 1
        return self.kin.ik(*args, **kwargs)


def handler(kin, **params):
    node = BaxterSimNode.__new__(BaxterSimNode)  # the handler's state only: no simulator, no ROS master
    node._lock, node._q_snapshot, node._warned = threading.Lock(), UNTUCK.copy(), {}
    node.params = {**config.defaults("baxter_sim"), **params}
    node.ik_solver = CountingSolver(kin)
    return node


def test_poses_beyond_the_cap_are_result_invalid_with_no_positions(kin):
    node = handler(kin, ik_max_poses=3)
    p, q = kin.fk(UNTUCK)
    req = SolvePositionIKRequest(seed_mode=SolvePositionIKRequest.SEED_AUTO)
    req.pose_stamp = [arrays_to_pose_stamped(p, q, "base", rospy.Time()) for _ in range(5)]
    resp = node._on_ik(req)
    assert node.ik_solver.calls == 3
    assert list(resp.isValid) == [True, True, True, False, False]
    types = list(resp.result_type)  # a list, or bytes when it came over the wire: ints either way
    assert types[:3] == [SEED_CURRENT] * 3 and types[3:] == [RESULT_INVALID] * 2
    assert len(resp.joints) == 5
    for js in resp.joints[3:]:
        assert list(js.name) == list(RIGHT_ARM_JOINTS) and not js.position  # as the robot: names, no positions


def test_unreachable_pose_is_invalid_and_the_next_one_still_solved(kin):
    node = handler(kin)
    p, q = kin.fk(UNTUCK)
    req = SolvePositionIKRequest(seed_mode=SolvePositionIKRequest.SEED_AUTO)
    req.pose_stamp = [arrays_to_pose_stamped(pos, q_, "base", rospy.Time()) for pos, q_ in
                      (((1.6, -0.5, 0.2), (0.0, 0.7071068, 0.0, 0.7071068)), (p, q))]
    resp = node._on_ik(req)
    assert list(resp.isValid) == [False, True]
    assert not resp.joints[0].position and len(resp.joints[1].position) == 7


def test_child_process_gives_the_in_process_answer_and_exits_on_close(kin):
    solver = IKProcess(kin)
    try:
        rng = np.random.default_rng(2)
        for _ in range(3):
            p, q = kin.fk(rng.uniform(kin.lower, kin.upper))
            here, there = kin.ik(p, q, current=UNTUCK), solver.ik(p, q, current=UNTUCK)
            assert here.valid == there.valid and here.result_type == there.result_type
            if here.valid:
                np.testing.assert_array_equal(here.q, there.q)
    finally:
        solver.close()
    assert solver.process.returncode == 0
    with pytest.raises(InputError, match="IK process is gone"):
        solver.ik((0.6, -0.5, 0.2), (0.0, 0.7071068, 0.0, 0.7071068), current=UNTUCK)
