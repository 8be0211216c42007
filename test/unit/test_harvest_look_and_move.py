"""LookAndMove (the open-loop baseline) on the kinematic fake world of test_harvest.py, routed in by YAML."""
from __future__ import annotations

import numpy as np
from test_harvest import FakeWorld, config

from eyeinhand.harvest.machine import build_machine

LAM = "transitions_look_and_move.yaml"


def run_until_ready(world, cfg, on_state=None):
    machine = build_machine(world, cfg)
    trace = []

    def on_start(label, ud):
        trace.append(label)
        if on_state is not None:
            on_state(label, world)
        if label == "Ready" and len(trace) > 2:
            world.stop = True

    machine.register_start_cb(on_start)
    machine.execute()
    return machine, trace


def test_the_yaml_table_alone_reroutes_scan_to_look_and_move():
    world = FakeWorld()
    machine, trace = run_until_ready(world, config(transitions_file=LAM))
    assert trace == ["ColdBoot", "Ready", "MoveToHome", "ScanPlant", "LookAndMove", "Ready"]
    result = machine.userdata["servo_result"]
    assert result["reason"].startswith("look-and-move")
    # the fruit stood still: one estimate from the apparent size is enough to land in front of it
    assert world.lateral_error_m() <= 0.010, world.lateral_error_m()
    assert 0.0 <= world.stop_distance_m() <= 0.060, world.stop_distance_m()
    assert not world.servo_goals  # no servo streaming at all


def test_the_servo_table_still_servos():
    world = FakeWorld()
    _, trace = run_until_ready(world, config())
    assert trace == ["ColdBoot", "Ready", "MoveToHome", "ScanPlant", "VisualServo", "Ready"]


def test_out_of_reach_stand_off_backs_off_along_the_approach_line():
    world = FakeWorld(reach_x=1.00)
    machine, trace = run_until_ready(world, config(transitions_file=LAM))
    assert trace[-2:] == ["LookAndMove", "Ready"]
    result = machine.userdata["servo_result"]
    assert result["backoff_m"] > 0.0
    assert world.pose[0, 3] <= 1.00 + 1e-9
    assert world.lateral_error_m() <= 0.010


def _push_after(world, state, delay_s, offset):
    pushed = {}

    def on_state(label, w):
        if label == state and not pushed:
            pushed["t"] = w.t
            w.events.append((w.t + delay_s, lambda ww: ww.fruit.__iadd__(np.asarray(offset, float))))

    return on_state, pushed


def test_a_push_after_sensing_is_not_followed_but_the_servo_follows_it():
    push = [0.0, 0.03, 0.0]
    world = FakeWorld()
    reads = []
    latest = world.latest_features
    world.latest_features = lambda: (reads.append(world.t), latest())[1]
    # push when the sensing frame has been taken: just after the arm started its open-loop approach
    machine = build_machine(world, config(transitions_file=LAM))
    state = {"label": None, "pushed_at": None}

    def on_start(label, ud):
        state["label"] = label
        if label == "Ready" and state["pushed_at"] is not None:
            world.stop = True

    orig_move_to = world.move_to

    def move_to(target):
        handle = orig_move_to(target)
        if state["label"] == "LookAndMove" and world.move_calls == 1:
            state["pushed_at"] = world.t
            world.events.append((world.t + 0.3, lambda w: w.fruit.__iadd__(np.asarray(push))))
        if state["label"] == "LookAndMove":
            world.move_calls += 1
        return handle

    world.move_calls = 0
    world.move_to = move_to
    machine.register_start_cb(on_start)
    machine.execute()
    assert world.move_calls == 2  # sensing pose, then one open-loop move
    np.testing.assert_allclose(world.fruit, [1.10, -0.47, 0.20])
    # no sensing during the approach: no feature read after the push
    assert not [t for t in reads if t > state["pushed_at"] + 0.3 + 1e-6]
    assert world.lateral_error_m() > 0.020  # it went where the fruit was

    servo_world = FakeWorld()
    on_state, pushed = _push_after(servo_world, "VisualServo", 3.0, push)
    run_until_ready(servo_world, config(), on_state)
    np.testing.assert_allclose(servo_world.fruit, [1.10, -0.47, 0.20])
    assert servo_world.lateral_error_m() <= 0.010


def test_every_strategy_names_a_valid_table():
    from eyeinhand.eval.harvest import STRATEGIES

    for table in STRATEGIES.values():
        world = FakeWorld()
        build_machine(world, config(transitions_file=table))  # TransitionTableError if they do not fit
    assert set(STRATEGIES) == {"servo", "look-and-move", "views", "mts"}
