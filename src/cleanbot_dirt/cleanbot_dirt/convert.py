"""Messages <-> core types for cleanbot_dirt (the only module of the package that knows message types)."""
from __future__ import annotations

from cleanbot_dirt.poisson_dirt_map import PoissonDirtMap
from cleanbot_msgs.msg import DirtMap
from cleanbot_tools.grid_messages import dirt_grid_msg


def dirt_map_to_msg(dirt_map: PoissonDirtMap, now_s: float, start_s: float, frame_id: str) -> DirtMap:
    return dirt_grid_msg(dirt_map.grid, dirt_map.rate_per_s(), dirt_map.expected_dirt(now_s, start_s),
                         dirt_map.last_cleaned_s, now_s, start_s, frame_id)
