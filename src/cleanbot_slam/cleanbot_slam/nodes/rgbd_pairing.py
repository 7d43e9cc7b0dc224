"""Colour and depth images of one RGB-D frame, paired by stamp: the sensor publishes them separately (and the
TUM fr1 recordings have them up to 15 ms apart)."""
from __future__ import annotations

from sensor_msgs.msg import Image

from cleanbot_tools.stamps import stamp_to_s


class RgbdPairing:
    def __init__(self, max_difference_s: float, backlog: int = 30):
        self.max_difference_s = max_difference_s
        self._backlog = backlog
        self._rgb: list[Image] = []
        self._depth: list[Image] = []

    def add_rgb(self, msg: Image) -> None:
        self._rgb.append(msg)

    def add_depth(self, msg: Image) -> None:
        self._depth.append(msg)

    @property
    def waiting(self) -> bool:
        return bool(self._rgb or self._depth)

    def trim(self) -> None:
        """Keep only the newest frames while nothing can consume them (e.g. no camera_info yet)."""
        del self._rgb[:-self._backlog], self._depth[:-self._backlog]

    def pairs(self):
        """Yield (rgb, depth, depth stamp in s) in time order; images without a partner are dropped."""
        while self._rgb and self._depth:
            rgb, depth = self._rgb[0], self._depth[0]
            t_rgb, t_depth = stamp_to_s(rgb.header.stamp), stamp_to_s(depth.header.stamp)
            if abs(t_rgb - t_depth) <= self.max_difference_s:
                self._rgb.pop(0)
                self._depth.pop(0)
                yield rgb, depth, t_depth
            elif t_rgb < t_depth:
                self._rgb.pop(0)
            else:
                self._depth.pop(0)
