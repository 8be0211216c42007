"""Scoring detection against ground-truth labels (synthetic masks) and the simulator's truth."""
import numpy as np
import pytest

from eyeinhand.detection import evaluate
from eyeinhand.detection.evaluate import FRUIT, LEAF, OTHER_FRUIT, STEM, Totals, labels_from_segmentation, score_frame
from eyeinhand.errors import InputError


def truth_image():
    labels = np.zeros((60, 80), np.uint8)
    labels[10:30, 10:30] = FRUIT        # 400 px fruit
    labels[:, 50:56] = STEM             # 360 px pole
    labels[40:60, 0:20] = LEAF
    labels[40:50, 60:70] = OTHER_FRUIT  # 100 px
    return labels


def test_body_ids_become_labels():
    seg = np.array([[-1, 3, 7], [9, 4, 100]])
    labels = labels_from_segmentation(seg, {FRUIT: [7], STEM: [3, 9], LEAF: [4]})
    assert labels.tolist() == [[0, STEM, FRUIT], [STEM, LEAF, 0]]


def test_perfect_detection():
    labels = truth_image()
    fruit = labels == FRUIT
    score = score_frame(labels, fruit, fruit)
    assert (score.precision, score.recall, score.iou) == (1.0, 1.0, 1.0)
    assert score.found and score.chosen_label == FRUIT and not score.wrong_object


def test_partial_detection_counts_pixels():
    labels = truth_image()
    segmentation = np.zeros_like(labels, bool)
    segmentation[10:20, 10:30] = True     # half the fruit: 200 tp
    segmentation[0:10, 10:30] = True      # 200 px background above it: fp
    score = score_frame(labels, segmentation, segmentation)
    assert (score.tp, score.fp, score.fn) == (200, 200, 200)
    assert score.precision == pytest.approx(0.5) and score.recall == pytest.approx(0.5)
    assert score.iou == pytest.approx(200 / 600)
    assert score.chosen_label in (FRUIT, 0) and not score.wrong_object


def test_stem_as_largest_region_is_a_wrong_object():
    labels = truth_image()
    stem = labels == STEM
    segmentation = stem | (labels == FRUIT)
    score = score_frame(labels, segmentation, stem, per_region=True)
    assert score.wrong_object and score.chosen_label == STEM
    assert [r.label for r in score.regions] == [FRUIT, STEM]  # 400 px fruit region first, then the pole
    assert score.regions[0].iou == pytest.approx(1.0) and score.regions[1].iou == 0.0


def test_region_mostly_on_fruit_is_not_wrong():
    labels = truth_image()
    chosen = labels == FRUIT
    chosen[10:30, 30:35] = True  # a 100 px fringe of background beside the fruit
    assert not score_frame(labels, chosen, chosen).wrong_object


def test_other_fruit_negative_or_positive():
    labels = truth_image()
    other = labels == OTHER_FRUIT
    assert score_frame(labels, other, other).precision == 0.0
    score = score_frame(labels, other, other, other_fruit_positive=True)
    assert score.precision == 1.0 and score.recall == pytest.approx(100 / 500)


def test_nothing_found():
    labels = truth_image()
    score = score_frame(labels, np.zeros_like(labels, bool), None)
    assert not score.found and score.recall == 0.0 and score.precision == 1.0 and not score.wrong_object


def test_size_mismatch_is_an_input_error():
    with pytest.raises(InputError, match="differ in size"):
        score_frame(truth_image(), np.zeros((10, 10), bool), None)


def test_totals_sum_pixels_and_frames():
    labels = truth_image()
    totals = Totals()
    totals.add(score_frame(labels, labels == FRUIT, labels == FRUIT))
    totals.add(score_frame(labels, labels == STEM, labels == STEM))
    totals.add(score_frame(labels, np.zeros_like(labels, bool), None))
    assert totals.frames == 3 and totals.wrong_object_frames == 1 and totals.missed_frames == 1
    assert totals.precision == pytest.approx(400 / 760) and totals.recall == pytest.approx(400 / 1200)
    assert totals.as_dict()["chosen"] == {"fruit": 1, "stem": 1}


def test_simulator_truth_matches_its_segmentation():
    from eyeinhand.sim import Scene, Simulator

    sim = Simulator(Scene.load(None), params={"renderer": "tiny"})
    try:
        pose = evaluate.approach_poses(sim.scene, 1)[0]
        rgb, labels = evaluate.sim_labels(sim, pose)
        assert rgb.shape == labels.shape + (3,)
        fruit = labels == FRUIT
        assert fruit.sum() > 500
        # the fruit pixels are red and the leaf pixels green in the rendered image
        assert rgb[fruit][:, 0].mean() > 2 * rgb[fruit][:, 1].mean()
        leaf = labels == LEAF
        assert leaf.any() and rgb[leaf][:, 1].mean() > rgb[leaf][:, 0].mean()
        # the fruit's labelled pixels surround the projection of the fruit's centre (leaves may hide a part)
        centre = np.linalg.inv(pose) @ np.append(sim.scene.fruits[sim.scene.target_index].position, 1.0)
        u, v = sim.camera.project(centre[None, :3])[0]
        rows, cols = np.nonzero(fruit)
        assert cols.min() < u < cols.max() and rows.min() < v < rows.max()
    finally:
        sim.close()
