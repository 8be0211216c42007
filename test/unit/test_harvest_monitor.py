"""The cycle monitor's logic without ROS (eyeinhand.eval.cycle_watch): which events are the started cycle,
an Error -> Ready as a failed cycle with its cause, and waiting for the late records instead of sleeping."""
from __future__ import annotations

import threading

import numpy as np

from eyeinhand.eval.cycle_score import StateEvent, TruthSample
from eyeinhand.eval.cycle_watch import CycleWatch

CAM_ROT = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])  # optical z along base +x


def truth(t, x):
    pose = np.eye(4)
    pose[:3, :3] = CAM_ROT
    pose[:3, 3] = [x, -0.497, 0.196]
    return TruthSample(t, np.array([1.10, -0.50, 0.20]), 0.045, pose, False)


AT_FRUIT, AWAY = 1.02, 0.7  # camera x at the stand-off (35 mm from the surface), and at home
SERVO_RESULT = {"reason": "arm fully extended"}


class FakeMachine(CycleWatch):
    """A state machine that answers the first start request with ``script``; ``late`` records arrive only once
    the watch blocks waiting for something (as messages on other topics can come after the final Ready)."""

    def __init__(self, clock: float, script: list, late: list = ()):
        super().__init__()
        self.clock, self.script, self.late = clock, script, list(late)
        self.requests = 0
        self.blocked = threading.Event()

    def now(self) -> float:
        return self.clock

    def request_start(self) -> None:
        self.requests += 1
        if self.requests == 1:
            self.deliver(self.script)
            if self.late:
                threading.Thread(target=self._deliver_late, daemon=True).start()

    def deliver(self, records) -> None:
        for record in records:
            if isinstance(record, StateEvent):
                self.add_state(record)
            elif isinstance(record, TruthSample):
                self.add_truth(record)
            else:
                self.set_servo_result(record)

    def _deliver_late(self) -> None:
        while self.late:
            if self.blocked.wait(10.0):
                self.blocked.clear()
                self.deliver([self.late.pop(0)])

    def wait_until(self, predicate, timeout_wall_s):
        with self._lock:
            if not predicate():
                self.blocked.set()
        return super().wait_until(predicate, timeout_wall_s)


def ev(name, t, description=""):
    return StateEvent(t, name, description)


# before the run: an Error -> Ready at start-up and an earlier (failed) cycle, both to be ignored
HISTORY = [ev("ColdBoot", 0.0), ev("Error", 0.5, "not ready: no joint_states"), ev("Ready", 1.0),
           ev("MoveToHome", 2.0), ev("Error", 3.0, "an earlier cycle"), ev("Ready", 4.0), truth(1.0, AWAY)]
CYCLE = [ev("Ready", 5.05), ev("MoveToHome", 5.1), truth(6.0, AWAY), ev("ScanPlant", 8.0), ev("VisualServo", 15.0),
         truth(24.9, AT_FRUIT - 0.01), ev("Ready", 25.0)]


def machine(script, late=()):
    watch = FakeMachine(5.0, script, late)
    watch.deliver(HISTORY)
    return watch


def test_the_cycle_is_the_one_started_not_the_first_in_the_trace():
    watch = machine(CYCLE + [truth(25.0, AT_FRUIT), SERVO_RESULT])
    score, problem = watch.run_cycle(1.0, 5.0)
    assert problem is None, problem
    assert [name for name, _ in score["states"]] == ["MoveToHome", "ScanPlant", "VisualServo"]
    assert score["cycle_time_s"] == 19.9  # from its own start event (5.1) to the next Ready (25.0)
    assert score["success"], score["failure"]
    assert score["servo_result"] == SERVO_RESULT


def test_a_start_stamped_before_the_request_is_found_by_arrival():
    """On a loaded machine the state machine can stamp its reaction with an older /clock than the monitor's:
    here the request goes out at 5.2 and MoveToHome is stamped 5.1."""
    watch = machine(CYCLE + [truth(25.0, AT_FRUIT), SERVO_RESULT])
    watch.clock = 5.2
    score, problem = watch.run_cycle(1.0, 5.0)
    assert problem is None, problem
    assert watch.requests == 1 and watch.requested_s == 5.1
    assert score["cycle_time_s"] == 19.9 and score["success"], score["failure"]


def test_an_error_then_ready_is_a_failed_cycle_with_its_cause():
    cause = "MoveToHome: no fresh robot state (endpoint_state not received yet)"
    script = [ev("MoveToHome", 5.1), ev("Error", 5.2, cause), ev("Ready", 5.3), truth(5.3, AWAY)]
    score, problem = machine(script).run_cycle(1.0, 5.0)
    assert problem == f"Error: {cause}"
    assert not score["success"] and score["failure"].startswith(f"Error: {cause}")
    assert [name for name, _ in score["states"]] == ["MoveToHome", "Error"]


def test_it_waits_for_the_ground_truth_and_servo_result_after_the_final_ready():
    """The final sample and the servo result arrive after Ready: the score must still use them."""
    watch = machine(CYCLE, late=[truth(25.0, AT_FRUIT), SERVO_RESULT])
    score, problem = watch.run_cycle(1.0, 5.0, settle_timeout_wall_s=10.0)
    assert problem is None and not watch.late
    assert score["stop_distance_mm"] == 35.16  # the sample at the final Ready (45.14 mm from the one before it)
    assert score["servo_result"] == SERVO_RESULT


def test_a_cycle_that_does_not_end_or_start_is_a_problem():
    script = [ev("MoveToHome", 5.1), ev("ScanPlant", 8.0)]
    score, problem = machine(script).run_cycle(1.0, 0.3)
    assert problem == "the cycle did not end within 0 s (wall)" and not score["success"]
    silent = machine([])
    score, problem = silent.run_cycle(1.0, 5.0, start_timeout_wall_s=0.5)
    assert problem == "the cycle did not start within 0 s of sending 'start'" and silent.requests >= 1


def test_no_ready_is_a_problem_naming_the_last_state():
    watch = FakeMachine(0.0, [])
    watch.add_state(ev("ColdBoot", 0.0))
    _, problem = watch.run_cycle(0.2, 5.0)
    assert problem == "the state machine did not reach Ready within 0 s (last state ColdBoot)"


def test_after_forget_the_next_trial_is_scored_without_the_earlier_records():
    """A reset at sim time 4.5 (the next trial in the same graph): the earlier ground truth (another fruit) and
    servo result are gone, a late sample stamped before the reset is dropped, the machine is still in Ready."""
    watch = machine(CYCLE + [truth(25.0, AT_FRUIT), SERVO_RESULT])
    watch.add_truth(TruthSample(4.0, np.array([0.5, 0.5, 0.5]), 0.045, np.eye(4), True))  # the old scene
    watch.set_servo_result({"reason": "an earlier trial"})
    watch.forget(4.5)
    watch.add_truth(TruthSample(4.4, np.array([0.5, 0.5, 0.5]), 0.045, np.eye(4), True))  # late, before the reset
    assert watch.current() == "Ready" and len(watch.states) == 1
    assert watch.truth == [] and watch.servo_result is None
    score, problem = watch.run_cycle(1.0, 5.0)
    assert problem is None and score["success"], score["failure"]
    assert not score["stem_contact"] and score["servo_result"] == SERVO_RESULT
