"""A world map scored against ground truth (eyeinhand.world.score)."""
import numpy as np
import pytest
from geometry_msgs.msg import Point

from eyeinhand.errors import InputError
from eyeinhand.sim import Scene
from eyeinhand.world.model import FruitHypothesis
from eyeinhand.world.score import TruthFruit, scene_truth, score_map

TRUTH = [TruthFruit(0, "red", (1.0, -0.5, 0.2)), TruthFruit(1, "green", (1.0, -0.4, 0.3)),
         TruthFruit(2, "red", (1.05, -0.5, 0.35))]


def hypothesis(fruit_id, position, ripeness="ripe"):
    return FruitHypothesis(fruit_id, np.asarray(position, float), np.eye(3) * 1e-6, 0.04, ripeness, 3, ())


def test_errors_per_fruit_median_p90_misses_and_false_fruit():
    fruits = [hypothesis(7, (1.0, -0.4, 0.31), "unripe"), hypothesis(3, (1.003, -0.5, 0.204)),
              hypothesis(9, (1.3, 0.0, 0.0))]
    score = score_map(fruits, TRUTH)
    assert [f.fruit_id for f in score.fruits] == [3, 7, None]
    assert score.fruits[0].error_mm == pytest.approx(5.0)
    assert score.fruits[1].error_mm == pytest.approx(10.0) and score.fruits[1].ripeness == "unripe"
    assert score.missed == [2] and score.false_ids == (9,)
    assert score.median_mm == pytest.approx(7.5) and score.p90_mm == pytest.approx(9.5)
    summary = score.as_dict()
    assert (summary["fruits_mapped"], summary["fruits_missed"], summary["false_fruits"]) == (2, 1, 1)
    assert summary["per_fruit"][0] == {"index": 0, "kind": "red", "truth_m": [1.0, -0.5, 0.2], "fruit_id": 3,
                                       "error_mm": 5.0, "ripeness": "ripe"}


def test_one_hypothesis_counts_for_one_fruit_only():
    # two fruits 3 cm apart and one hypothesis between them: the nearer fruit gets it
    truth = [TruthFruit(0, "red", (1.0, 0.0, 0.0)), TruthFruit(1, "red", (1.0, 0.03, 0.0))]
    score = score_map([hypothesis(1, (1.0, 0.01, 0.0))], truth)
    assert [f.fruit_id for f in score.fruits] == [1, None]


def test_a_world_map_message_scores_too_and_the_gate_is_configurable():
    class Msg:  # a WorldMap's FruitHypothesis: position is a geometry_msgs/Point
        def __init__(self, fruit_id, x, y, z):
            self.id, self.position, self.ripeness = fruit_id, Point(x, y, z), "ripe"

    score = score_map([Msg(1, 1.0, -0.5, 0.23)], TRUTH[:1])
    assert score.fruits[0].error_mm == pytest.approx(30.0)
    assert score_map([Msg(1, 1.0, -0.5, 0.23)], TRUTH[:1], gate_m=0.02).missed == [0]
    empty = score_map([], TRUTH)
    assert empty.median_mm is None and empty.missed == [0, 1, 2]


def test_bad_positions_and_gates_are_refused():
    with pytest.raises(InputError, match="3 finite numbers"):
        score_map([hypothesis(1, (np.nan, 0.0, 0.0))], TRUTH)
    with pytest.raises(InputError, match="gate_m"):
        score_map([], TRUTH, gate_m=0.0)


def test_scene_truth_lists_the_scene_fruits():
    scene = Scene.load(None)
    truth = scene_truth(scene)
    assert [(t.index, t.kind) for t in truth] == [(0, "red"), (1, "green")]
    assert truth[0].centre_m == pytest.approx(scene.fruits[0].position)
    assert [t.index for t in scene_truth(scene, present=[1])] == [1]
