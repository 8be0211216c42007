"""Closed-loop IBVS of a point under a pinhole camera: convergence and exponential decay at rate lambda."""
import numpy as np
import pytest

from eyeinhand.camera.model import PinholeCamera
from eyeinhand.servo.backends import IbvsLaw
from eyeinhand.servo.check import convergence
from eyeinhand.servo.closed_loop import simulate
from eyeinhand.servo.ibvs import Gain, InteractionType, LawSettings

CAMERA = PinholeCamera(640, 480, 517.0, 517.0, 320.0, 240.0)


@pytest.mark.parametrize("backend", ["visp", "numpy"])
@pytest.mark.parametrize("lam", [0.3, 0.8])
def test_error_decays_as_exp_minus_lambda_t_and_converges(backend, lam):
    runs = convergence(backend, CAMERA, lam, 8, seed=7)
    for run in runs:
        assert run.converged, run.final_error_px
        assert run.decay_rate == pytest.approx(lam, rel=1e-4)
        # not just the fitted slope: every sample is on the exponential
        predicted = run.error_norm[0] * np.exp(-lam * run.times_s)
        np.testing.assert_allclose(run.error_norm, predicted, rtol=1e-3)


@pytest.mark.parametrize("kind", [InteractionType.DESIRED, InteractionType.MEAN])
def test_desired_and_mean_matrices_also_converge(kind):
    law = IbvsLaw(LawSettings(CAMERA, Gain.constant(0.3), kind), "visp")
    desired = np.array([[CAMERA.cx, CAMERA.cy]])
    law.set_desired(desired, [0.4])
    run = simulate(law, CAMERA, np.array([[0.1, -0.07, 0.5]]), desired, duration_s=40.0)
    assert run.converged
    assert np.all(np.diff(run.error_norm) < 0)


def test_a_wrong_depth_still_converges_but_not_at_rate_lambda():
    # the paper's point: Z0 = 0.40 m is only an estimate; with the true point at 0.8 m the loop
    # still converges (one point, current matrix) but translation is over-scaled
    class WrongDepth(IbvsLaw):
        def compute(self, uv_px, depth_m):
            return super().compute(uv_px, np.full_like(np.asarray(depth_m, float), 0.4))

    law = WrongDepth(LawSettings(CAMERA, Gain.constant(0.3)), "numpy")
    desired = np.array([[CAMERA.cx, CAMERA.cy]])
    law.set_desired(desired, [0.4])
    run = simulate(law, CAMERA, np.array([[0.15, 0.1, 0.8]]), desired, duration_s=40.0)
    assert run.converged
    assert abs(run.decay_rate - 0.3) > 0.01
