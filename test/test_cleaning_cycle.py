"""The ch. 6 cycle end to end with the real executables (issue 14): sim + localizer + dirt_map (on the particles) +
cleaning_planner + path_follower (on the localiser's estimate) + cleaning_days. The robot learns the kitchen's dirt
map over two simulated days, then a bounded-dirt plan is executed, and afterwards nearly every chosen cell's
ground-truth dirt is below d_max (p_clean 1.0: the cleaner removes what it passes, as the ch. 6 experiments assume)."""
from __future__ import annotations

import json

import pytest

from cleanbot_tools.testing import wait_for
from helpers import CLEANBOT, CONFIG

D_MAX = 9.0


@pytest.mark.timeout(600)   # two learning days and a cleaning run: 3-4 minutes, more on a loaded machine
def test_a_bounded_dirt_plan_learned_on_the_localiser_leaves_the_chosen_cells_below_d_max(ros_graph, tmp_path):
    graph = tmp_path / "cycle.yaml"
    text = (CONFIG / "graphs" / "main_cleaning.yaml").read_text()
    for old, new in (("../", f"{CONFIG}/"), ("learning_days: 3", "learning_days: 2"),
                     ("coverage_regions: [4.3, 0.3, 7.9, 2.95]", "coverage_regions: [5.2, 0.7, 7.9, 2.0]"),
                     ("output_dir: results/main", f"output_dir: {tmp_path}")):
        assert old in text, f"the main graph has no '{old}' any more: the test's graph would be the main job's"
        text = text.replace(old, new)
    graph.write_text(text)
    launcher = ros_graph.start_command("launch", [str(CLEANBOT), "launch", str(graph), "--timeout", "420"])
    wait_for(lambda: not launcher.is_running(), 460, "the cleaning cycle to finish", launcher.output)
    output = launcher.output()
    assert launcher.process.returncode == 0, output
    summary = json.loads((tmp_path / "cleaning_days.json").read_text())
    assert (tmp_path / "cleaning_days.png").stat().st_size > 10_000
    assert len(summary["learning_days"]) == 2 and "got a new dirt sample" in summary["learning_days"][1]["dirt_map"]
    # the kitchen gets 20 particles an hour per cell: after 20 minutes its cells are due, the living room's are not
    assert summary["cells_cleaned"] > 20, summary
    # The ch. 6 plan is open loop: a cell is swept whole when the robot passes within reach_m (0.08 m) of its
    # centre, and the follower passes a waypoint within its 5 cm tolerance on an estimate a few cm off, so a cell
    # may be swept in part and keep more than d_max (CI, once: 1 cell). Closing that loop is ch. 7's replanning
    # localizer; here nearly every chosen cell ends below d_max, the misses are few and named in the summary.
    assert summary["cells_above_d_max_after"] <= max(1, 0.02 * summary["cells_cleaned"]), summary
    assert len(summary["cells_above_d_max"]) == summary["cells_above_d_max_after"]
    assert summary["true_dirt_before_max"] > D_MAX > 0 < summary["true_dirt_removed"]
    # tau ignores rotation, as the thesis does; a tour through 0.10 m cells turns at most of them, so the drive takes
    # about four times as long (432 s for a 108 s plan in one run)
    assert summary["planned_duration_s"] < summary["drive_s"] < 8 * summary["planned_duration_s"]
    assert "Traceback" not in output
