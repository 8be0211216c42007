"""fruit_detection_node: features of the fruit in an image, on request and as a stream (paper 2.1.3, 3.3.3).

Parameters (defaults and ranges in config/fruit_detection.yaml)
    ~detector (str): detector name (cielab_blob, hsv_range, hsi_range) or "package.module:factory".
    ~detectors (dict): parameters per detector name, merged key by key over the YAML defaults.
    ~publish_segmentation (bool): publish the ~segmentation overlay in streaming mode.
    ~ripeness_classes (list): the colour classes of ~detections (eyeinhand.detection.regions).
    ~stems (dict): the stem segmentation of ~detections (eyeinhand.detection.stems).
    ~detections_max_rate_hz (Hz): ~detections are computed at most this often.

Subscribes
    image (sensor_msgs/Image, rgb8/bgr8/mono8): remap to the rectified camera stream.

Publishes
    ~features (eyeinhand/FruitFeatures): one per streamed image, header copied from the image;
    ``rejected`` lists the regions the shape priors refused (stems, peduncles, slivers, flat leaf blades)
    with the reason.
    ~segmentation (sensor_msgs/Image, rgb8): the image with the segmentation tinted and the chosen
    region outlined (paper Fig. 6/9); only computed while someone subscribes.
    ~detections (eyeinhand/FruitDetections): every fruit region of a streamed image with its ripeness
    class, and its stems and peduncles as segments, header copied from the image (the world model's
    input); computed on a thread of its own, after ~features, on the latest image, only while someone
    subscribes. depth is empty (unknown).

Services
    ~request_features (eyeinhand/RequestFeatures): image in, features out (the 2015 code's service).

A rejected image (unsupported encoding, truncated data, NaN) gives features with found = false and
``error`` naming the problem and no ~detections (an empty one would tell the world model that
nothing was there); the node logs one throttled line and keeps serving.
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
from eyeinhand.detection.regions import Detections, RegionDetector
from eyeinhand.detection.stems import StemDetector, Stems
from eyeinhand.errors import InputError
from eyeinhand.msg import FruitDetections, FruitFeatures
from eyeinhand.ros.conversions import array_to_image, image_to_rgb
from eyeinhand.srv import RequestFeatures, RequestFeaturesResponse

SPEC = (
    Param("detector", str, "detector name or 'package.module:factory'"),
    Param("detectors", dict, "parameters of each detector, by name"),
    Param("publish_segmentation", bool, "publish ~segmentation overlays in streaming mode"),
    Param("ripeness_classes", list, "colour classes of ~detections (eyeinhand.detection.regions)"),
    Param("stems", dict, "stem and peduncle segmentation of ~detections (eyeinhand.detection.stems)"),
    Param("detections_max_rate_hz", float, "~detections are computed at most this often, Hz", 0.1, 100.0),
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


def detections_to_msg(detections: Detections, stems: Stems, header, detector: str) -> FruitDetections:
    """Core regions and stems -> eyeinhand/FruitDetections with the image's header (depth empty: unknown)."""
    regions, segments = detections.regions, stems.segments
    return FruitDetections(header=header, image_width=detections.image_width, image_height=detections.image_height,
                           centre_x=[r.centre_px[0] for r in regions], centre_y=[r.centre_px[1] for r in regions],
                           area_px=[float(r.area_px) for r in regions], bbox_x=[float(r.bbox[0]) for r in regions],
                           bbox_y=[float(r.bbox[1]) for r in regions], bbox_width=[float(r.bbox[2]) for r in regions],
                           bbox_height=[float(r.bbox[3]) for r in regions], ripeness=[r.ripeness for r in regions],
                           mean_red=[r.mean_rgb[0] for r in regions], mean_green=[r.mean_rgb[1] for r in regions],
                           mean_blue=[r.mean_rgb[2] for r in regions], depth=[],
                           stem_start_x=[g.start_px[0] for g in segments],
                           stem_start_y=[g.start_px[1] for g in segments],
                           stem_end_x=[g.end_px[0] for g in segments], stem_end_y=[g.end_px[1] for g in segments],
                           stem_width_px=[g.width_px for g in segments], detector=detector)


class _Latest:
    """A slot holding the newest image for a worker thread (older ones are dropped)."""

    def __init__(self):
        self._cond = threading.Condition()
        self._msg: Image | None = None
        self._stopped = False

    def put(self, msg: Image) -> None:
        with self._cond:
            self._msg = msg
            self._cond.notify()

    def take(self) -> Image | None:
        """The newest image (None after a second without one); raises StopIteration once stopped."""
        with self._cond:
            self._cond.wait_for(lambda: self._msg is not None or self._stopped, timeout=1.0)
            if self._stopped or rospy.is_shutdown():
                raise StopIteration
            msg, self._msg = self._msg, None
            return msg

    def stop(self) -> None:
        with self._cond:
            self._stopped = True
            self._cond.notify_all()


class FruitDetectionNode:
    """The ROS face of :mod:`eyeinhand.detection` (see the module docstring for its interface)."""

    def __init__(self):
        params = read_detection_config()
        self.detector = registry.from_config(params)
        self.detector_name = getattr(self.detector, "name", params["detector"])
        self.regions = RegionDetector(params["ripeness_classes"])
        self.stems = StemDetector(params["stems"])
        self.publish_segmentation = params["publish_segmentation"]
        self.detections_period_s = 1.0 / params["detections_max_rate_hz"]
        prepare = getattr(self.detector, "prepare", None)
        if callable(prepare):
            prepare()  # build the colour table now, not on the first image
        self._features_slot, self._detections_slot = _Latest(), _Latest()
        self.features_pub = rospy.Publisher("~features", FruitFeatures, queue_size=5)
        self.segmentation_pub = rospy.Publisher("~segmentation", Image, queue_size=2)
        self.detections_pub = rospy.Publisher("~detections", FruitDetections, queue_size=5)
        self.service = rospy.Service("~request_features", RequestFeatures, self._on_request)
        self._workers = [threading.Thread(target=self._stream_loop, name="fruit_detection_stream", daemon=True),
                         threading.Thread(target=self._detections_loop, name="fruit_detection_regions", daemon=True)]
        for worker in self._workers:
            worker.start()
        self.subscriber = rospy.Subscriber("image", Image, self._on_image, queue_size=1, buff_size=1 << 24)
        rospy.loginfo("%s: detector %s ready; ripeness classes %s", rospy.get_name(), self.detector_name,
                      self.regions.description)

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

    # --- streaming mode: the callback only stores the latest image; worker threads analyse it ----------
    def _on_image(self, msg: Image) -> None:
        self._features_slot.put(msg)

    def _stream_loop(self) -> None:
        while True:
            try:
                msg = self._features_slot.take()
            except StopIteration:
                return
            if msg is None:
                continue
            want_overlay = self.publish_segmentation and self.segmentation_pub.get_num_connections() > 0
            result, features, rgb = self.analyse(msg, want_masks=want_overlay)
            self.features_pub.publish(result)
            if want_overlay and features is not None:
                overlay = draw_overlay(rgb, features)
                self.segmentation_pub.publish(array_to_image(overlay, "rgb8", msg.header))
            if features is not None and self.detections_pub.get_num_connections() > 0:
                self._detections_slot.put(msg)   # after ~features: the servo's stream goes first

    def _detections_loop(self) -> None:
        # the colour tables of the classes are built here, not before ~features starts streaming
        self.regions.prepare()
        self.stems.prepare()
        last = None
        while True:
            try:
                msg = self._detections_slot.take()
            except StopIteration:
                return
            if msg is None:
                continue
            stamp = msg.header.stamp.to_sec()
            if last is not None and 0.0 <= stamp - last < self.detections_period_s:
                continue
            try:
                rgb, cache = image_to_rgb(msg), {}
                detections, stems = self.regions.detect(rgb, cache), self.stems.detect(rgb, cache=cache)
            except InputError as err:
                rospy.logwarn_throttle(5.0, f"{rospy.get_name()}: image rejected for detections: {err}")
                continue
            last = stamp
            self.detections_pub.publish(detections_to_msg(detections, stems, msg.header, self.regions.description))

    def shutdown(self) -> None:
        self._features_slot.stop()
        self._detections_slot.stop()
