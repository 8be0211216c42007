"""Image sources: folder, bag (written here with rosbags), OpenCV device with a scripted capture, back-off."""
import cv2
import numpy as np
import pytest

from eyeinhand.camera import sources
from eyeinhand.errors import InputError
from eyeinhand.ros.conversions import image_to_rgb


def write_png(path, value):
    image = np.zeros((48, 64, 3), np.uint8)
    image[:] = value
    assert cv2.imwrite(str(path), cv2.cvtColor(image, cv2.COLOR_RGB2BGR))


# --- folder -----------------------------------------------------------------------------------------
def test_folder_in_name_order_then_loop(tmp_path):
    for name, value in [("b.png", (0, 0, 200)), ("a.png", (200, 0, 0)), ("c.jpg", (0, 200, 0))]:
        write_png(tmp_path / name, value)
    (tmp_path / "notes.txt").write_text("not an image")
    source = sources.FolderSource(tmp_path, "*", loop=True)
    source.open()
    labels = [source.read().label for _ in range(4)]
    assert labels == ["a.png", "b.png", "c.jpg", "a.png"]


def test_folder_frames_are_rgb(tmp_path):
    write_png(tmp_path / "a.png", (200, 10, 30))
    source = sources.FolderSource(tmp_path)
    source.open()
    assert source.read().rgb[0, 0].tolist() == [200, 10, 30]


def test_folder_bad_file_is_skipped_and_end_of_stream(tmp_path):
    write_png(tmp_path / "a.png", 10)
    (tmp_path / "b.png").write_bytes(b"")
    (tmp_path / "c.png").write_bytes(b"\x89PNG\r\n\x1a\n" + bytes(20))
    write_png(tmp_path / "d.png", 20)
    source = sources.FolderSource(tmp_path, loop=False)
    source.open()
    assert source.read().label == "a.png"
    with pytest.raises(sources.BadFrame, match="empty file"):
        source.read()
    with pytest.raises(sources.BadFrame, match="truncated"):
        source.read()
    assert source.read().label == "d.png"
    with pytest.raises(sources.EndOfStream):
        source.read()


def test_folder_missing_or_empty_is_a_lost_source(tmp_path):
    with pytest.raises(sources.SourceLost, match="not a directory"):
        sources.FolderSource(tmp_path / "nope").open()
    with pytest.raises(sources.SourceLost, match="no image files"):
        sources.FolderSource(tmp_path).open()


def test_sixteen_bit_file_is_refused(tmp_path):
    cv2.imwrite(str(tmp_path / "deep.png"), np.zeros((4, 4), np.uint16))
    with pytest.raises(sources.BadFrame, match="uint16"):
        sources.read_image_file(tmp_path / "deep.png")


# --- back-off and reconnection ------------------------------------------------------------------------------
class FakeClock:
    def __init__(self):
        self.now = 0.0

    def __call__(self):
        return self.now

    def wait(self, seconds):
        self.now += seconds


class FakeCapture:
    """A cv2.VideoCapture stand-in whose device can be unplugged and plugged back in."""

    def __init__(self, device, state):
        self.state = state
        self.opened = state["plugged"]

    def isOpened(self):  # noqa: N802 (OpenCV's name)
        return self.opened

    def set(self, prop, value):
        self.state.setdefault("set", {})[prop] = value
        return True

    def read(self):
        if not self.state["plugged"]:
            return False, None
        self.state["frames"] += 1
        return True, np.full((480, 640, 3), self.state["frames"] % 256, np.uint8)

    def release(self):
        self.opened = False


def test_backoff_doubles_up_to_the_maximum_and_resets():
    backoff = sources.Backoff(0.5, 4.0)
    assert [backoff.next() for _ in range(6)] == [0.5, 1.0, 2.0, 4.0, 4.0, 4.0]
    backoff.reset()
    assert backoff.next() == 0.5
    with pytest.raises(InputError):
        sources.Backoff(2.0, 1.0)


def test_camera_unplugged_is_reported_and_retried_with_backoff():
    state = {"plugged": False, "frames": 0}
    clock, log = FakeClock(), []
    camera = sources.OpenCVSource(0, exposure_ms=50.0, capture_factory=lambda d: FakeCapture(d, state))
    source = sources.RetryingSource(camera, sources.Backoff(0.5, 2.0), lambda level, text: log.append((level, text)),
                                    clock=clock, wait=clock.wait)
    attempts = []
    for _ in range(12):  # unplugged at start: attempts at growing intervals, never an exception
        assert source.read(timeout_s=10.0) is None
        attempts.append(clock.now)
    warnings = [text for level, text in log if level == "warn"]
    assert "cannot open video device 0" in warnings[0] and "retrying in 0.5 s" in warnings[0]
    assert [w.split("retrying in ")[1] for w in warnings[:4]] == ["0.5 s", "1.0 s", "2.0 s", "2.0 s"]
    assert not source.connected and "cannot open" in source.status
    state["plugged"] = True
    frame = None
    for _ in range(5):
        frame = source.read(timeout_s=10.0) or frame
        if frame is not None:
            break
    assert frame is not None and frame.rgb.shape == (480, 640, 3)
    assert ("info", "camera 0: connected") in log
    assert state["set"][cv2.CAP_PROP_EXPOSURE] == 500.0  # 50 ms in V4L2's 100 us units
    # unplugged while streaming: reported as lost, then reconnected with the back-off reset
    state["plugged"] = False
    assert source.read(timeout_s=10.0) is None
    assert "lost" in log[-1][1] and "retrying in 0.5 s" in log[-1][1]
    state["plugged"] = True
    frames = [source.read(timeout_s=10.0) for _ in range(3)]
    assert any(f is not None for f in frames)


def test_end_of_stream_passes_through_the_retrying_wrapper(tmp_path):
    write_png(tmp_path / "a.png", 1)
    clock = FakeClock()
    source = sources.RetryingSource(sources.FolderSource(tmp_path, loop=False), sources.Backoff(), lambda *a: None,
                                    clock=clock, wait=clock.wait)
    assert source.read(1.0).label == "a.png"
    with pytest.raises(sources.EndOfStream):
        source.read(1.0)


# --- bag, written with rosbags --------------------------------------------------------------------------------
def write_bag(path, frames, topic="/cam/image", extra_topic="/other"):
    from rosbags.rosbag1 import Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS1_NOETIC)
    image_type = store.types["sensor_msgs/msg/Image"]
    header_type = store.types["std_msgs/msg/Header"]
    time_type = store.types["builtin_interfaces/msg/Time"]
    string_type = store.types["std_msgs/msg/String"]
    with Writer(path) as writer:
        connection = writer.add_connection(topic, image_type.__msgtype__, typestore=store)
        other = writer.add_connection(extra_topic, string_type.__msgtype__, typestore=store)
        writer.write(other, 1, store.serialize_ros1(string_type(data="hello"), string_type.__msgtype__))
        for i, (encoding, array) in enumerate(frames):
            channels = 1 if array.ndim == 2 else array.shape[2]
            msg = image_type(header=header_type(seq=i, stamp=time_type(sec=100 + i, nanosec=500), frame_id="cam"),
                             height=array.shape[0], width=array.shape[1], encoding=encoding, is_bigendian=0,
                             step=array.shape[1] * channels * array.itemsize,
                             data=np.frombuffer(array.tobytes(), np.uint8))
            writer.write(connection, (100 + i) * 10 ** 9, store.serialize_ros1(msg, image_type.__msgtype__))


def test_bag_replay_with_stamps_and_a_bad_message(tmp_path):
    rgb = np.zeros((48, 64, 3), np.uint8)
    rgb[:, :, 0] = 200
    bgr = rgb[:, :, ::-1].copy()
    bag = tmp_path / "images.bag"
    write_bag(bag, [("rgb8", rgb), ("16UC1", np.zeros((48, 64), np.uint16)), ("bgr8", bgr)])
    source = sources.BagSource(bag, "/cam/image", image_to_rgb, loop=False)
    source.open()
    first = source.read()
    assert first.rgb.shape == (48, 64, 3) and first.rgb[0, 0].tolist() == [200, 0, 0]
    assert first.stamp == pytest.approx(100.0000005)
    with pytest.raises(sources.BadFrame, match="16UC1"):
        source.read()
    third = source.read()
    assert third.rgb[0, 0].tolist() == [200, 0, 0] and third.stamp == pytest.approx(102.0000005)
    with pytest.raises(sources.EndOfStream, match="3 images"):
        source.read()


def test_bag_loops(tmp_path):
    bag = tmp_path / "images.bag"
    write_bag(bag, [("mono8", np.full((4, 5), 9, np.uint8))])
    source = sources.BagSource(bag, "/cam/image", image_to_rgb, loop=True)
    source.open()
    frames = [source.read() for _ in range(4)]
    assert [f is not None for f in frames] == [True, False, True, False]  # None marks the rewind
    assert frames[0].rgb.shape == (4, 5, 3)


def test_bag_problems_are_lost_sources(tmp_path):
    with pytest.raises(sources.SourceLost, match="does not exist"):
        sources.BagSource(tmp_path / "none.bag", "/cam/image", image_to_rgb).open()
    (tmp_path / "junk.bag").write_bytes(b"not a bag at all")
    with pytest.raises(sources.SourceLost, match="not a readable"):
        sources.BagSource(tmp_path / "junk.bag", "/cam/image", image_to_rgb).open()
    write_bag(tmp_path / "ok.bag", [("mono8", np.zeros((2, 2), np.uint8))])
    with pytest.raises(sources.SourceLost, match="/cam/image, /other"):
        sources.BagSource(tmp_path / "ok.bag", "/wrong", image_to_rgb).open()
