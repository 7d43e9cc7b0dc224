"""cleanbot_tools: the `cleanbot` command, the node entry-point helper and the test harness."""
