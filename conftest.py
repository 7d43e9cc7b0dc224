# The cleanbot test harness (fixtures ros_context, ros_graph, shared_data_dir, config_dir).
pytest_plugins = ["cleanbot_tools.testing"]
