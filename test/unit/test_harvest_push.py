"""eyeinhand harvest --push-cm: the per-run scene copy, the simulator firing it for either strategy, scoring."""
from __future__ import annotations

import numpy as np
import pytest
import yaml

from eyeinhand import config
from eyeinhand.errors import InputError
from eyeinhand.eval import harvest
from eyeinhand.eval.cycle_score import StateEvent, TruthSample, score_cycle
from eyeinhand.sim import Scene, Simulator
from eyeinhand.sim.experiment import look_at

SCENE = {
    "name": "push-test", "seed": 3, "plant": {"position": [1.07, -0.5, -0.92]},
    "fruits": [{"position": [1.21, -0.43, 0.45], "diameter_m": 0.08, "kind": "green", "peduncle": False},
               {"position": [1.0, -0.5, 0.2], "diameter_m": 0.09, "target": True, "peduncle": False}],
    "leaves": {"count": 0}, "backdrop": False, "camera": {"noise_std": 0.0},
}


def write_scene(tmp_path):
    path = tmp_path / "scene.yaml"
    path.write_text(yaml.safe_dump(SCENE))
    return path


@pytest.mark.parametrize("strategy, state", [("servo", "VisualServo"), ("look-and-move", "LookAndMove")])
def test_push_copy_targets_the_fruit_after_the_approach_state(tmp_path, strategy, state):
    args, summary = harvest.scene_launch_args(write_scene(tmp_path), None, tmp_path, 3.0, strategy)
    copy = next(a.split(":=", 1)[1] for a in args if a.startswith("scene:="))
    scene = Scene.load(copy)
    assert copy != str((tmp_path / "scene.yaml").resolve()) and summary["seed"] == 3
    (event,) = scene.events
    cfg = config.defaults("harvest")["push"]
    assert event.fruit == 1 and event.after_state == state
    np.testing.assert_allclose(event.offset_m, [0.0, 0.03, 0.0])
    assert event.delay_s == cfg["delay_s"] and event.duration_s == cfg["duration_s"]
    assert event.within_m == cfg["within_m"] > 0.0


def _camera_near_fruit(sim, fruit, distance_m):
    """Joint angles that put the hand camera ``distance_m`` before ``fruit`` (along +x), looking at it."""
    q = sim.joint_positions()
    tip_T_cam = np.linalg.inv(sim.kin.transform(q, "right_gripper")) @ sim.camera_pose(q)
    tip = look_at(fruit - [distance_m, 0.0, 0.0], fruit) @ np.linalg.inv(tip_T_cam)
    res = sim.ik(tip)
    assert res.valid, res.reason
    return res.q


def test_the_simulator_fires_the_look_and_move_push_near_the_fruit_only_for_that_state(tmp_path):
    args, _ = harvest.scene_launch_args(write_scene(tmp_path), None, tmp_path, 3.0, "look-and-move")
    sim = Simulator(Scene.load(next(a.split(":=", 1)[1] for a in args if a.startswith("scene:="))))
    cfg = config.defaults("harvest")["push"]
    try:
        start = sim.fruit_position(1).copy()
        assert np.linalg.norm(sim.camera_pose()[:3, 3] - start) > cfg["within_m"] + 0.05
        near = _camera_near_fruit(sim, start, cfg["within_m"] - 0.03)
        sim.notify_state("VisualServo")
        sim.reset_joints(near)
        sim.step(2.0)
        np.testing.assert_allclose(sim.fruit_position(1), start)  # not the approach state of this strategy
        sim.reset_joints(_camera_near_fruit(sim, start, cfg["within_m"] + 0.05))
        sim.notify_state("LookAndMove")
        sim.step(2.0)
        np.testing.assert_allclose(sim.fruit_position(1), start)  # in the state, but the camera is not near yet
        sim.reset_joints(near)
        sim.step(cfg["delay_s"] + 0.02)
        sim.step(0.02)
        assert not np.allclose(sim.fruit_position(1), start)  # the push has begun
        for _ in range(int((cfg["duration_s"] + 0.2) / 0.02)):
            sim.step(0.02)
        np.testing.assert_allclose(sim.fruit_position(1), start + [0.0, 0.03, 0.0], atol=1e-9)
    finally:
        sim.close()


@pytest.mark.parametrize("bad", [0.0, -2.0, float("nan"), 500.0])
def test_bad_push_is_refused(tmp_path, bad):
    with pytest.raises(InputError, match="--push-cm"):
        harvest.scene_launch_args(write_scene(tmp_path), None, tmp_path, bad, "servo")


def test_score_reports_how_far_the_fruit_moved_during_the_cycle():
    pose = np.eye(4)
    pose[:3, :3] = [[0, 0, 1], [-1, 0, 0], [0, -1, 0]]  # optical z along base +x
    pose[:3, 3] = [1.0, -0.5, 0.2]
    states = [StateEvent(0.0, "Ready"), StateEvent(1.0, "MoveToHome"), StateEvent(2.0, "LookAndMove"),
              StateEvent(9.0, "Ready")]
    truth = [TruthSample(t, np.array([1.1, -0.5 + (0.025 if t >= 5.0 else 0.0), 0.2]), 0.045, pose, False)
             for t in np.arange(0.0, 12.0, 0.5)]
    out = score_cycle(states, truth, 517.0, 517.0)
    assert out["fruit_displacement_mm"] == 25.0
    assert out["reached"] and not out["success"] and out["lateral_error_mm"] == 25.0
