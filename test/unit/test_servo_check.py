"""`eyeinhand servo-check`: the JSON report, its checks and --case."""
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from eyeinhand.servo.ibvs import interaction_matrix

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def report():
    out = subprocess.run([sys.executable, str(ROOT / "scripts" / "eyeinhand"), "servo-check", "--json",
                          "--case", "400", "300", "0.5"], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    lines = out.stdout.strip().splitlines()
    assert len(lines) == 1
    return json.loads(lines[0])


def test_report_keys_and_verdict(report):
    for key in ("visp_available", "cases", "max_abs_diff", "us_visp", "us_numpy", "convergence_runs",
                "converged", "case", "ok"):
        assert key in report
    assert report["visp_available"] is True
    assert report["cases"] >= 200
    assert report["max_abs_diff"] <= 1e-9
    assert report["convergence_runs"] >= 50
    assert report["converged"] == report["convergence_runs"]
    assert report["decay_rate_max_rel_err"] <= 1e-3
    assert report["us_visp"] > 0 and report["us_numpy"] > 0
    assert report["ok"] is True


def test_case_is_one_point_to_the_image_centre_with_the_paper_camera(report):
    x, y, z = 80.0 / 517.0, 60.0 / 517.0, 0.5
    want = -0.3 * np.linalg.pinv(interaction_matrix(x, y, z)) @ np.array([x, y])
    np.testing.assert_allclose(report["case"]["visp"], want, rtol=0, atol=1e-12)
    np.testing.assert_allclose(report["case"]["numpy"], want, rtol=0, atol=1e-12)


def test_case_outside_the_image_is_one_line_error():
    out = subprocess.run([sys.executable, str(ROOT / "scripts" / "eyeinhand"), "servo-check", "--json",
                          "--case", "900", "300", "0.5"], capture_output=True, text=True, timeout=300)
    assert out.returncode == 1
    assert "outside" in out.stderr and len(out.stderr.strip().splitlines()) == 1
