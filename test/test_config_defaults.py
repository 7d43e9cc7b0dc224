"""config/<node>.yaml holds every parameter a node declares, with the node's own default, and nothing else."""
import importlib

import pytest
import yaml
from rclpy.parameter import Parameter

from helpers import ROOT

# Parameters every rclpy node declares by itself.
BUILT_IN = {"use_sim_time", "start_type_description_service"}

NODES = [
    ("cleanbot_sim.nodes.sim", "SimNode", "sim.yaml"),
    ("cleanbot_sim.nodes.dirt_spots", "DirtSpotsNode", "dirt_spots.yaml"),
    ("cleanbot_dirt.nodes.dirt_map", "DirtMapNode", "dirt_map.yaml"),
    ("cleanbot_dirt.nodes.localizer", "LocalizerNode", "localizer.yaml"),
    ("cleanbot_dirt.nodes.replanning_localizer", "ReplanningLocalizerNode", "replanning_localizer.yaml"),
    ("cleanbot_dirt.nodes.path_follower", "PathFollowerNode", "path_follower.yaml"),
    ("cleanbot_dirt.nodes.cleaning_planner", "CleaningPlannerNode", "cleaning_planner.yaml"),
    ("cleanbot_dirt.nodes.cleaning_days", "CleaningDaysNode", "cleaning_days.yaml"),
    ("cleanbot_dirt.nodes.table_cleaner", "TableCleanerNode", "table_cleaner.yaml"),
    ("cleanbot_dirt.nodes.clean_table_client", "CleanTableClientNode", "clean_table_client.yaml"),
    ("cleanbot_slam.nodes.graph_backend", "GraphBackendNode", "graph_backend.yaml"),
    ("cleanbot_coverage.nodes.tour_solver", "TourSolverNode", "tour_solver.yaml"),
    ("cleanbot_coverage.nodes.coverage_planner", "CoveragePlannerNode", "coverage_planner.yaml"),
    ("cleanbot_slam.nodes.rgbd_frontend", "RgbdFrontendNode", "rgbd_frontend.yaml"),
    ("cleanbot_slam.nodes.bag_player", "BagPlayerNode", "bag_player.yaml"),
]
# Parameters without a usable default get a value here; their config entry is checked for presence only.
REQUIRED = {"bag_player.yaml": {"source": str(ROOT / "bags" / "sim_apartment" / "sim_apartment.bag")},
            "path_follower.yaml": {"waypoints": [1.0, 1.0]}}


@pytest.mark.parametrize("module,cls,config", NODES, ids=[n[2] for n in NODES])
def test_config_file_matches_the_declared_parameters(ros_context, config_dir, module, cls, config):
    values = yaml.safe_load((config_dir / config).read_text())["/**"]["ros__parameters"]
    node_class = getattr(importlib.import_module(module), cls)
    overrides = [Parameter(name, value=value) for name, value in REQUIRED.get(config, {}).items()]
    node = ros_context.add(node_class(context=ros_context.context, parameter_overrides=overrides))
    declared = set(node._parameters) - BUILT_IN
    assert declared == set(values), (
        f"only in the node: {declared - set(values)}; only in {config}: {set(values) - declared}"
    )
    for name, value in values.items():
        if name in REQUIRED.get(config, {}):
            continue
        default = node.get_parameter(name).value
        expected = pytest.approx(value) if isinstance(value, (float, list)) else value
        assert (list(default) if isinstance(value, list) else default) == expected, name
        assert node.describe_parameter(name).description, f"parameter '{name}' has no description"
