"""Graph files become the command lines `ros2 run` + launch would use: names, namespaces, parameters, remappings."""
import pytest

from cleanbot_tools.errors import UserError
from cleanbot_tools.graph import load_graph
from helpers import CONFIG


def test_graph_entries_become_ros_arguments(tmp_path):
    (tmp_path / "p.yaml").write_text("/**:\n  ros__parameters:\n    runs: 3\n")
    graph = tmp_path / "g.yaml"
    graph.write_text("""
description: two solvers
namespace: /robot
environment: {CLEANBOT_X: "1"}
nodes:
  - name: solver_a
    package: cleanbot_coverage
    executable: tour_solver
    parameters: [p.yaml, {runs: 5, use_sim_time: true, label: "a b"}]
    remappings: {/tf: /robot/tf}
    environment: {CLEANBOT_Y: "2"}
  - name: solver_b
    package: cleanbot_coverage
    executable: tour_solver
    namespace: /other
    required: false
""")
    spec = load_graph(graph)
    a, b = spec.nodes
    assert spec.description == "two solvers"
    command = a.command()
    assert command[0].endswith("lib/cleanbot_coverage/tour_solver")
    assert command[command.index("--ros-args"):] == [
        "--ros-args", "-r", "__node:=solver_a", "-r", "__ns:=/robot", "--params-file", str(tmp_path / "p.yaml"),
        "-p", "runs:=5", "-p", "use_sim_time:=true", "-p", "label:=a b", "-r", "/tf:=/robot/tf"]
    assert a.environment == {"CLEANBOT_X": "1", "CLEANBOT_Y": "2"} and a.required
    assert "__ns:=/other" in b.command() and not b.required


def test_the_shipped_main_graph_loads():
    assert [n.name for n in load_graph(CONFIG / "graphs" / "main.yaml").nodes] == ["sim", "dirt_map", "path_follower"]


def test_a_node_entry_sets_its_own_stop_timeout(tmp_path):
    graph = tmp_path / "g.yaml"
    graph.write_text("nodes:\n  - {name: a, package: cleanbot_sim, executable: sim, stop_timeout_s: 90}\n"
                     "  - {name: b, package: cleanbot_sim, executable: sim}\n")
    a, b = load_graph(graph).nodes
    assert a.stop_timeout_s == 90.0 and b.stop_timeout_s is None


def test_the_shipped_slam_graph_gives_the_nodes_that_write_at_exit_time_to_finish():
    nodes = {n.name: n for n in load_graph(CONFIG / "graphs" / "main_slam.yaml").nodes}
    # map_builder writes the point cloud, OctoMap, TSDF mesh and grid when it stops (about 7 s killed it before).
    assert nodes["map_builder"].stop_timeout_s >= 60
    assert nodes["graph_backend"].stop_timeout_s >= 30


@pytest.mark.parametrize(
    "text,message",
    [
        ("nodes: []\n", "non-empty 'nodes' list"),
        ("nodes:\n  - {package: cleanbot_sim}\n", "'executable' is missing"),
        ("nodes:\n  - {package: cleanbot_sim, executable: sim, colour: red}\n", "unknown keys ['colour']"),
        (
            "nodes:\n  - {package: cleanbot_sim, executable: sim}\n  - {package: cleanbot_sim, executable: sim}\n",
            "appears twice",
        ),
        ("nodes:\n  - {package: cleanbot_sim, executable: sim, parameters: [missing.yaml]}\n", "does not exist"),
        ("nodes: [\n", "line"),
        ("nodes:\n  - {package: cleanbot_sim, executable: sim, stop_timeout_s: -1}\n", "'stop_timeout_s' must be"),
        ("nodes:\n  - {package: cleanbot_sim, executable: sim, stop_timeout_s: soon}\n", "positive number"),
    ],
)
def test_bad_graph_files_say_what_is_wrong(tmp_path, text, message):
    graph = tmp_path / "bad.yaml"
    graph.write_text(text)
    with pytest.raises(UserError) as error:
        load_graph(graph)
    assert message in str(error.value)
