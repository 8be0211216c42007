"""The SLAM pipeline end to end on synthetic sequences: both modes, bad input, slam-eval on a TUM folder."""
import json

import numpy as np
import pytest

from eyeinhand import cli
from eyeinhand.camera.model import PinholeCamera
from eyeinhand.errors import ConfigError, InputError
from eyeinhand.geometry import se3_exp
from eyeinhand.slam.evaluate import run_sequence, slam_defaults
from eyeinhand.slam.sequence import Sequence, SequenceWriter
from eyeinhand.slam.synthetic import PlaneScene
from eyeinhand.slam.system import SlamSystem

CAMERA = PinholeCamera(640, 480, 517.0, 517.0, 320.0, 240.0).scaled(320, 240)  # rendered small: fast tests


def poses(n):
    return [se3_exp(np.array([0.0015 * i, 0.0004 * i, 0.0002 * i, 0.0, 0.001 * i, 0.0])) for i in range(n)]


@pytest.fixture(scope="module")
def sequence_dir(tmp_path_factory):
    root = tmp_path_factory.mktemp("seq")
    scene = PlaneScene.two_planes(seed=3, texel_scale=2.5)  # coarse: no aliasing at 160x120
    writer = SequenceWriter(root, CAMERA)
    for i, pose in enumerate(poses(30)):
        grey, depth = scene.render(CAMERA, pose)
        writer.add(0.05 * i, np.dstack([grey] * 3).astype(np.uint8), pose, depth)
    writer.close()
    return root


def test_sequence_round_trip(sequence_dir):
    seq = Sequence.load(sequence_dir)
    assert len(seq.stamps) == 30 and seq.camera == CAMERA.__class__(**{**CAMERA.__dict__, "name": seq.camera.name})
    assert np.allclose(seq.poses_wc[10], poses(30)[10], atol=1e-6)
    assert seq.depth_m(0).max() > 0.3


def test_kinematic_mode_gives_metric_depth(sequence_dir):
    metrics = run_sequence(Sequence.load(sequence_dir), slam_defaults("kinematic"))
    assert metrics["depth_abs_rel"] < 0.03
    assert metrics["density"] > 0.3 and metrics["keyframes"] >= 2
    assert metrics["ate_rmse_m"] < 1e-9  # the poses are the ground truth


@pytest.mark.parametrize("start", ["two_view", "random"])
def test_monocular_mode_tracks_with_relative_scale(sequence_dir, start):
    metrics = run_sequence(Sequence.load(sequence_dir), slam_defaults("monocular", {"monocularInit": start}))
    assert metrics["lost_frames"] == 0 and (metrics["init_frames"] > 0) == (start == "two_view")
    assert np.isfinite(metrics["ate_rmse_m"]) and metrics["ate_pct_path"] < 5.0
    assert metrics["depth_abs_rel"] < 0.15 and metrics["density"] > 0.3


def test_bad_input_never_crashes_or_gives_nan():
    slam = SlamSystem(slam_defaults("monocular", {"monocularInit": "random"}), CAMERA)  # LSD-SLAM's start
    scene = PlaneScene.two_planes(seed=4)
    with pytest.raises(InputError):
        slam.process(np.zeros((120, 160, 3), np.uint8), 0.0)            # resolution change
    with pytest.raises(InputError):
        slam.process(np.zeros((240, 320, 2), np.uint8), 0.0)            # not an image
    grey, _ = scene.render(CAMERA, np.eye(4))
    slam.process(grey, 0.0)
    flat = np.full((240, 320), 90, np.uint8)                              # textureless view
    for i in range(3):
        result = slam.process(flat, 0.05 * (i + 1))
        assert result.pose_wc is None and not result.tracking_ok and "textureless" in result.message
    result = slam.process(grey, 0.2)                                      # back in view: tracked again
    assert result.tracking_ok and np.allclose(result.pose_wc, np.eye(4), atol=0.01)
    other, _ = PlaneScene.fronto_parallel(seed=9).render(CAMERA, np.eye(4))
    messages = []
    for i in range(slam.p["lost_reinit_frames"]):                         # lost: re-initialise with a warning
        result = slam.process(np.roll(other, 7 * i, axis=1), 0.25 + 0.05 * i)
        messages.append(result.message)
        assert result.pose_wc is None or np.isfinite(result.pose_wc).all()
        idepth, var, _ = result.keyframe.arrays()
        assert np.isfinite(idepth).all() and np.isfinite(var).all()
    assert any("re-initialising" in m for m in messages), messages
    kin = SlamSystem(slam_defaults("kinematic"), CAMERA)
    with pytest.raises(InputError):
        kin.process(grey, 0.0, None)                                      # tf gap
    with pytest.raises(InputError):
        kin.process(grey, 0.0, np.full((4, 4), np.nan))


def test_bad_parameters_are_config_errors():
    with pytest.raises(ConfigError):
        SlamSystem(slam_defaults("monocular", {"minUseGrad": -1.0}), CAMERA)
    with pytest.raises(ConfigError):
        SlamSystem(slam_defaults("sideways"), CAMERA)


def test_shifted_windows_setting_per_mode():
    # the random start (not the two-view one, which waits for parallax) makes the first frame a keyframe
    grey = np.zeros((CAMERA.height, CAMERA.width), np.uint8)
    for setting, mono, kin in (("never", False, False), ("kinematic", False, True), ("always", True, True)):
        for mode, expected in (("monocular", mono), ("kinematic", kin)):
            slam = SlamSystem(slam_defaults(mode, {"shiftedWindows": setting, "monocularInit": "random"}), CAMERA)
            slam.process(grey, 0.0, np.eye(4) if mode == "kinematic" else None)
            assert slam.current.depth.shifted_windows is expected, (setting, mode)
    with pytest.raises(ConfigError):
        SlamSystem(slam_defaults("monocular", {"shiftedWindows": "sometimes"}), CAMERA)


def test_publish_filter_setting_per_mode_and_published_arrays(sequence_dir):
    seq = Sequence.load(sequence_dir)
    for setting, mono, kin in (("never", False, False), ("kinematic", False, True), ("always", True, True)):
        for mode, expected in (("monocular", mono), ("kinematic", kin)):
            slam = SlamSystem(slam_defaults(mode, {"publishFilter": setting, "monocularInit": "random"}), seq.camera)
            assert (slam.publish_filter != (0, 0.0, 0.0, 2)) is expected, (setting, mode)
            slam.process(seq.rgb(0), float(seq.stamps[0]), seq.poses_wc[0])
            assert slam.current.prefiltered is expected, (setting, mode)  # messages mark their pixels so
    slam = SlamSystem(slam_defaults("kinematic", {"publishFilter": "always", "publishMinSupport": 3}), seq.camera)
    for i in range(8):
        slam.process(seq.rgb(i), float(seq.stamps[i]), seq.poses_wc[i])
    kf = slam.current
    idepth, var, _ = kf.arrays()  # what the node publishes
    shown = kf.depth.published_mask(*slam.publish_filter)
    assert ((idepth > 0) == shown).all() and (var[~shown] == -1).all()
    assert 0 < shown.sum() < kf.depth.valid_s.sum()
    assert (kf.depth.support[shown] >= 3).all()


def test_slam_eval_cli_json(sequence_dir, capsys):
    assert cli.main(["slam-eval", "--sequence", str(sequence_dir), "--mode", "kinematic", "--max-frames", "15",
                     "--json"]) == 0
    out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    for key in ("ate_rmse_m", "ate_pct_path", "depth_abs_rel", "depth_delta_1_25", "density", "fps", "keyframes"):
        assert key in out
    assert out["frames"] == 15


def test_slam_eval_cli_missing_folder_is_one_line(tmp_path, capsys):
    assert cli.main(["slam-eval", "--sequence", str(tmp_path / "nope")]) != 0
    assert "does not exist" in capsys.readouterr().err
