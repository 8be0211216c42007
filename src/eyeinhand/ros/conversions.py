"""The one place where ROS messages become numpy/core objects and back, and the tf errors a lookup raises.

Every converter validates what it receives and raises :class:`~eyeinhand.errors.InputError` with a
one-line reason, so a node can log it and keep serving.
"""
from __future__ import annotations

import cv2
import numpy as np
import rospy
import tf2_ros
from geometry_msgs.msg import Point, Pose, PoseStamped, Quaternion, TransformStamped, Vector3
from sensor_msgs.msg import CameraInfo, Image

from eyeinhand.camera.model import PinholeCamera
from eyeinhand.errors import InputError
from eyeinhand.geometry import check_position, check_quaternion, pose_from_matrix, pose_matrix

# what tf2_ros.Buffer.lookup_transform raises when it has no answer: catch these around every lookup
TF_ERRORS = (tf2_ros.LookupException, tf2_ros.ConnectivityException, tf2_ros.ExtrapolationException,
             tf2_ros.TimeoutException)

# encoding -> (dtype, channels)
_ENCODINGS = {
    "rgb8": (np.uint8, 3),
    "bgr8": (np.uint8, 3),
    "rgba8": (np.uint8, 4),
    "bgra8": (np.uint8, 4),
    "mono8": (np.uint8, 1),
    "32FC1": (np.float32, 1),
}


def image_to_array(msg: Image, allowed: tuple[str, ...] = tuple(_ENCODINGS)) -> np.ndarray:
    """sensor_msgs/Image -> (H, W[, C]) array in the message's own channel order (a copy)."""
    if msg.encoding not in allowed:
        raise InputError(f"unsupported image encoding {msg.encoding!r}; expected one of {', '.join(allowed)}")
    dtype, channels = _ENCODINGS[msg.encoding]
    if msg.width == 0 or msg.height == 0:
        raise InputError(f"empty image ({msg.width}x{msg.height})")
    row_bytes = msg.width * channels * np.dtype(dtype).itemsize
    if msg.step < row_bytes or len(msg.data) != msg.step * msg.height:
        raise InputError(f"truncated or inconsistent image: {len(msg.data)} bytes for {msg.width}x{msg.height} "
                         f"{msg.encoding} with step {msg.step}")
    big_endian = bool(msg.is_bigendian) and np.dtype(dtype).itemsize > 1
    buf = np.frombuffer(msg.data, dtype=np.uint8).reshape(msg.height, msg.step)[:, :row_bytes]
    array = buf.copy().view(np.dtype(dtype).newbyteorder(">" if big_endian else "<"))
    array = array.reshape(msg.height, msg.width, channels).astype(dtype, copy=False)
    if np.issubdtype(dtype, np.floating) and not np.isfinite(array).all():
        raise InputError("image contains NaN or inf values")
    return array[:, :, 0] if channels == 1 else array


def image_to_rgb(msg) -> np.ndarray:
    """sensor_msgs/Image (rgb8, bgr8, rgba8, bgra8, mono8) or CompressedImage -> (H, W, 3) uint8 RGB.

    Duck-typed, so messages deserialised by rosbags work too. Float and Bayer images are refused
    with an InputError naming the encoding.
    """
    if hasattr(msg, "format") and not hasattr(msg, "encoding"):  # sensor_msgs/CompressedImage
        data = np.frombuffer(bytes(msg.data), np.uint8)
        bgr = cv2.imdecode(data, cv2.IMREAD_COLOR) if data.size else None
        if bgr is None:
            raise InputError(f"compressed image ({msg.format or 'unknown format'}) cannot be decoded")
        return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)
    colour = ("rgb8", "bgr8", "rgba8", "bgra8", "mono8")
    array = image_to_array(msg, allowed=colour)
    code = {"bgr8": cv2.COLOR_BGR2RGB, "rgba8": cv2.COLOR_RGBA2RGB, "bgra8": cv2.COLOR_BGRA2RGB,
            "mono8": cv2.COLOR_GRAY2RGB}.get(msg.encoding)
    return np.ascontiguousarray(array) if code is None else cv2.cvtColor(array, code)


def array_to_image(array: np.ndarray, encoding: str, header=None) -> Image:
    """(H, W[, C]) array -> sensor_msgs/Image with the given encoding and header."""
    if encoding not in _ENCODINGS:
        raise InputError(f"unsupported image encoding {encoding!r}")
    dtype, channels = _ENCODINGS[encoding]
    array = np.ascontiguousarray(array, dtype=dtype)
    shape_ok = array.ndim == 2 if channels == 1 else (array.ndim == 3 and array.shape[2] == channels)
    if not shape_ok:
        raise InputError(f"array of shape {array.shape} does not fit encoding {encoding}")
    msg = Image(height=array.shape[0], width=array.shape[1], encoding=encoding, is_bigendian=0,
                step=array.shape[1] * channels * array.itemsize, data=array.tobytes())
    if header is not None:
        msg.header = header
    return msg


def camera_info_to_model(msg: CameraInfo) -> PinholeCamera:
    """sensor_msgs/CameraInfo -> PinholeCamera (K, D, R, P as sent); InputError if uncalibrated (K[0] == 0).

    A P of zeros (a driver that fills only K) counts as P = [K | 0]. Nodes that work on the rectified
    image take ``.rectified()`` of the result."""
    if len(msg.K) != 9 or msg.K[0] == 0.0:
        raise InputError("camera_info is uncalibrated (K[0] == 0)")
    try:
        return PinholeCamera(msg.width, msg.height, msg.K[0], msg.K[4], msg.K[2], msg.K[5],
                             tuple(msg.D) if len(msg.D) else (0.0,) * 5, msg.header.frame_id or "camera",
                             tuple(msg.R) if any(msg.R) else (), tuple(msg.P) if any(msg.P) else ())
    except Exception as err:  # ConfigError from the model's checks
        raise InputError(f"invalid camera_info: {err}") from None


def model_to_camera_info(camera: PinholeCamera, header=None) -> CameraInfo:
    """PinholeCamera -> sensor_msgs/CameraInfo (K, D, R and P as the model holds them)."""
    msg = CameraInfo(width=camera.width, height=camera.height, distortion_model=camera.distortion_model,
                     D=list(camera.distortion), K=list(camera.K.ravel()), R=list(camera.R.ravel()),
                     P=list(camera.P.ravel()))
    if header is not None:
        msg.header = header
    return msg


def pose_to_arrays(pose: Pose) -> tuple[np.ndarray, np.ndarray]:
    """geometry_msgs/Pose -> (position (3,), quaternion xyzw (4,))."""
    p, q = pose.position, pose.orientation
    return np.array([p.x, p.y, p.z]), np.array([q.x, q.y, q.z, q.w])


def arrays_to_pose(position, quaternion) -> Pose:
    """(position (3,), quaternion xyzw (4,)) -> geometry_msgs/Pose."""
    p = [float(v) for v in position]
    q = [float(v) for v in quaternion]
    return Pose(position=Point(*p), orientation=Quaternion(*q))


def arrays_to_pose_stamped(position, quaternion, frame_id: str, stamp) -> PoseStamped:
    msg = PoseStamped(pose=arrays_to_pose(position, quaternion))
    msg.header.frame_id = frame_id
    msg.header.stamp = stamp
    return msg


def pose_to_matrix(pose: Pose, what: str = "pose") -> np.ndarray:
    """geometry_msgs/Pose -> 4x4; InputError naming ``what`` unless the position is finite and the orientation unit."""
    p, q = pose_to_arrays(pose)
    return pose_matrix(check_position(p, f"{what} position"), check_quaternion(q, f"{what} orientation"))


def matrix_to_pose_stamped(transform: np.ndarray, frame_id: str, stamp) -> PoseStamped:
    """4x4 pose in ``frame_id`` -> geometry_msgs/PoseStamped (quaternion with w >= 0)."""
    return arrays_to_pose_stamped(*pose_from_matrix(transform), frame_id, stamp)


def transform_to_arrays(msg) -> tuple[np.ndarray, np.ndarray]:
    """geometry_msgs/TransformStamped or Transform -> (translation (3,), quaternion xyzw (4,))."""
    transform = getattr(msg, "transform", msg)
    t, q = transform.translation, transform.rotation
    return np.array([t.x, t.y, t.z]), np.array([q.x, q.y, q.z, q.w])


def transform_to_matrix(msg) -> np.ndarray:
    """geometry_msgs/TransformStamped or Transform -> 4x4; InputError unless finite with a non-zero quaternion.

    A TransformStamped from ``lookup_transform(target, source, ...)`` maps points of ``source`` into ``target``.
    """
    translation, quaternion = transform_to_arrays(msg)
    return pose_matrix(check_position(translation, "transform translation"), quaternion)


def lookup_matrix(buffer: tf2_ros.Buffer, target: str, source: str, stamp, timeout_s: float) -> np.ndarray:
    """The 4x4 pose of frame ``source`` in frame ``target`` at ``stamp`` from tf (waiting up to ``timeout_s``).

    Raises InputError with a one-line reason when tf has no answer or an unusable one.
    """
    try:
        return transform_to_matrix(buffer.lookup_transform(target, source, stamp, rospy.Duration(timeout_s)))
    except (*TF_ERRORS, InputError) as err:
        raise InputError(f"no transform from {source} to {target}: {err}") from None


def arrays_to_transform_stamped(position, quaternion, frame_id: str, child_frame_id: str, stamp) -> TransformStamped:
    """(translation (3,), quaternion xyzw (4,)) of ``child_frame_id`` in ``frame_id`` -> TransformStamped."""
    msg = TransformStamped(child_frame_id=child_frame_id)
    msg.header.frame_id = frame_id
    msg.header.stamp = stamp
    msg.transform.translation = Vector3(*(float(v) for v in position))
    msg.transform.rotation = Quaternion(*(float(v) for v in quaternion))
    return msg


def ik_first_solution(response):
    """The joints (sensor_msgs/JointState) of the first pose of a baxter_core_msgs/SolvePositionIK
    response, or None when Baxter's IK found none (result_type RESULT_INVALID = 0, or no positions)."""
    result = response.result_type[0] if len(response.result_type) else 0
    if isinstance(result, (bytes, str)):  # uint8[] arrives as bytes
        result = ord(result)
    if not response.joints or result == 0 or not response.joints[0].position:
        return None
    return response.joints[0]
