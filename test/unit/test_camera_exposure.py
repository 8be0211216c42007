"""Exposure control (eyeinhand.camera.exposure): the loop brings a dim simulated scene into its band."""
from __future__ import annotations

import numpy as np
import pytest

from eyeinhand.camera.exposure import ExposureControl, median_grey
from eyeinhand.errors import ConfigError


def control(**kw):
    args = {"target": 75.0, "band": 25.0, "min_ms": 5.0, "max_ms": 200.0, "settle_frames": 0, **kw}
    return ExposureControl(**args)


def test_within_the_band_nothing_changes_outside_it_the_exposure_moves_towards_the_target():
    loop = control()
    assert loop.update(np.full((8, 8, 3), 90, np.uint8), 50.0) is None
    longer = loop.update(np.full((8, 8, 3), 40, np.uint8), 50.0)
    shorter = loop.update(np.full((8, 8, 3), 200, np.uint8), 50.0)
    assert 50.0 < longer <= 100.0 and 25.0 <= shorter < 50.0


def test_black_and_saturated_frames_step_by_the_limit_and_the_range_holds():
    loop = control(max_step=2.0)
    assert loop.update(np.zeros((8, 8, 3), np.uint8), 50.0) == pytest.approx(100.0)
    assert loop.update(np.full((8, 8, 3), 255, np.uint8), 8.0) == pytest.approx(5.0)
    assert loop.update(np.zeros((8, 8, 3), np.uint8), 200.0) is None  # at the limit


def test_after_a_change_it_waits_the_settle_frames():
    loop = control(settle_frames=2)
    dark = np.full((8, 8, 3), 30, np.uint8)
    assert loop.update(dark, 50.0) is not None
    assert loop.update(dark, 50.0) is None and loop.update(dark, 50.0) is None
    assert loop.update(dark, 50.0) is not None


@pytest.mark.parametrize("kw, words", [({"target": 300.0}, "target"), ({"band": 200.0}, "band"),
                                       ({"min_ms": 10.0, "max_ms": 5.0}, "min_ms"), ({"damping": 0.0}, "damping")])
def test_bad_settings_are_one_line(kw, words):
    with pytest.raises(ConfigError, match=words):
        control(**kw)


def test_median_grey_of_mono_and_colour():
    assert median_grey(np.full((8, 8), 7, np.uint8)) == 7.0
    assert median_grey(np.dstack([np.full((8, 8), v, np.uint8) for v in (30, 60, 90)])) == 60.0


def test_the_loop_brings_a_dim_simulated_scene_into_the_band_through_the_simulators_exposure():
    """A paper scene under a dim warm light at a short exposure, seen from its approach: the loop's exposure reaches
    the sim camera (Simulator.exposure_ms, what baxter_sim sets from /sim/camera/exposure_ms) and the median comes
    into the band."""
    from eyeinhand.config import CONFIG_DIR, load_yaml
    from eyeinhand.detection.evaluate import approach_poses
    from eyeinhand.sim import Scene, Simulator

    data = load_yaml(CONFIG_DIR / "scenes" / "paper" / "loc03_low.yaml")
    data["camera"] = {"noise_std": 0.02, "exposure_ms": 25.0, "colour_gains": [0.5, 0.4, 0.3]}
    scene = Scene.from_dict(data)
    sim = Simulator(scene)
    try:
        pose = approach_poses(scene, 5)[1]
        loop = control(settle_frames=0)
        exposure = sim.exposure_ms
        first = median_grey(sim.render_from(pose, segmentation=False)[0])
        medians = []
        for _ in range(12):
            rgb, _ = sim.render_from(pose, segmentation=False)
            medians.append(median_grey(rgb))
            new = loop.update(rgb, exposure)
            if new is not None:
                exposure = sim.exposure_ms = new
        assert first < 75.0 - 25.0  # it starts dim
        assert all(abs(m - 75.0) <= 25.0 for m in medians[-4:]), medians
        assert 50.0 < exposure <= 200.0
    finally:
        sim.close()
