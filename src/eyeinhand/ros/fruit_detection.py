"""fruit_detection_node: features of the fruit in an image, on request and as a stream (paper 2.1.3, 3.3.3).

Parameters (defaults and ranges in config/fruit_detection.yaml)
    ~detector (str): detector name (cielab_blob, hsv_range, hsi_range) or "package.module:factory".
    ~detectors (dict): parameters per detector name, merged key by key over the YAML defaults.
    ~publish_segmentation (bool): publish the ~segmentation overlay in streaming mode.

Subscribes
    image (sensor_msgs/Image, rgb8/bgr8/mono8): remap to the rectified camera stream.

Publishes
    ~features (eyeinhand/FruitFeatures): one per streamed image, header copied from the image;
    ``rejected`` lists the regions the shape priors refused (stems, peduncles, slivers) with the reason.
    ~segmentation (sensor_msgs/Image, rgb8): the image with the segmentation tinted and the chosen
    region outlined (paper Fig. 6/9); only computed while someone subscribes.

Services
    ~request_features (eyeinhand/RequestFeatures): image in, features out (the 2015 code's service).

A rejected image (unsupported encoding, truncated data, NaN) gives features with found = false and
``error`` naming the problem; the node logs one throttled line and keeps serving.
"""
from __future__ import annotations

import threading

import rospy
from sensor_msgs.msg import Image

from eyeinhand import config
from eyeinhand.config import Param
from eyeinhand.detection import registry
from eyeinhand.detection.blob import BlobFeatures
from eyeinhand.detection.overlay import draw_overlay
from eyeinhand.errors import InputError
from eyeinhand.msg import FruitFeatures
from eyeinhand.ros.conversions import array_to_image, image_to_rgb
from eyeinhand.srv import RequestFeatures, RequestFeaturesResponse

SPEC = (
    Param("detector", str, "detector name or 'package.module:factory'"),
    Param("detectors", dict, "parameters of each detector, by name"),
    Param("publish_segmentation", bool, "publish ~segmentation overlays in streaming mode"),
)


def read_detection_config() -> dict:
    """config/fruit_detection.yaml with the node's private parameters merged over it."""
    data = config.defaults(registry.CONFIG_NAME)
    override = {p.name: rospy.get_param("~" + p.name) for p in SPEC if rospy.has_param("~" + p.name)}
    data = registry.merge_params(data, override)
    return config.check(SPEC, data, where=rospy.get_name())


def features_to_msg(features: BlobFeatures, header) -> FruitFeatures:
    """Core features -> eyeinhand/FruitFeatures with the image's header."""
    x, y, w, h = features.bbox
    return FruitFeatures(header=header, found=features.found, cog_x=features.cog_x, cog_y=features.cog_y,
                         size_px=features.size_px, bbox_x=x, bbox_y=y, bbox_width=w, bbox_height=h,
                         image_width=features.image_width, image_height=features.image_height,
                         num_regions=features.num_regions, time_ms=features.time_ms, detector=features.detector,
                         rejected="; ".join(features.rejected))


class FruitDetectionNode:
    """The ROS face of :mod:`eyeinhand.detection` (see the module docstring for its interface)."""

    def __init__(self):
        params = read_detection_config()
        self.detector = registry.from_config(params)
        self.detector_name = getattr(self.detector, "name", params["detector"])
        self.publish_segmentation = params["publish_segmentation"]
        prepare = getattr(self.detector, "prepare", None)
        if callable(prepare):
            prepare()  # build the colour table now, not on the first image
        self._cond = threading.Condition()
        self._latest: Image | None = None
        self._stopped = False
        self.features_pub = rospy.Publisher("~features", FruitFeatures, queue_size=5)
        self.segmentation_pub = rospy.Publisher("~segmentation", Image, queue_size=2)
        self.service = rospy.Service("~request_features", RequestFeatures, self._on_request)
        self._worker = threading.Thread(target=self._stream_loop, name="fruit_detection_stream", daemon=True)
        self._worker.start()
        self.subscriber = rospy.Subscriber("image", Image, self._on_image, queue_size=1, buff_size=1 << 24)
        rospy.loginfo("%s: detector %s ready", rospy.get_name(), self.detector_name)

    # --- core call, shared by both modes -----------------------------------------------------------
    def analyse(self, msg: Image, want_masks: bool = False) -> tuple[FruitFeatures, BlobFeatures | None, object]:
        """Image message -> (FruitFeatures message, core features or None, RGB array or None)."""
        try:
            rgb = image_to_rgb(msg)
            features = self.detector.detect(rgb, want_masks=want_masks)
        except InputError as err:
            rospy.logwarn_throttle(5.0, f"{rospy.get_name()}: image rejected: {err}")
            result = FruitFeatures(header=msg.header, found=False, image_width=msg.width, image_height=msg.height,
                                   detector=self.detector_name, error=str(err))
            return result, None, None
        return features_to_msg(features, msg.header), features, rgb

    # --- service mode ----------------------------------------------------------------------------------
    def _on_request(self, request) -> RequestFeaturesResponse:
        features, _, _ = self.analyse(request.image)
        return RequestFeaturesResponse(features=features)

    # --- streaming mode: the callback only stores the latest image; a worker thread analyses it ----------
    def _on_image(self, msg: Image) -> None:
        with self._cond:
            self._latest = msg
            self._cond.notify()

    def _stream_loop(self) -> None:
        while True:
            with self._cond:
                self._cond.wait_for(lambda: self._latest is not None or self._stopped, timeout=1.0)
                if self._stopped or rospy.is_shutdown():
                    return
                msg, self._latest = self._latest, None
            if msg is None:
                continue
            want_overlay = self.publish_segmentation and self.segmentation_pub.get_num_connections() > 0
            result, features, rgb = self.analyse(msg, want_masks=want_overlay)
            self.features_pub.publish(result)
            if want_overlay and features is not None:
                overlay = draw_overlay(rgb, features)
                self.segmentation_pub.publish(array_to_image(overlay, "rgb8", msg.header))

    def shutdown(self) -> None:
        with self._cond:
            self._stopped = True
            self._cond.notify_all()
