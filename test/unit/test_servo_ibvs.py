"""The IBVS core: interaction matrix, gains, validation, and the ViSP and numpy backends agreeing."""
import math

import numpy as np
import pytest

from eyeinhand.camera.model import PinholeCamera
from eyeinhand.errors import ConfigError, InputError
from eyeinhand.servo import backends
from eyeinhand.servo.backends import BackendUnavailable, IbvsLaw, NumpyBackend, make_backend
from eyeinhand.servo.check import compare_backends, random_case
from eyeinhand.servo.ibvs import Gain, InteractionType, LawSettings, interaction_matrix, saturate

CAMERA = PinholeCamera(640, 480, 517.0, 517.0, 320.0, 240.0)
# deliberately asymmetric, so that a swapped u0/v0 or px/py shows
ODD = PinholeCamera(800, 600, 400.0, 650.0, 410.0, 290.0)


def law(backend, camera=CAMERA, gain=None, kind=InteractionType.CURRENT, threshold=1e-6):
    result = IbvsLaw(LawSettings(camera, gain or Gain.constant(0.3), kind, threshold), backend)
    result.set_desired([[camera.cx, camera.cy]], [0.4])
    return result


def test_interaction_matrix_is_eq7_and_predicts_the_feature_motion():
    x, y, z = 0.12, -0.08, 0.6
    L = interaction_matrix(x, y, z)
    np.testing.assert_allclose(L, [[-1 / z, 0, x / z, x * y, -(1 + x * x), y],
                                   [0, -1 / z, y / z, 1 + y * y, -x * y, -x]])
    # d s / dt = L v for a static point seen from a camera moving with twist v (dP/dt = -v - w x P)
    rng = np.random.default_rng(0)
    point = np.array([x * z, y * z, z])
    for _ in range(20):
        twist = rng.normal(size=6)
        dt = 1e-7
        moved = point + dt * (-twist[:3] - np.cross(twist[3:], point))
        rate = (moved[:2] / moved[2] - point[:2] / point[2]) / dt
        np.testing.assert_allclose(rate, L @ twist, rtol=0, atol=1e-5)


def test_stacked_matrix_of_several_points_is_in_point_order():
    L = interaction_matrix([0.1, -0.2], [0.05, 0.3], [0.5, 1.5])
    np.testing.assert_allclose(L[2:], interaction_matrix(-0.2, 0.3, 1.5))


@pytest.mark.parametrize("backend", ["visp", "numpy"])
def test_pixel_to_metre_uses_the_calibration_eq8_9(backend):
    servo = law(backend, ODD)
    assert np.allclose(servo.compute([[ODD.cx, ODD.cy]], [0.4]).velocity, 0.0)
    error = servo.compute([[ODD.cx + 40.0, ODD.cy - 13.0]], [0.4]).error
    np.testing.assert_allclose(error, [40.0 / 400.0, -13.0 / 650.0], rtol=0, atol=1e-15)


@pytest.mark.parametrize("backend", ["visp", "numpy"])
@pytest.mark.parametrize("kind", list(InteractionType))
def test_control_law_is_minus_lambda_pinv_l_e(backend, kind):
    rng = np.random.default_rng(1)
    uv = rng.uniform([0, 0], [799, 599], (3, 2))
    uv_desired = rng.uniform([0, 0], [799, 599], (3, 2))
    depth, depth_desired = rng.uniform(0.2, 2.0, 3), rng.uniform(0.2, 2.0, 3)
    servo = IbvsLaw(LawSettings(ODD, Gain.constant(0.7), kind), backend)
    servo.set_desired(uv_desired, depth_desired)
    result = servo.compute(uv, depth)
    x, y = (uv - [ODD.cx, ODD.cy]).T / np.array([[ODD.fx], [ODD.fy]])
    xd, yd = (uv_desired - [ODD.cx, ODD.cy]).T / np.array([[ODD.fx], [ODD.fy]])
    e = np.stack([x - xd, y - yd], axis=1).ravel()
    current, desired = interaction_matrix(x, y, depth), interaction_matrix(xd, yd, depth_desired)
    L = {"current": current, "desired": desired, "mean": 0.5 * (current + desired)}[kind.value]
    np.testing.assert_allclose(result.error, e, rtol=0, atol=1e-15)
    np.testing.assert_allclose(result.interaction, L, rtol=0, atol=1e-12)
    np.testing.assert_allclose(result.velocity, -0.7 * np.linalg.pinv(L) @ e, rtol=0, atol=1e-10)
    assert result.lambda_ == 0.7


def test_backends_agree_to_1e9_on_every_random_case():
    # the same cases as `eyeinhand servo-check` (config seed 4): 1-5 points, random cameras, all types
    worst, worst_rel = compare_backends(240, 4)
    assert worst <= 1e-9
    assert worst_rel <= 1e-11


def test_random_cases_cover_every_point_count_type_and_gain():
    rng = np.random.default_rng(4)
    seen = set()
    for index in range(240):
        settings, uv, *_ = random_case(rng, index)
        seen.add((uv.shape[0], settings.interaction, settings.gain.kind))
    assert seen == {(n, t, g) for n in range(1, 6) for t in InteractionType for g in ("constant", "adaptive")}


def test_backends_agree_on_other_seeds_relative_to_the_velocity():
    _, worst_rel = compare_backends(60, 99)
    assert worst_rel <= 1e-11


def test_adaptive_gain_is_vispsis_formula_on_the_unscaled_velocity():
    gain = Gain.adaptive(0.9, 0.2, 4.0)
    assert gain.value(0.0) == pytest.approx(0.9)
    assert gain.value(1e6) == pytest.approx(0.2)
    assert gain.value(0.1) == pytest.approx(0.7 * math.exp(-4.0 * 0.1 / 0.7) + 0.2)
    slope = (gain.value(1e-7) - gain.value(0.0)) / 1e-7
    assert slope == pytest.approx(-4.0, rel=1e-5)
    for backend in ("visp", "numpy"):
        servo = law(backend, gain=gain)
        result = servo.compute([[450.0, 100.0]], [0.5])
        unscaled = result.velocity / -result.lambda_
        assert result.lambda_ == pytest.approx(gain.value(np.abs(unscaled).max()), abs=1e-14)
        assert 0.2 < result.lambda_ < 0.9


def test_visp_gain_function_equals_numpy():
    servo = backends.load_visp_module().Servo(517.0, 517.0, 320.0, 240.0)
    servo.set_adaptive_gain(0.9, 0.2, 4.0)
    for norm in (0.0, 0.01, 0.3, 5.0):
        assert servo.gain(norm) == pytest.approx(Gain.adaptive(0.9, 0.2, 4.0).value(norm), abs=1e-15)


def test_pseudo_inverse_threshold_is_relative_in_both_backends():
    uv, depth = [[600.0, 50.0], [100.0, 400.0]], [0.3, 0.9]
    uv_desired, depth_desired = [[300.0, 200.0], [350.0, 260.0]], [0.4, 0.4]

    def velocity(backend, threshold):
        servo = IbvsLaw(LawSettings(CAMERA, Gain.constant(0.3), pinv_threshold=threshold), backend)
        servo.set_desired(uv_desired, depth_desired)
        return servo.compute(uv, depth)

    s = np.linalg.svd(velocity("numpy", 1e-6).interaction, compute_uv=False)
    cut = 0.5 * (s[3] + s[2]) / s[0]  # between the two smallest relative singular values: drops one
    full = {b: velocity(b, 1e-6).velocity for b in ("visp", "numpy")}
    truncated = {b: velocity(b, cut).velocity for b in ("visp", "numpy")}
    np.testing.assert_allclose(truncated["visp"], truncated["numpy"], rtol=0, atol=1e-12)
    np.testing.assert_allclose(full["visp"], full["numpy"], rtol=0, atol=1e-12)
    assert np.abs(truncated["numpy"] - full["numpy"]).max() > 1e-3


def test_rank_deficient_task_gives_the_same_finite_answer():
    # two copies of the same point: a 4x6 matrix of rank 2
    for kind in InteractionType:
        out = []
        for backend in ("visp", "numpy"):
            servo = IbvsLaw(LawSettings(CAMERA, Gain.constant(0.3), kind), backend)
            servo.set_desired([[320.0, 240.0], [320.0, 240.0]], [0.4, 0.4])
            out.append(servo.compute([[400.0, 200.0], [400.0, 200.0]], [0.5, 0.5]).velocity)
        assert np.isfinite(out[0]).all()
        np.testing.assert_allclose(out[0], out[1], rtol=0, atol=1e-12)


# --- bad input ---------------------------------------------------------------------------------
@pytest.mark.parametrize("backend", ["visp", "numpy"])
@pytest.mark.parametrize("uv, depth, words", [
    ([[math.nan, 100.0]], [0.4], "finite"),
    ([[100.0, math.inf]], [0.4], "finite"),
    ([[100.0, 100.0]], [0.0], "> 0"),
    ([[100.0, 100.0]], [-0.3], "> 0"),
    ([[100.0, 100.0]], [math.nan], "> 0"),
    ([[640.0, 100.0]], [0.4], "outside"),
    ([[10.0, -3.0]], [0.4], "outside"),
    ([[10.0, 10.0], [20.0, 20.0]], [0.4, 0.4], "2 point(s) but the task has 1"),
    ([[10.0, 10.0]], [0.4, 0.4], "depth"),
    ("not numbers", [0.4], "numbers"),
])
def test_bad_features_raise_input_error(backend, uv, depth, words):
    with pytest.raises(InputError, match=None) as info:
        law(backend).compute(uv, depth)
    assert words in str(info.value)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize("backend", ["visp", "numpy"])
def test_compute_before_desired_is_refused(backend):
    servo = IbvsLaw(LawSettings(CAMERA, Gain.constant(0.3)), backend)
    with pytest.raises(InputError, match="initialise first"):
        servo.compute([[100.0, 100.0]], [0.4])


@pytest.mark.parametrize("lam", [0.0, -0.1, 1.0001, 3.0, math.nan, math.inf])
def test_lambda_outside_0_1_is_a_config_error(lam):
    with pytest.raises(ConfigError, match=r"outside \(0, 1\]"):
        Gain.constant(lam)


@pytest.mark.parametrize("args, words", [((0.3, 0.6, 1.0), "lambda_zero > lambda_infinity"),
                                         ((1.5, 0.3, 1.0), "outside (0, 1]"),
                                         ((0.6, 0.0, 1.0), "outside (0, 1]"),
                                         ((0.6, 0.3, 0.0), "slope_zero"),
                                         ((0.6, 0.3, math.nan), "slope_zero")])
def test_bad_adaptive_gain_is_a_config_error(args, words):
    with pytest.raises(ConfigError) as info:
        Gain.adaptive(*args)
    assert words in str(info.value)


def test_unknown_names_are_config_errors_listing_the_choices():
    with pytest.raises(ConfigError, match="current, desired, mean"):
        InteractionType.parse("average")
    with pytest.raises(BackendUnavailable, match="visp, numpy"):
        make_backend("opencv", LawSettings(CAMERA, Gain.constant(0.3)))
    with pytest.raises(ConfigError, match="pinv_threshold"):
        LawSettings(CAMERA, Gain.constant(0.3), pinv_threshold=-1.0)


def test_missing_extension_is_one_line_and_fallback_only_when_allowed(monkeypatch):
    def no_module(name):
        raise ImportError(f"No module named {name!r}")

    monkeypatch.setattr(backends.importlib, "import_module", no_module)
    settings = LawSettings(CAMERA, Gain.constant(0.3))
    with pytest.raises(BackendUnavailable) as info:
        make_backend("visp", settings)
    assert "eyeinhand._visp" in str(info.value) and "\n" not in str(info.value)
    backend, note = make_backend("visp", settings, allow_fallback=True)
    assert isinstance(backend, NumpyBackend)
    assert "falling back to the numpy backend" in note


def test_saturation_scales_the_whole_twist_and_keeps_its_direction():
    v = np.array([0.3, -0.4, 0.0, 0.0, 0.2, 0.0])  # |v| = 0.5 m/s, |w| = 0.2 rad/s
    out = saturate(v, 0.05, 1.0)
    np.testing.assert_allclose(out, v * 0.1)
    out = saturate(v, 1.0, 0.1)
    np.testing.assert_allclose(out, v * 0.5)
    np.testing.assert_allclose(saturate(v, 1.0, 1.0), v)
    assert np.linalg.norm(saturate(v, 0.05, 0.01)[3:]) == pytest.approx(0.01)
