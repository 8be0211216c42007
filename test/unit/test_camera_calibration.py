"""Camera model files, rectification, colour gains and chessboard calibration (paper 2.1.2, 3.3.2)."""
import cv2
import numpy as np
import pytest

from eyeinhand import cli, config
from eyeinhand.camera.calibration import board_points, calibrate, find_corners, parse_board, render_board_view
from eyeinhand.camera.gains import ColourGains, estimate_gains, load_gains, parse_roi, save_gains
from eyeinhand.camera.model import PinholeCamera, load_camera_info, save_camera_info
from eyeinhand.camera.rectify import Rectifier
from eyeinhand.errors import ConfigError, InputError

PAPER = PinholeCamera(640, 480, 517.0, 517.0, 320.0, 240.0)
DISTORTED = PinholeCamera(640, 480, 517.0, 517.0, 320.0, 240.0, (-0.25, 0.08, 0.0005, -0.0003, 0.0))


def board_views(camera, count, seed=1, cols=9, rows=6, square_m=0.025):
    """Rendered views of a board from varied poses, the board centre roughly on the optical axis."""
    rng = np.random.default_rng(seed)
    centre = np.array([(cols - 1) / 2 * square_m, (rows - 1) / 2 * square_m, 0.0])
    views = []
    for i in range(count):
        rvec = np.array([rng.uniform(-0.6, 0.6), rng.uniform(-0.6, 0.6), rng.uniform(-0.4, 0.4)])
        rotation, _ = cv2.Rodrigues(rvec)
        tvec = np.array([rng.uniform(-0.06, 0.06), rng.uniform(-0.04, 0.04), rng.uniform(0.35, 0.6)])
        views.append((f"view{i}", render_board_view(camera, cols, rows, square_m, rvec, tvec - rotation @ centre)))
    return views


# --- camera_info files -----------------------------------------------------------------------------
def test_default_camera_is_the_papers():
    camera = load_camera_info(config.CONFIG_DIR / "camera" / "eih_camera.yaml")
    assert (camera.width, camera.height, camera.fx, camera.fy, camera.cx, camera.cy) == (640, 480, 517, 517, 320, 240)
    assert not np.any(camera.D)


def test_camera_info_round_trip(tmp_path):
    save_camera_info(DISTORTED, tmp_path / "c.yaml")
    assert load_camera_info(tmp_path / "c.yaml") == DISTORTED


# what camera_calibration writes for a mono camera: P = getOptimalNewCameraMatrix(K, D, alpha 0), not [K | 0]
CALIBRATOR_P = (480.0, 0.0, 318.5, 0.0, 0.0, 482.0, 241.5, 0.0, 0.0, 0.0, 1.0, 0.0)
WITH_P = PinholeCamera(640, 480, 517.0, 517.0, 320.0, 240.0, (-0.25, 0.08, 0.0005, -0.0003, 0.0), "eih",
                       (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0), CALIBRATOR_P)


def test_camera_info_keeps_r_and_p(tmp_path):
    save_camera_info(WITH_P, tmp_path / "c.yaml")
    back = load_camera_info(tmp_path / "c.yaml")
    assert back == WITH_P and back.P.ravel().tolist() == list(CALIBRATOR_P)
    rotated = PinholeCamera(640, 480, 517.0, 517.0, 320.0, 240.0, rectification=(0.0, -1.0, 0.0, 1.0, 0.0, 0.0,
                                                                                  0.0, 0.0, 1.0))
    save_camera_info(rotated, tmp_path / "r.yaml")
    assert load_camera_info(tmp_path / "r.yaml").R.tolist() == [[0, -1, 0], [1, 0, 0], [0, 0, 1]]
    # identity R and P = [K | 0] are the same camera whether written out or left empty
    plain = PinholeCamera(640, 480, 517.0, 517.0, 320.0, 240.0)
    assert PinholeCamera(640, 480, 517.0, 517.0, 320.0, 240.0, rectification=tuple(np.eye(3).ravel()),
                         projection=tuple(plain.P.ravel())) == plain
    with pytest.raises(ConfigError, match="R needs 9"):
        PinholeCamera(640, 480, 517.0, 517.0, 320.0, 240.0, rectification=(1.0, 0.0))


def test_rectified_camera_is_p():
    ideal = WITH_P.rectified()
    assert (ideal.fx, ideal.fy, ideal.cx, ideal.cy) == (480.0, 482.0, 318.5, 241.5)
    assert not np.any(ideal.D) and not ideal.projection and Rectifier(WITH_P).rectified_camera == ideal
    # at half resolution P scales like K
    half = WITH_P.scaled(320, 240)
    assert half.rectified().fx == 240.0 and half.rectified().cx == (318.5 + 0.5) / 2 - 0.5


def test_rectification_maps_to_p():
    """A point seen through the lens lands where P projects it after rectification (as image_proc's maps)."""
    rectifier = Rectifier(WITH_P)
    ideal_camera = rectifier.rectified_camera
    point = np.array([[0.08, -0.05, 0.5]])
    raw_px, _ = cv2.projectPoints(point, np.zeros(3), np.zeros(3), WITH_P.K, WITH_P.D)
    image = np.zeros((480, 640, 3), np.uint8)
    cv2.circle(image, tuple(int(round(v)) for v in raw_px.ravel()), 5, (255, 255, 255), -1)
    found = dot_centres(rectifier.rectify(image))
    assert len(found) == 1
    expected = ideal_camera.project(point)[0]
    assert np.linalg.norm(found[0] - expected) < 0.7  # the dot was drawn at the rounded raw pixel


def test_bad_camera_info_file(tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text("image_width: 640\n")
    with pytest.raises(ConfigError, match="camera_matrix"):
        load_camera_info(path)
    with pytest.raises(ConfigError, match="cannot read"):
        load_camera_info(tmp_path / "missing.yaml")


# --- rectification -------------------------------------------------------------------------------------
def dot_grid(camera):
    image = np.zeros((camera.height, camera.width, 3), np.uint8)
    centres = [(u, v) for u in range(80, 600, 80) for v in range(60, 460, 60)]
    for u, v in centres:
        cv2.circle(image, (u, v), 6, (255, 255, 255), -1, lineType=cv2.LINE_AA)
    return image, np.array(centres, float)


def dot_centres(image):
    gray = cv2.cvtColor(image, cv2.COLOR_RGB2GRAY)
    count, _, stats, centroids = cv2.connectedComponentsWithStats((gray > 60).astype(np.uint8))
    return centroids[1:][stats[1:, cv2.CC_STAT_AREA] > 20]


def test_rectification_removes_a_known_distortion():
    rectifier = Rectifier(DISTORTED)
    ideal, centres = dot_grid(DISTORTED)
    distorted = rectifier.distort(ideal)
    # the lens visibly moves the outer dots ...
    found = dot_centres(distorted)
    nearest = np.array([np.min(np.linalg.norm(found - c, axis=1)) for c in centres])
    assert nearest.max() > 5.0
    # ... and rectification puts every dot back within a fraction of a pixel
    found = dot_centres(rectifier.rectify(distorted))
    nearest = np.array([np.min(np.linalg.norm(found - c, axis=1)) for c in centres])
    assert nearest.max() < 0.3


def test_rectification_identity_and_size_check():
    rectifier = Rectifier(PAPER)
    image = np.full((480, 640, 3), 7, np.uint8)
    assert rectifier.rectify(image) is image and rectifier.identity
    with pytest.raises(InputError, match="320x240"):
        rectifier.rectify(np.zeros((240, 320, 3), np.uint8))
    assert Rectifier(DISTORTED).rectified_camera.distortion == (0.0,) * 5


# --- colour gains ---------------------------------------------------------------------------------------
def test_gains_make_a_grey_reference_grey():
    rng = np.random.default_rng(2)
    grey = np.full((480, 640, 3), 120.0)
    tinted = np.clip(grey * np.array([1.25, 1.0, 0.7]) + rng.normal(0, 2, grey.shape), 0, 255).astype(np.uint8)
    tinted[:50] = (250, 10, 10)  # not part of the ROI
    gains = estimate_gains(tinted, (100, 100, 300, 200))
    assert gains.gain_r < 1 < gains.gain_b
    means = gains.apply(tinted)[100:300, 100:400].reshape(-1, 3).mean(axis=0)
    assert np.ptp(means) < 1.0


def test_gains_apply_saturates_and_identity_is_free():
    image = np.array([[[200, 100, 10]]], np.uint8)
    assert ColourGains(2.0, 0.5, 1.0).apply(image).tolist() == [[[255, 50, 10]]]
    assert ColourGains().apply(image) is image
    with pytest.raises(InputError):
        ColourGains(2.0).apply(np.zeros((4, 4), np.uint8))


def test_gain_estimation_refuses_bad_references():
    with pytest.raises(InputError, match="leaves"):
        estimate_gains(np.full((10, 10, 3), 100, np.uint8), (5, 5, 10, 10))
    with pytest.raises(InputError, match="saturated"):
        estimate_gains(np.full((10, 10, 3), 255, np.uint8))
    with pytest.raises(InputError, match="black"):
        estimate_gains(np.zeros((10, 10, 3), np.uint8))
    with pytest.raises(InputError, match="x,y,w,h"):
        parse_roi("1,2,3")
    assert parse_roi("1,2,3,4") == (1, 2, 3, 4)


def test_gains_yaml_round_trip(tmp_path):
    save_gains(ColourGains(0.9, 1.0, 1.2), tmp_path / "g.yaml")
    assert load_gains(tmp_path / "g.yaml") == ColourGains(0.9, 1.0, 1.2)
    assert load_gains(config.CONFIG_DIR / "camera" / "gains.yaml") == ColourGains()
    (tmp_path / "bad.yaml").write_text("gain_r: 0\ngain_g: 1\ngain_b: 1\n")
    with pytest.raises(ConfigError, match="gain_r"):
        load_gains(tmp_path / "bad.yaml")


def test_calibrate_gains_cli(tmp_path, capsys):
    image = np.full((100, 100, 3), (90, 120, 150), np.uint8)
    cv2.imwrite(str(tmp_path / "grey.png"), cv2.cvtColor(image, cv2.COLOR_RGB2BGR))
    out = tmp_path / "gains.yaml"
    assert cli.main(["calibrate-gains", str(tmp_path / "grey.png"), "--roi", "10,10,50,50", "--output", str(out)]) == 0
    gains = load_gains(out)
    assert gains.gain_r * 90 == pytest.approx(120) and gains.gain_b * 150 == pytest.approx(120)
    assert cli.main(["calibrate-gains", str(tmp_path / "grey.png"), "--roi", "a,b"]) == 1
    assert "ROI" in capsys.readouterr().err


# --- chessboard calibration -------------------------------------------------------------------------------
def test_rendered_board_corners_are_where_the_camera_puts_them():
    rvec, tvec = np.array([0.2, -0.3, 0.1]), np.array([-0.1, -0.06, 0.5])
    image = render_board_view(PAPER, 9, 6, 0.025, rvec, tvec)
    corners = find_corners(image, 9, 6).reshape(-1, 2)
    projected, _ = cv2.projectPoints(board_points(9, 6, 0.025), rvec, tvec, PAPER.K, PAPER.D)
    projected = projected.reshape(-1, 2)
    # a 9x6 board looks the same turned by 180 degrees, so the detector may list the corners backwards
    error = min(np.abs(corners - projected).max(), np.abs(corners[::-1] - projected).max())
    assert error < 0.25


def test_calibration_recovers_known_intrinsics():
    truth = PinholeCamera(640, 480, 517.0, 517.0, 320.0, 240.0)
    result = calibrate(board_views(truth, 15), 9, 6, 0.025)
    camera = result.camera
    assert abs(camera.fx / truth.fx - 1) < 0.01 and abs(camera.fy / truth.fy - 1) < 0.01
    assert abs(camera.cx - truth.cx) < 5 and abs(camera.cy - truth.cy) < 5
    assert result.rms_px < 0.5 and len(result.used) == 15


def test_calibration_of_another_focal_length():
    truth = PinholeCamera(640, 480, 700.0, 700.0, 330.0, 235.0)
    camera = calibrate(board_views(truth, 15, seed=4), 9, 6, 0.025).camera
    assert abs(camera.fx / 700 - 1) < 0.01 and abs(camera.fy / 700 - 1) < 0.01


def test_calibration_needs_enough_views():
    views = board_views(PAPER, 2) + [("blank", np.full((480, 640), 128, np.uint8))]
    with pytest.raises(InputError, match="found in 2"):
        calibrate(views, 9, 6, 0.025)
    with pytest.raises(InputError, match="COLSxROWS"):
        parse_board("9by6")
    assert parse_board("9x6") == (9, 6)


def test_calibrate_camera_cli(tmp_path, capsys):
    names = []
    for name, image in board_views(PAPER, 10, seed=9):
        names.append(str(tmp_path / f"{name}.png"))
        cv2.imwrite(names[-1], image)
    out = tmp_path / "camera_info.yaml"
    assert cli.main(["calibrate-camera", *names, "--board", "9x6", "--square", "0.025", "--output", str(out)]) == 0
    camera = load_camera_info(out)
    assert abs(camera.fx / 517 - 1) < 0.01 and camera.name == "eih_camera"
    assert "RMS" in capsys.readouterr().out
    assert cli.main(["calibrate-camera", *names, "--board", "9x6", "--square", "-1"]) == 1
