"""export-sequence writes a TUM-style folder of a simulated scan that slam-eval can read."""
import numpy as np

from eyeinhand import cli
from eyeinhand.config import CONFIG_DIR
from eyeinhand.slam.export import scan_poses
from eyeinhand.slam.sequence import Sequence


def test_scan_poses_start_at_the_start_and_move_smoothly():
    start = np.eye(4)
    start[:3, 3] = [0.7, -0.5, 0.2]
    poses = scan_poses(start, 50, 0.12, 0.03, 0.05)
    assert np.allclose(poses[0], start)
    steps = np.linalg.norm(np.diff([p[:3, 3] for p in poses], axis=0), axis=1)
    assert steps.max() < 0.01 and steps.min() > 0.0
    for p in poses:
        assert np.allclose(p[:3, :3] @ p[:3, :3].T, np.eye(3), atol=1e-9)


def test_export_sequence_cli_writes_a_readable_folder(tmp_path):
    out = tmp_path / "scan"
    assert cli.main(["export-sequence", "--scene", str(CONFIG_DIR / "scenes" / "default.yaml"), str(out),
                     "--frames", "3", "--no-noise"]) == 0
    seq = Sequence.load(out)
    assert len(seq.stamps) == 3 and seq.camera.width == 640 and seq.camera.fx > 0
    assert all(p is not None for p in seq.poses_wc)
    depth = seq.depth_m(0)
    assert depth is not None and (depth > 0).mean() > 0.5 and 0.2 < np.median(depth[depth > 0]) < 3.0
    assert seq.rgb(2).shape == (480, 640, 3)
    assert not np.allclose(seq.poses_wc[0], seq.poses_wc[2])


def test_export_sequence_rejects_a_missing_scene(tmp_path, capsys):
    assert cli.main(["export-sequence", "--scene", str(tmp_path / "none.yaml"), str(tmp_path / "x")]) != 0
    assert "does not exist" in capsys.readouterr().err


def test_export_back_m_moves_the_scan_along_the_optical_axis(tmp_path):
    scene = str(CONFIG_DIR / "scenes" / "default.yaml")
    seqs = {}
    for back in ("0", "0.2"):
        out = tmp_path / f"back{back}"
        assert cli.main(["export-sequence", "--scene", scene, str(out), "--frames", "2", "--no-noise",
                         "--back-m", back]) == 0
        seqs[back] = Sequence.load(out)
    near, far = seqs["0"].poses_wc[0], seqs["0.2"].poses_wc[0]
    assert np.allclose(near[:3, :3], far[:3, :3])
    assert np.allclose(far[:3, 3], near[:3, 3] - 0.2 * near[:3, 2], atol=1e-6)
    d_near, d_far = seqs["0"].depth_m(0), seqs["0.2"].depth_m(0)
    centre = (slice(200, 280), slice(280, 360))
    assert np.median(d_far[centre][d_far[centre] > 0]) > np.median(d_near[centre][d_near[centre] > 0]) + 0.1
