"""The severe-occlusion scene set (eyeinhand.sim.occlusion): the files are the generator's draws for the seeds of
config/scenes/occlusion/seeds.yaml, with the leaves 3-8 cm in front of the fruit, and the index says per scene
which reachable view sees the fruit (or that none does). The rendered check itself runs in the generator."""
from __future__ import annotations

import numpy as np
import pytest
import yaml

from eyeinhand.sim import occlusion
from eyeinhand.sim.kinematics import Kinematics
from eyeinhand.sim.scene import Scene

SEEDS = occlusion.load_seeds()
INDEX = yaml.safe_load((occlusion.OUT_DIR / "index.yaml").read_text())
SCENES = [(split, kind, seed) for split, kinds in SEEDS.items() for kind, seeds in kinds.items() for seed in seeds]


def test_train_and_test_seeds_are_disjoint_and_both_have_scenes_without_a_view():
    train = set(SEEDS["train"]["view"] + SEEDS["train"]["none"])
    test = set(SEEDS["test"]["view"] + SEEDS["test"]["none"])
    assert train and test and not train & test
    assert SEEDS["train"]["none"] and SEEDS["test"]["none"]


@pytest.fixture(scope="module")
def kin():
    return Kinematics.from_urdf()


@pytest.mark.parametrize("split,kind,seed", SCENES)
def test_scene_file_is_the_generators_draw(kin, split, kind, seed):
    path = occlusion.scene_path(split, seed)
    entry = INDEX[f"{split}/{path.name}"]
    assert entry["kind"] == kind
    data, _, _ = list(occlusion.draws(kin, seed, kind, split))[entry["attempts"] - 1]
    stored = yaml.safe_load(path.read_text())
    assert stored == yaml.safe_load(yaml.safe_dump(occlusion.described(data, entry)))
    scene = Scene.load(path)
    for occ in scene.occluders:
        gap = occ.distance_m - occlusion.FRUIT_RADIUS_M
        assert occlusion.GAP_RANGE_M[0] <= gap <= occlusion.GAP_RANGE_M[1]
    assert max(entry["scan_visible"].values()) <= occlusion.HIDDEN_FRACTION
    if kind == "view":
        best = entry["best_view"]
        assert best["visible"] >= occlusion.SEEN_FRACTION and entry["seeing_views"] >= 1
        named = f"azimuth {best['azimuth_deg']:+.0f}, elevation {best['elevation_deg']:+.0f} deg"
        assert named in stored["description"]
    else:
        assert entry["best_view"] is None and entry["seeing_views"] == 0
        assert entry["most_visible_reachable"] <= occlusion.HIDDEN_FRACTION
        assert "no view the planner can reach sees it" in stored["description"]


def test_the_best_view_is_a_candidate_of_the_planner_that_passes_its_reach_test(kin):
    """The index's view of a scene is one of the planner's own candidates, and its counts are the planner's reach
    test's."""
    tip_T_cam = occlusion.experiment.tip_T_camera(kin)
    split, seed = "train", SEEDS["train"]["view"][0]
    path = occlusion.scene_path(split, seed)
    best = INDEX[f"{split}/{path.name}"]["best_view"]
    planner = occlusion.view_planner(kin, Scene.load(path), tip_T_cam)
    chosen = [c for c in planner.candidates() if (c.azimuth_deg, c.elevation_deg, c.distance_m)
              == (best["azimuth_deg"], best["elevation_deg"], best["distance_m"])]
    assert len(chosen) == 1 and planner.reaches(chosen[0])
    entry = INDEX[f"{split}/{path.name}"]
    candidates = planner.candidates()
    assert len(candidates) == entry["candidate_views"]
    assert sum(planner.reaches(c) for c in candidates) == entry["reachable_views"] < len(candidates)


def test_draws_are_deterministic_per_seed(kin):
    a = next(occlusion.draws(kin, 7, "view", "train"))[0]
    b = next(occlusion.draws(kin, 7, "view", "train"))[0]
    c = next(occlusion.draws(kin, 8, "view", "train"))[0]
    assert a == b and a != c
    assert np.isclose(np.linalg.norm(np.array(next(occlusion.draws(kin, 3, "none", "x"))[1][:2])
                                     - occlusion.experiment.shoulder(kin)[:2]), occlusion.REACH_LIMIT_M, atol=1e-6)
