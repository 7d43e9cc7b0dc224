"""config/<node>.yaml holds every parameter a node declares, with the node's own default, and nothing else."""
import importlib

import pytest
import yaml

# Parameters every rclpy node declares by itself.
BUILT_IN = {"use_sim_time", "start_type_description_service"}

NODES = [
    ("cleanbot_sim.nodes.sim", "SimNode", "sim.yaml"),
    ("cleanbot_sim.nodes.drive_path", "DrivePathNode", "drive_path.yaml"),
    ("cleanbot_dirt.nodes.dirt_map", "DirtMapNode", "dirt_map.yaml"),
    ("cleanbot_slam.nodes.graph_backend", "GraphBackendNode", "graph_backend.yaml"),
    ("cleanbot_coverage.nodes.tour_solver", "TourSolverNode", "tour_solver.yaml"),
]


@pytest.mark.parametrize("module,cls,config", NODES, ids=[n[2] for n in NODES])
def test_config_file_matches_the_declared_parameters(ros_context, config_dir, module, cls, config):
    values = yaml.safe_load((config_dir / config).read_text())["/**"]["ros__parameters"]
    node_class = getattr(importlib.import_module(module), cls)
    node = ros_context.add(node_class(context=ros_context.context))
    declared = set(node._parameters) - BUILT_IN
    assert declared == set(values), f"only in the node: {declared - set(values)}; only in {config}: {set(values) - declared}"
    for name, value in values.items():
        default = node.get_parameter(name).value
        expected = pytest.approx(value) if isinstance(value, (float, list)) else value
        assert (list(default) if isinstance(value, list) else default) == expected, name
        assert node.describe_parameter(name).description, f"parameter '{name}' has no description"
