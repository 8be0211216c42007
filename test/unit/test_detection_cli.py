"""`eyeinhand detect`: JSON lines, overlays, --params, and one-line errors for bad files."""
import json
import subprocess
from pathlib import Path

import cv2
import numpy as np
import pytest

from eyeinhand import cli

ROOT = Path(__file__).resolve().parents[2]


def write_scene(path, centre, radius=40, colour=(180, 20, 20)):
    rgb = np.zeros((480, 640, 3), np.uint8)
    rgb[:] = (40, 120, 30)
    cv2.circle(rgb, centre, radius, colour, -1)
    assert cv2.imwrite(str(path), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    return path


@pytest.fixture()
def images(tmp_path):
    return [write_scene(tmp_path / "a.png", (200, 150)), write_scene(tmp_path / "b.png", (420, 330), 60)]


def test_json_one_object_per_image(images, capsys):
    assert cli.main(["detect", *map(str, images), "--json"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert len(lines) == 2
    first, second = (json.loads(line) for line in lines)
    for key in ("found", "cog_x", "cog_y", "size_px", "bbox", "time_ms"):
        assert key in first
    assert first["found"] and abs(first["cog_x"] - 200) < 0.5 and abs(first["cog_y"] - 150) < 0.5
    assert len(first["bbox"]) == 4 and first["time_ms"] > 0
    assert abs(second["cog_x"] - 420) < 0.5 and second["size_px"] > first["size_px"]


def test_text_output_and_overlay(images, tmp_path, capsys):
    out_dir = tmp_path / "overlays"
    assert cli.main(["detect", str(images[0]), "--save-overlay", str(out_dir)]) == 0
    assert "fruit at (200.0, 150.0)" in capsys.readouterr().out
    overlay = cv2.imread(str(out_dir / "a_overlay.png"))
    assert overlay is not None and overlay.shape == (480, 640, 3)


def test_params_select_another_detector(tmp_path, capsys):
    image = write_scene(tmp_path / "yellow.png", (300, 200), colour=(230, 200, 30))
    params = tmp_path / "p.yaml"
    params.write_text("detector: hsi_range\n")
    assert cli.main(["detect", str(image), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["found"] is False  # the paper's a-threshold ignores yellow
    assert cli.main(["detect", str(image), "--json", "--params", str(params)]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["found"] and result["detector"] == "hsi_range" and abs(result["cog_x"] - 300) < 0.5


@pytest.mark.parametrize("content, words", [(b"", "empty file"), (b"\x89PNG\r\n\x1a\n\x00\x00", "truncated")])
def test_bad_files_one_line_and_nonzero(images, tmp_path, capsys, content, words):
    bad = tmp_path / "bad.png"
    bad.write_bytes(content)
    assert cli.main(["detect", str(bad), str(images[0]), "--json"]) == 1
    captured = capsys.readouterr()
    assert len(captured.out.strip().splitlines()) == 1  # the good image is still processed
    err = captured.err.strip().splitlines()
    assert len(err) == 1 and words in err[0] and "bad.png" in err[0]


def test_missing_file_and_bad_params(tmp_path, capsys):
    assert cli.main(["detect", str(tmp_path / "nope.png")]) == 1
    assert "cannot read" in capsys.readouterr().err
    params = tmp_path / "p.yaml"
    params.write_text("detector: nonsense\n")
    assert cli.main(["detect", str(tmp_path / "nope.png"), "--params", str(params)]) == 1
    assert "unknown detector 'nonsense'" in capsys.readouterr().err


def test_script_prints_no_traceback(tmp_path):
    bad = tmp_path / "empty.jpg"
    bad.write_bytes(b"")
    proc = subprocess.run([str(ROOT / "scripts" / "eyeinhand"), "detect", str(bad)], capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 1
    assert proc.stderr.strip().count("\n") == 0 and "Traceback" not in proc.stderr and "empty file" in proc.stderr


def test_refused_regions_are_named(tmp_path, capsys):
    rgb = np.zeros((480, 640, 3), np.uint8)
    rgb[:] = (40, 120, 30)
    rgb[:, 300:330] = (180, 20, 20)  # a red, stem-like strip across the image and nothing else
    path = tmp_path / "strip.png"
    assert cv2.imwrite(str(path), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    assert cli.main(["detect", str(path)]) == 0
    out = capsys.readouterr().out
    assert "no fruit" in out and "refused: elongated (aspect" in out
    assert cli.main(["detect", str(path), "--json"]) == 0
    line = json.loads(capsys.readouterr().out)
    assert not line["found"] and line["rejected"][0].startswith("elongated")
