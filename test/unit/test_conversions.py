"""eyeinhand.ros.conversions: images, camera_info, poses and tf transforms, with validation (no master needed)."""
import cv2
import numpy as np
import pytest
import rospy
import tf2_ros
from geometry_msgs.msg import Pose, Quaternion, Transform, Vector3
from sensor_msgs.msg import CameraInfo, CompressedImage, Image
from std_msgs.msg import Header

from eyeinhand.camera.model import PinholeCamera
from eyeinhand.errors import InputError
from eyeinhand.geometry import pose_from_matrix, pose_matrix
from eyeinhand.ros import conversions as conv

RNG = np.random.default_rng(0)


@pytest.mark.parametrize("encoding, shape, dtype", [
    ("rgb8", (5, 7, 3), np.uint8), ("bgr8", (5, 7, 3), np.uint8), ("rgba8", (5, 7, 4), np.uint8),
    ("bgra8", (5, 7, 4), np.uint8), ("mono8", (5, 7), np.uint8), ("32FC1", (5, 7), np.float32),
])
def test_image_round_trip(encoding, shape, dtype):
    array = (RNG.random(shape) * 255).astype(dtype)
    header = Header(frame_id="eih_camera_optical")
    msg = conv.array_to_image(array, encoding, header)
    assert (msg.width, msg.height, msg.encoding, msg.header.frame_id) == (7, 5, encoding, "eih_camera_optical")
    back = conv.image_to_array(msg)
    assert back.dtype == dtype and np.array_equal(back, array)


def test_row_padding_is_removed():
    array = RNG.integers(0, 255, (3, 4, 3), dtype=np.uint8)
    padded = np.zeros((3, 16), np.uint8)
    padded[:, :12] = array.reshape(3, 12)
    msg = Image(height=3, width=4, encoding="rgb8", step=16, data=padded.tobytes())
    assert np.array_equal(conv.image_to_array(msg), array)


def test_big_endian_float_image():
    array = np.arange(6, dtype=np.float32).reshape(2, 3)
    msg = Image(height=2, width=3, encoding="32FC1", is_bigendian=1, step=12, data=array.astype(">f4").tobytes())
    assert np.array_equal(conv.image_to_array(msg), array)


@pytest.mark.parametrize("msg, words", [
    (Image(height=2, width=2, encoding="16UC1", step=4, data=bytes(8)), "16UC1"),
    (Image(height=2, width=2, encoding="bayer_rggb8", step=2, data=bytes(4)), "bayer_rggb8"),
    (Image(height=0, width=2, encoding="rgb8", step=6, data=b""), "empty"),
    (Image(height=2, width=2, encoding="rgb8", step=6, data=bytes(7)), "truncated"),
    (Image(height=2, width=2, encoding="rgb8", step=4, data=bytes(8)), "truncated"),
    (Image(height=1, width=2, encoding="32FC1", step=8, data=np.array([1.0, np.nan], np.float32).tobytes()), "NaN"),
    (Image(height=1, width=1, encoding="32FC1", step=4, data=np.array([np.inf], np.float32).tobytes()), "inf"),
])
def test_bad_images_name_the_problem(msg, words):
    with pytest.raises(InputError, match=words):
        conv.image_to_array(msg)


def test_array_to_image_checks_the_shape():
    with pytest.raises(InputError, match="does not fit"):
        conv.array_to_image(np.zeros((2, 2)), "rgb8")
    with pytest.raises(InputError, match="unsupported"):
        conv.array_to_image(np.zeros((2, 2)), "16UC1")


@pytest.mark.parametrize("encoding, convert", [
    ("rgb8", lambda rgb: rgb), ("bgr8", lambda rgb: rgb[:, :, ::-1]),
    ("rgba8", lambda rgb: np.dstack([rgb, np.full(rgb.shape[:2], 255, np.uint8)])),
    ("bgra8", lambda rgb: np.dstack([rgb[:, :, ::-1], np.full(rgb.shape[:2], 255, np.uint8)])),
])
def test_image_to_rgb_from_colour_encodings(encoding, convert):
    rgb = RNG.integers(0, 255, (4, 6, 3), dtype=np.uint8)
    msg = conv.array_to_image(np.ascontiguousarray(convert(rgb)), encoding)
    assert np.array_equal(conv.image_to_rgb(msg), rgb)


def test_image_to_rgb_from_mono_and_refusals():
    mono = RNG.integers(0, 255, (4, 6), dtype=np.uint8)
    rgb = conv.image_to_rgb(conv.array_to_image(mono, "mono8"))
    assert rgb.shape == (4, 6, 3) and np.array_equal(rgb[:, :, 1], mono)
    with pytest.raises(InputError, match="32FC1"):
        conv.image_to_rgb(conv.array_to_image(np.zeros((2, 2), np.float32), "32FC1"))


def test_compressed_image():
    rgb = np.zeros((8, 8, 3), np.uint8)
    rgb[:, :, 0] = 200
    ok, png = cv2.imencode(".png", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    assert ok
    assert np.array_equal(conv.image_to_rgb(CompressedImage(format="png", data=png.tobytes())), rgb)
    with pytest.raises(InputError, match="cannot be decoded"):
        conv.image_to_rgb(CompressedImage(format="jpeg", data=b"\xff\xd8junk"))


def test_camera_info_round_trip():
    camera = PinholeCamera(640, 480, 517.0, 518.0, 321.0, 239.0, (-0.2, 0.05, 0.001, 0.0, 0.0), "eih_camera")
    msg = conv.model_to_camera_info(camera, Header(frame_id="eih_camera_optical"))
    assert msg.P[0] == 517.0 and msg.P[3] == 0.0 and list(msg.R) == list(np.eye(3).ravel())
    back = conv.camera_info_to_model(msg)
    assert (back.fx, back.fy, back.cx, back.cy, back.distortion) == (517.0, 518.0, 321.0, 239.0, camera.distortion)
    assert back.name == "eih_camera_optical"  # the model is named after the message's frame


def test_camera_info_r_and_p_published_unchanged():
    p = [480.0, 0.0, 318.5, 0.0, 0.0, 482.0, 241.5, 0.0, 0.0, 0.0, 1.0, 0.0]
    r = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
    msg = CameraInfo(width=640, height=480, K=[517, 0, 320, 0, 517, 240, 0, 0, 1], D=[-0.2, 0.05, 0, 0, 0], R=r, P=p,
                     distortion_model="plumb_bob")
    camera = conv.camera_info_to_model(msg)
    again = conv.model_to_camera_info(camera)
    assert list(again.P) == p and list(again.R) == r and list(again.K) == list(msg.K)
    assert camera.rectified().fx == 480.0 and camera.rectified().cy == 241.5
    # a driver that fills only K (R and P all zero): P = [K | 0]
    bare = conv.camera_info_to_model(CameraInfo(width=640, height=480, K=[517, 0, 320, 0, 517, 240, 0, 0, 1]))
    assert bare.rectified().fx == 517.0 and list(conv.model_to_camera_info(bare).P)[:3] == [517.0, 0.0, 320.0]
    eight = PinholeCamera(640, 480, 517.0, 517.0, 320.0, 240.0, (0.1,) * 8)
    assert conv.model_to_camera_info(eight).distortion_model == "rational_polynomial"


def test_uncalibrated_or_invalid_camera_info():
    with pytest.raises(InputError, match="uncalibrated"):
        conv.camera_info_to_model(CameraInfo(width=640, height=480))
    bad = CameraInfo(width=0, height=480, K=[517, 0, 320, 0, 517, 240, 0, 0, 1])
    with pytest.raises(InputError, match="invalid camera_info"):
        conv.camera_info_to_model(bad)


def test_pose_round_trip():
    position, quaternion = np.array([0.7, -0.9, 0.45]), np.array([0.0, 0.71, 0.0, 0.71])
    pose = conv.arrays_to_pose(position, quaternion)
    assert isinstance(pose, Pose)
    p, q = conv.pose_to_arrays(pose)
    assert np.array_equal(p, position) and np.array_equal(q, quaternion)
    stamped = conv.arrays_to_pose_stamped(position, quaternion, "base", None)
    assert stamped.header.frame_id == "base" and stamped.pose.position.z == 0.45


def test_pose_to_matrix_checks_and_names_the_pose():
    quaternion = np.array([0.0, np.sqrt(0.5), 0.0, np.sqrt(0.5)])
    pose = conv.arrays_to_pose([0.7, -0.9, 0.45], quaternion)
    np.testing.assert_allclose(conv.pose_to_matrix(pose), pose_matrix([0.7, -0.9, 0.45], quaternion), atol=1e-15)
    with pytest.raises(InputError, match="goal orientation is not normalised"):
        conv.pose_to_matrix(conv.arrays_to_pose([0, 0, 0], [0.0, 0.9, 0.0, 0.9]), "goal")
    with pytest.raises(InputError, match="goal position must be 3 finite numbers"):
        conv.pose_to_matrix(conv.arrays_to_pose([0, np.nan, 0], [0, 0, 0, 1]), "goal")
    transform = pose_matrix([0.1, 0.2, 0.3], [0.0, 0.0, -np.sqrt(0.5), -np.sqrt(0.5)])  # w < 0 on the way in
    stamped = conv.matrix_to_pose_stamped(transform, "base", rospy.Time(3))
    assert stamped.header.frame_id == "base" and stamped.header.stamp == rospy.Time(3)
    assert stamped.pose.orientation.w > 0  # the same rotation with w >= 0
    np.testing.assert_allclose(conv.pose_to_matrix(stamped.pose), transform, atol=1e-15)


def test_transform_to_matrix_from_transform_and_transform_stamped():
    position = np.array([0.05, -0.01, 0.12])
    quaternion = np.array([-0.5, 0.5, -0.5, 0.5])  # optical frame: z forward along the parent's x
    stamped = conv.arrays_to_transform_stamped(position, quaternion, "right_gripper", "eih_camera_optical",
                                               rospy.Time(2))
    assert (stamped.header.frame_id, stamped.child_frame_id, stamped.header.stamp) == \
        ("right_gripper", "eih_camera_optical", rospy.Time(2))
    matrix = conv.transform_to_matrix(stamped)
    np.testing.assert_allclose(matrix[:3, 3], position)
    np.testing.assert_allclose(matrix[:3, 2], [1.0, 0.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(matrix[:3, 0], [0.0, -1.0, 0.0], atol=1e-15)
    bare = Transform(translation=Vector3(*position), rotation=Quaternion(*quaternion))
    np.testing.assert_array_equal(conv.transform_to_matrix(bare), matrix)
    p, q = conv.transform_to_arrays(bare)
    assert np.array_equal(p, position) and np.array_equal(q, quaternion)
    p, q = pose_from_matrix(matrix)
    np.testing.assert_allclose(np.concatenate([p, q]), np.concatenate([position, quaternion]), atol=1e-12)
    with pytest.raises(InputError, match="quaternion"):
        conv.transform_to_matrix(Transform(translation=Vector3(0, 0, 0), rotation=Quaternion(0, 0, 0, 0)))
    with pytest.raises(InputError, match="transform translation must be 3 finite numbers"):
        conv.transform_to_matrix(Transform(translation=Vector3(0, np.inf, 0), rotation=Quaternion(0, 0, 0, 1)))


def test_lookup_matrix_and_tf_errors_cover_every_failed_lookup():
    buffer = tf2_ros.Buffer(debug=False)  # no frame-graph service: no master needed
    with pytest.raises(conv.TF_ERRORS):
        buffer.lookup_transform("base", "eih_camera_optical", rospy.Time(0))  # no such frames
    stamped = conv.arrays_to_transform_stamped([0, 0, 1], [0, 0, 0, 1], "base", "camera", rospy.Time(10))
    buffer.set_transform(stamped, "test")
    with pytest.raises(conv.TF_ERRORS):
        buffer.lookup_transform("base", "camera", rospy.Time(50))  # extrapolation into the future
    np.testing.assert_allclose(conv.lookup_matrix(buffer, "base", "camera", rospy.Time(10), 0.0),
                               pose_matrix([0, 0, 1], [0, 0, 0, 1]))
    with pytest.raises(InputError, match="no transform from camera to base: .*extrapolation"):
        conv.lookup_matrix(buffer, "base", "camera", rospy.Time(50), 0.0)
    with pytest.raises(InputError, match="no transform from eih_camera_optical to base"):
        conv.lookup_matrix(buffer, "base", "eih_camera_optical", rospy.Time(0), 0.0)
    for error in (tf2_ros.LookupException, tf2_ros.ConnectivityException, tf2_ros.ExtrapolationException,
                  tf2_ros.TimeoutException):
        assert issubclass(error, conv.TF_ERRORS)
