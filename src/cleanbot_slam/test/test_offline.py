"""Whole TUM folders offline (issue 13 item 7): frames are decoded a few ahead of the frontend instead of all at
once, so memory stays flat in the sequence's length, and the frontend's time per frame is measured without decoding."""
import threading
import time
import tracemalloc

import numpy as np
import pytest

from cleanbot_slam import offline
from cleanbot_slam.frontend import FrontendConfig, PinholeIntrinsics
from cleanbot_tools.testing import wait_for
from cleanbot_tools.tum import RgbdFrame, TumFormatError

FR1 = PinholeIntrinsics(517.306408, 516.469215, 318.643040, 255.313989)


@pytest.fixture(scope="module")
def tum_folder(shared_data_dir):
    return shared_data_dir / "tum" / "rgbd_dataset_freiburg1_xyz_first100"


def test_decoding_runs_at_most_a_few_frames_ahead_of_the_consumer(monkeypatch, tmp_path):
    decoded = []
    lock = threading.Lock()

    def fake_rgb(path):
        with lock:
            decoded.append(path)
        return np.zeros((4, 4, 3), np.uint8)

    monkeypatch.setattr(offline, "load_rgb", fake_rgb)
    monkeypatch.setattr(offline, "load_depth", lambda path, scale: np.ones((4, 4), np.float32))
    frames = [RgbdFrame(float(k), tmp_path / f"{k}.png", tmp_path / f"{k}d.png", float(k)) for k in range(50)]
    stream = offline.decode_ahead(frames, ahead=3)
    next(stream)
    # One handed out, three waiting in the queue, one decoded and waiting to be put: five, and no more.
    wait_for(lambda: len(decoded) == 5, 5, "the decoder to fill its queue")
    time.sleep(0.3)
    assert len(decoded) == 5
    assert [stamp for stamp, _, _ in stream] == [float(k) for k in range(1, 50)]
    assert len(decoded) == 50


def test_a_frame_that_cannot_be_decoded_is_an_error_naming_it(tum_folder, tmp_path):
    frames = [RgbdFrame(0.0, tmp_path / "missing.png", tmp_path / "missing_depth.png", 0.0)]
    with pytest.raises(TumFormatError, match="missing.png: not a readable image"):
        list(offline.decode_ahead(frames))


def test_closing_the_stream_early_stops_the_decoder(tum_folder):
    from cleanbot_tools.tum import read_tum_folder
    stream = offline.decode_ahead(read_tum_folder(tum_folder), ahead=2)
    next(stream)
    stream.close()
    wait_for(lambda: not any(t.name == "decode-ahead" for t in threading.enumerate()), 5, "the decoder to stop")


def _peak_traced_mb(folder, frames: int) -> tuple[float, offline.BuiltGraph]:
    tracemalloc.start()
    try:
        built = offline.build_pose_graph(folder, FR1, FrontendConfig(seed=0), max_frames=frames)
        return tracemalloc.get_traced_memory()[1] / 1e6, built
    finally:
        tracemalloc.stop()


def test_peak_memory_stays_flat_in_the_number_of_frames(tum_folder):
    """Decoding all frames first held 2.3 MB per frame (from 12 to 20 frames, 18 MB more); streamed, what grows is
    the frontend's features of each frame (about 0.1 MB), once the candidates per frame have reached their number."""
    short_mb, _ = _peak_traced_mb(tum_folder, 12)
    long_mb, built = _peak_traced_mb(tum_folder, 20)
    assert long_mb - short_mb < 6.0, (short_mb, long_mb)
    assert len(built.frame_seconds) == 20 and built.frontend_s == pytest.approx(built.frame_seconds.sum())
    assert (built.frame_seconds > 0).all() and len(built.graph.initial) == 20


def test_the_depth_scale_reaches_every_decoded_depth_image(tum_folder, monkeypatch):
    scales = []
    load_depth = offline.load_depth
    monkeypatch.setattr(offline, "load_depth", lambda path, scale: scales.append(scale) or load_depth(path, scale))
    offline.build_pose_graph(tum_folder, FR1, FrontendConfig(seed=0), max_frames=3, depth_scale=5208.0)
    assert scales == [5208.0] * 3
