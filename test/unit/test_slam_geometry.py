"""Sim(3) maths, LSD-SLAM's camToWorld layout and the Umeyama alignment used by the SLAM evaluation."""
import numpy as np
import pytest

from eyeinhand.geometry import quat_to_matrix, so3_exp
from eyeinhand.slam.geometry import Sim3, umeyama


def test_lsd_layout_carries_scale():
    r = so3_exp(np.array([0.3, -1.2, 0.7]))
    sim = Sim3(r, np.array([0.1, -0.2, 0.3]), 2.5)
    lsd = sim.to_lsd()
    assert lsd.shape == (7,) and np.isclose(np.linalg.norm(lsd[:4]), 2.5, rtol=1e-6)
    back = Sim3.from_lsd(lsd)
    assert np.allclose(back.matrix(), sim.matrix(), atol=1e-5)


def test_sim3_compose_and_inverse():
    a = Sim3(quat_to_matrix([0.1, 0.2, 0.3, 0.9]), np.array([1.0, 2.0, 3.0]), 0.5)
    b = Sim3(quat_to_matrix([-0.3, 0.1, 0.0, 0.8]), np.array([-1.0, 0.5, 0.2]), 3.0)
    x = np.random.default_rng(0).normal(size=(5, 3))
    assert np.allclose((a @ b).apply(x), a.apply(b.apply(x)))
    assert np.allclose(a.inverse().apply(a.apply(x)), x)


@pytest.mark.parametrize("scale", [1.0, 0.37, 4.2])
def test_umeyama_recovers_a_known_similarity(scale):
    rng = np.random.default_rng(3)
    source = rng.normal(size=(50, 3))
    truth = Sim3(quat_to_matrix(rng.normal(size=4)), rng.normal(size=3), scale)
    target = truth.apply(source) + rng.normal(scale=1e-4, size=source.shape)
    est = umeyama(source, target)
    assert np.isclose(est.scale, scale, rtol=1e-3)
    assert np.allclose(est.rotation, truth.rotation, atol=1e-3)
    assert np.allclose(est.translation, truth.translation, atol=1e-3)


def test_umeyama_without_scale_and_reflection_guard():
    rng = np.random.default_rng(4)
    source = rng.normal(size=(30, 3))
    r = quat_to_matrix([0.2, -0.4, 0.1, 0.9])
    est = umeyama(source, source @ r.T + 1.0, with_scale=False)
    assert est.scale == 1.0 and np.isclose(np.linalg.det(est.rotation), 1.0)
    assert np.allclose(est.rotation, r, atol=1e-9)
    with pytest.raises(ValueError):
        umeyama(source[:2], source[:2])
