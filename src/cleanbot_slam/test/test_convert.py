"""Camera input checks of the SLAM nodes (issue 13 items 11 and 14): camera_info, depth that cannot be metres,
empty images, and what the nodes say about a depth image without a valid pixel; the pure checks behind
rgbd_frontend and map_builder (the topic-level tests are test/test_rgbd_frontend_hostile.py and
test/test_map_builder_hostile.py)."""
import math

import numpy as np
import pytest

from cleanbot_slam.convert import camera_from_info, depth_from_msg, describe_depth_values, rgbd_from_msgs
from cleanbot_slam.features import extract, make_detector
from cleanbot_slam.frontend import FrontendConfig, PinholeIntrinsics, RgbdFrontend
from cleanbot_slam.nodes.rgbd_pairing import ProblemLog, RgbdInput
from cleanbot_tools.images import camera_info_msg, image_to_msg
from cleanbot_tools.stamps import s_to_stamp

FR1 = (517.3, 516.5, 318.6, 255.3)


def _info(fx=FR1[0], fy=FR1[1], cx=FR1[2], cy=FR1[3], width=640, height=480):
    msg = camera_info_msg(width, height, 1.0, 1.0, 1.0, 1.0, s_to_stamp(1.0), "camera")
    msg.k = [float(fx), 0.0, float(cx), 0.0, float(fy), float(cy), 0.0, 0.0, 1.0]
    return msg


def test_a_valid_camera_info_gives_its_intrinsics_and_size():
    camera = camera_from_info(_info())
    assert (camera.width, camera.height) == (640, 480)
    assert camera.intrinsics == PinholeIntrinsics(*FR1)


@pytest.mark.parametrize("fields, reason", [
    ({"fx": math.nan}, "focal length fx is nan"),
    ({"fy": math.inf}, "focal length fy is inf"),
    ({"fx": 0.0}, "focal length fx is zero"),
    ({"fy": -500.0}, "focal length fy is -500.0"),
    ({"cx": -5.0}, "principal point cx is -5.0"),
    ({"cy": math.nan}, "principal point cy is nan"),
    ({"cx": 0.0}, "principal point cx is 0.0"),
    ({"cx": 700.0}, "cx = 700.0 lies outside the 640x480 image"),
    ({"width": 0, "height": 0}, "image size is 0x0"),
    ({"height": 0}, "image size is 640x0"),
])
def test_a_broken_camera_info_is_refused_with_what_is_wrong(fields, reason):
    with pytest.raises(ValueError, match=reason):
        camera_from_info(_info(**fields))


def test_intrinsics_with_a_nan_or_non_positive_focal_length_cannot_be_made():
    for fx in (math.nan, math.inf, 0.0, -1.0):
        with pytest.raises(ValueError, match="focal length fx"):
            PinholeIntrinsics(fx, 500.0, 320.0, 240.0)
    with pytest.raises(ValueError, match="principal point cy"):
        PinholeIntrinsics(500.0, 500.0, 320.0, math.nan)


def test_millimetres_sent_as_32fc1_are_refused_and_metres_and_16uc1_millimetres_are_taken():
    metres = np.full((48, 64), 1.2, np.float32)
    assert np.allclose(depth_from_msg(image_to_msg(metres, "32FC1", s_to_stamp(1.0), "c")), 1.2)
    millimetres = np.full((48, 64), 1200, np.uint16)
    assert np.allclose(depth_from_msg(image_to_msg(millimetres, "16UC1", s_to_stamp(1.0), "c")), 1.2)
    with pytest.raises(ValueError, match="median valid depth 1200.0 m .* looks like millimetres sent as 32FC1"):
        depth_from_msg(image_to_msg(metres * 1000, "32FC1", s_to_stamp(1.0), "c"))
    # A far wall seen through a window in part of the image is no reason to refuse it.
    mixed = metres.copy()
    mixed[:, :20] = 60.0
    assert np.isfinite(depth_from_msg(image_to_msg(mixed, "32FC1", s_to_stamp(1.0), "c"))).all()


@pytest.mark.parametrize("value, text", [(-1.0, "every pixel is -1"), (np.inf, "every pixel is +inf"),
                                         (np.nan, "every pixel is NaN"), (0.0, "every pixel is 0")])
def test_a_depth_image_without_a_valid_pixel_is_described_by_what_it_holds(value, text):
    msg = image_to_msg(np.full((4, 6), value, np.float32), "32FC1", s_to_stamp(1.0), "c")
    assert not np.isfinite(depth_from_msg(msg)).any()
    assert describe_depth_values(msg) == text


def test_a_depth_image_of_several_invalid_values_names_their_counts():
    depth = np.full((2, 5), -1.0, np.float32)
    depth[0, :2] = np.inf
    depth[1, 0] = np.nan
    text = describe_depth_values(image_to_msg(depth, "32FC1", s_to_stamp(1.0), "c"))
    assert text == "1 pixels NaN, 2 pixels +inf, 7 pixels -1", text


@pytest.mark.parametrize("height, width", [(0, 0), (0, 640), (480, 0)])
def test_images_without_pixels_are_refused_by_the_decoder(height, width):
    rgb = image_to_msg(np.zeros((height, width, 3), np.uint8), "rgb8", s_to_stamp(1.0), "c")
    depth = image_to_msg(np.zeros((height, width), np.float32), "32FC1", s_to_stamp(1.0), "c")
    with pytest.raises(ValueError, match=f"colour image is {width}x{height}: it has no pixels"):
        rgbd_from_msgs(rgb, depth)


@pytest.mark.parametrize("height, width", [(1, 1), (1, 640), (640, 1), (7, 7)])
@pytest.mark.parametrize("kind", ["orb", "sift"])
def test_tiny_images_give_no_features_instead_of_an_opencv_error(kind, height, width):
    features = extract(make_detector(kind, 500), np.zeros((height, width, 3), np.uint8), kind == "orb")
    assert len(features.keypoints_uv) == 0


def test_a_one_pixel_frame_is_tied_to_the_previous_one_by_an_identity_edge():
    frontend = RgbdFrontend(PinholeIntrinsics(1.0, 1.0, 0.5, 0.5), FrontendConfig(workers=1))
    try:
        frontend.add_frame(1.0, np.zeros((1, 1, 3), np.uint8), np.ones((1, 1), np.float32))
        result = frontend.add_frame(2.0, np.zeros((1, 1, 3), np.uint8), np.ones((1, 1), np.float32))
    finally:
        frontend.close()
    assert result.keypoints == 0 and [e.kind for e in result.edges] == [2]


class _Logger:
    def __init__(self):
        self.lines = []

    def error(self, text):
        self.lines.append(("error", text))

    def warning(self, text):
        self.lines.append(("warning", text))

    def info(self, text):
        self.lines.append(("info", text))


def test_a_problem_is_reported_once_per_episode_and_its_end_once():
    logger = _Logger()
    problems = ProblemLog(logger)
    for stamp in (1.0, 2.0, 3.0):
        problems.report(f"skipped the frame at {stamp:.3f} s: median 1200.{int(stamp)} m", kind=None)
    problems.clear("", "frames go through again")
    problems.report("skipped the frame at 4.000 s: median 1200.4 m")
    assert logger.lines == [("error", "skipped the frame at 1.000 s: median 1200.1 m"),
                            ("info", "frames go through again (after 3 rejected)"),
                            ("error", "skipped the frame at 4.000 s: median 1200.4 m")]


def test_a_broken_camera_info_changes_nothing_and_a_valid_one_replaces_the_one_before():
    logger = _Logger()
    camera_input = RgbdInput(logger, "/camera/rgb/camera_info")
    assert not camera_input.take_info(_info(fx=math.nan)) and camera_input.camera is None
    assert camera_input.take_info(_info())
    first = camera_input.camera
    assert not camera_input.take_info(_info(width=0))
    assert camera_input.camera is first
    assert not camera_input.take_info(_info())          # the same again: no change
    assert camera_input.take_info(_info(cx=320.0))      # other intrinsics replace the ones before
    assert camera_input.camera.intrinsics.cx == 320.0
    kinds = [kind for kind, _ in logger.lines]
    assert kinds == ["warning", "info", "warning", "info", "info"], logger.lines


def test_pairs_of_another_size_or_with_zero_or_old_stamps_are_refused_before_decoding():
    camera_input = RgbdInput(_Logger(), "/camera/rgb/camera_info")
    camera_input.take_info(_info())

    def pair(width, height, stamp_s):
        rgb = image_to_msg(np.zeros((height, width, 3), np.uint8), "rgb8", s_to_stamp(stamp_s), "c")
        depth = image_to_msg(np.zeros((height, width), np.float32), "32FC1", s_to_stamp(stamp_s), "c")
        return rgb, depth, stamp_s

    assert camera_input.problem_with(*pair(640, 480, 5.0)) is None
    assert "but camera_info says 640x480" in camera_input.problem_with(*pair(320, 240, 5.0))
    assert "stamp is zero" in camera_input.problem_with(*pair(640, 480, 0.0))
    camera_input.last_stamp_s = 5.0
    assert "repeats the last frame's" in camera_input.problem_with(*pair(640, 480, 5.0))
    assert "is before the last frame's" in camera_input.problem_with(*pair(640, 480, 4.0))
