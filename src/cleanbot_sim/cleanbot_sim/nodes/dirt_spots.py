"""dirt_spots: the thesis's Table 7.1 set-up on the simulator in one command. Dirty spots on a clean floor: each
spot's true dirt a Poisson draw of its lambda_0, put on the simulated floor (the sim's ~/spread_dirt), and the prior
that says so (lambda_0 on the spot's cell, 0 elsewhere) published latched on `dirt_map` for replanning_localizer.

    ./cleanbot run cleanbot_sim dirt_spots --ros-args --params-file config/dirt_spots.yaml -p use_sim_time:=true \
        [-p spots:="2.05,1.55,10 2.55,2.25,15"] [-p seed:=5] [-p spread:=false]

Parameters (config/dirt_spots.yaml): spots ("x,y,lambda_0" in the map frame, metres, one after another with spaces
or semicolons between), the dirt grid (dirt_map's names and defaults: the apartment's 8 m x 6 m at 0.1 m), seed,
spread (false: only the prior, for a robot whose floor is dirty already), spread_service. A spot off the grid, a
negative or non-finite lambda_0 or two spots on one cell end the node at start with the reason (status 2); a
refused spread is logged and nothing is published. It keeps running so that late subscribers get the latched
prior; Ctrl-C ends it.
"""
from __future__ import annotations

import math
import re

import numpy as np

from cleanbot_models.grid import GridGeometry
from cleanbot_msgs.msg import DirtMap
from cleanbot_msgs.srv import SpreadDirt
from cleanbot_tools.errors import UserError
from cleanbot_tools.grid_messages import dirt_grid_msg
from cleanbot_tools.guarded_node import GuardedNode
from cleanbot_tools.node_main import run_node
from cleanbot_tools.parameters import declare, declare_dirt_grid
from cleanbot_tools.qos import LATCHED

# Five cell centres in the apartment's living room, lambda_0 10..25 (Table 7.1's values): config/dirt_spots.yaml.
DEFAULT_SPOTS = "2.05,1.55,10 2.55,2.25,15 3.05,1.35,20 3.55,2.05,25 2.25,2.85,15"


def parse_spots(texts: str, grid: GridGeometry) -> dict[tuple[int, int], float]:
    """{(row, col): lambda_0} of "x,y,lambda_0 x,y,lambda_0 ..." (spaces or semicolons between); UserError on a spot
    we cannot use."""
    spots = {}
    for text in re.split(r"[\s;]+", str(texts).strip()):
        if not text:
            continue
        try:
            x, y, rate = (float(v) for v in text.split(","))
        except ValueError:
            raise UserError(f"a spot is 'x,y,lambda_0' (metres, metres, specks), got '{text}'") from None
        if not (math.isfinite(rate) and rate >= 0):
            raise UserError(f"spot '{text}': lambda_0 must be a finite number >= 0")
        row, col = (int(v) for v in grid.cell_of(x, y)) if math.isfinite(x) and math.isfinite(y) else (-1, -1)
        if not (0 <= row < grid.height and 0 <= col < grid.width):
            raise UserError(f"spot '{text}' is off the dirt grid ({grid.origin_x_m:g}, {grid.origin_y_m:g}) + "
                            f"{grid.width} x {grid.height} cells of {grid.resolution_m:g} m")
        if (row, col) in spots:
            raise UserError(f"spot '{text}' is on the cell of an earlier spot (row {row}, col {col})")
        spots[(row, col)] = rate
    if not spots:
        raise UserError("no spots given")
    return spots


class DirtSpotsNode(GuardedNode):
    def __init__(self, **node_options):
        super().__init__("dirt_spots", **node_options)
        p = lambda *a, **k: declare(self, *a, **k)  # noqa: E731
        self.grid = GridGeometry(*declare_dirt_grid(self))
        self.spots = parse_spots(p("spots", DEFAULT_SPOTS, "dirty spots: 'x,y,lambda_0' in the map frame (m, m, "
                                   "specks), spaces or semicolons between"), self.grid)
        self._rng = np.random.default_rng(p("seed", 0, "seed of the Poisson draws of the true dirt", (0, 2**31 - 1)))
        self._spread = p("spread", True, "put a Poisson draw of each spot's lambda_0 on the simulated floor")
        service = p("spread_service", "/sim/spread_dirt", "the simulator's service that puts dirt down")
        self._frame_id = p("frame_id", "map", "frame of the dirt map")
        self._publisher = self.create_publisher(DirtMap, "dirt_map", LATCHED)
        self._client = self.create_client(SpreadDirt, service) if self._spread else None
        self._pending = None
        self._timer = self.create_timer(0.2, self._step)
        self.get_logger().info(f"{len(self.spots)} spots, lambda_0 {sorted(set(self.spots.values()))}; "
                               + (f"spreading their dirt through {service}" if self._spread else "prior only"))

    def _finish(self) -> None:
        self._timer.cancel()       # the latched prior stays for late subscribers; nothing more to do

    def _step(self) -> None:
        if self._pending is not None:
            return
        if self._client is None:
            self._publish_prior()
            return
        if not self._client.wait_for_service(timeout_sec=0.0):
            return
        cells = list(self.spots)
        amounts = [int(a) for a in self._rng.poisson([self.spots[c] for c in cells])]
        x, y = self.grid.cell_centres()
        request = SpreadDirt.Request(x_m=[float(x[r, c]) for r, c in cells], y_m=[float(y[r, c]) for r, c in cells],
                                     amount=amounts)
        self._pending = self._client.call_async(request)
        self._pending.add_done_callback(lambda future: self._on_spread(future, cells, amounts))

    def _on_spread(self, future, cells, amounts) -> None:
        response = future.result()
        if response is None or not response.success:
            self._finish()
            self.get_logger().error(f"the simulator refused the dirt: {getattr(response, 'message', 'no answer')}; "
                                    "published no prior")
            return
        self.get_logger().info("true dirt put down: " + ", ".join(
            f"cell ({r}, {c}) lambda_0 {self.spots[(r, c)]:g}: {a} specks" for (r, c), a in zip(cells, amounts)))
        self._publish_prior()

    def _publish_prior(self) -> None:
        expected = np.zeros(self.grid.shape)
        for (row, col), rate in self.spots.items():
            expected[row, col] = rate
        now_s = self.get_clock().now().nanoseconds * 1e-9
        self._publisher.publish(dirt_grid_msg(self.grid, np.zeros(self.grid.shape), expected,
                                              np.full(self.grid.shape, np.nan), now_s, 0.0, self._frame_id))
        self._finish()
        self.get_logger().info(f"published the prior on {self._publisher.topic_name} (latched) at {now_s:.1f} s")


def main(args=None) -> int:
    return run_node(lambda: DirtSpotsNode(), args)


if __name__ == "__main__":
    raise SystemExit(main())
