"""The paper's experiment scenes: generated files up to date, on a 0.5 m arc, home reachable, fruit not."""
import numpy as np
import pytest

from eyeinhand.config import load_yaml
from eyeinhand.sim import experiment as ex
from eyeinhand.sim.kinematics import Kinematics


@pytest.fixture(scope="module")
def kin():
    return Kinematics.from_urdf()


@pytest.mark.parametrize("level", ex.LEVELS)
def test_files_are_the_generated_ones(kin, level):
    for k in range(ex.LOCATIONS):
        data = load_yaml(ex.OUT_DIR / f"loc{k + 1:02d}_{level}.yaml")
        assert data == ex.scene_dict(kin, k, level), "run: python -m eyeinhand.sim.experiment"


def test_locations_span_a_half_metre_arc_at_the_fruit_radius(kin):
    s1 = ex.shoulder(kin)
    fruits = np.array([ex.location(kin, k)["fruit"] for k in range(ex.LOCATIONS)])
    radii = np.linalg.norm(fruits[:, :2] - s1[:2], axis=1)
    np.testing.assert_allclose(radii, 1.05, atol=1e-9)
    arc = sum(np.linalg.norm(np.diff(fruits[:, :2], axis=0), axis=1))
    assert 0.45 < arc <= 0.5
    assert np.all(fruits[:, 0] > 0.9)  # in front of the robot


@pytest.mark.parametrize("k", [0, 9])
def test_home_is_reachable_and_the_fruit_just_out_of_reach(kin, k):
    facts = ex.check(kin, k)
    assert facts["home_reachable"] and not facts["fruit_reachable"]
    assert 0.0 < facts["short_of_fruit_m"] < 0.10


def test_view_table_straight_on_low_occlusion_is_seen_and_reached_high_is_hidden():
    ((daz, el, visible, reach),) = ex.view_table(0, "low", azimuths=(0,), elevations=(0,), distances=(0.105,))
    assert (daz, el) == (0, 0) and visible > 0.5
    assert reach == 0.105                         # the camera can get within the success distance
    ((_, _, hidden, _),) = ex.view_table(0, "high", azimuths=(0,), elevations=(0,), distances=())
    assert hidden < 0.05                          # high occlusion: the leaf in front hides it from home


def test_high_occlusion_hides_the_fruit_from_home_and_one_scan_side_but_not_the_other(kin):
    from eyeinhand.sim.scene import Scene
    from eyeinhand.sim.simulator import Simulator

    scene = Scene.load(ex.OUT_DIR / "loc02_high.yaml")
    sim = Simulator(scene, {"camera_noise_std": 0.0})
    try:
        views = {name: sim.visible_fraction(pose)[0] for name, pose in ex.scan_views(kin, scene).items()}
    finally:
        sim.close()
    sides = sorted(v for name, v in views.items() if name != "home")
    assert views["home"] < 0.01 and sides[0] < 0.01 and sides[-1] > 0.8
