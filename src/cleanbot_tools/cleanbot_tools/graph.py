"""Node-graph descriptions in config/: which nodes to start, with which parameters, remappings and environment.

A graph file is YAML:

    description: what this graph does              # optional, printed at start
    namespace: /robot                              # optional, applies to every node
    environment: {ROS_DOMAIN_ID: "7"}             # optional, for every node
    nodes:
      - name: sim                                  # node name (also the log prefix)
        package: cleanbot_sim
        executable: sim
        parameters: [../sim.yaml, {use_sim_time: true}]   # files (relative to this file) and inline values
        remappings: {/cmd_vel: /robot/cmd_vel}
        namespace: ""                              # optional, overrides the graph's
        environment: {}                            # optional, added to the graph's
        arguments: []                              # optional, before --ros-args
        required: true                             # default true: when it exits, the graph stops
        stop_timeout_s: 120                        # optional: seconds it may take to stop after SIGINT (a node
                                                   # that writes its results at exit); default: the launcher's
                                                   # --stop-timeout
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import yaml

from cleanbot_tools.ament import find_executable
from cleanbot_tools.errors import UserError
from cleanbot_tools.params_file import validate_params_file
from cleanbot_tools.yaml_file import read_yaml

_NODE_KEYS = {"name", "package", "executable", "parameters", "remappings", "namespace", "environment",
              "arguments", "required", "stop_timeout_s"}
_GRAPH_KEYS = {"description", "namespace", "environment", "nodes"}


@dataclass(frozen=True)
class NodeSpec:
    name: str
    package: str
    executable: Path
    namespace: str = ""
    parameter_files: tuple[Path, ...] = ()
    parameter_values: dict = field(default_factory=dict)
    remappings: dict = field(default_factory=dict)
    environment: dict = field(default_factory=dict)
    arguments: tuple[str, ...] = ()
    required: bool = True
    stop_timeout_s: float | None = None   # None: the launcher's default

    def command(self) -> list[str]:
        """The command line that starts this node, as `ros2 run` plus launch would build it."""
        cmd = [str(self.executable), *self.arguments, "--ros-args", "-r", f"__node:={self.name}"]
        if self.namespace:
            cmd += ["-r", f"__ns:={self.namespace}"]
        for path in self.parameter_files:
            cmd += ["--params-file", str(path)]
        for key, value in self.parameter_values.items():
            cmd += [
                "-p",
                f"{key}:={yaml.safe_dump(value, default_flow_style=True).strip().removesuffix('...').strip()}",
            ]
        for source, target in self.remappings.items():
            cmd += ["-r", f"{source}:={target}"]
        return cmd


@dataclass(frozen=True)
class GraphSpec:
    path: Path
    description: str
    nodes: tuple[NodeSpec, ...]


def load_graph(path: str | Path) -> GraphSpec:
    """Read and check a graph file; every problem is a one-line UserError naming the file and the node."""
    path = Path(path)
    content = read_yaml(path, "graph file")
    if not isinstance(content, dict) or not isinstance(content.get("nodes"), list) or not content["nodes"]:
        raise UserError(f"graph file '{path}': expected a mapping with a non-empty 'nodes' list")
    unknown = set(content) - _GRAPH_KEYS
    if unknown:
        raise UserError(f"graph file '{path}': unknown keys {sorted(unknown)} (allowed: {sorted(_GRAPH_KEYS)})")
    graph_env = _string_map(content.get("environment") or {}, path, "environment")
    graph_ns = str(content.get("namespace") or "")
    nodes, names = [], set()
    for index, entry in enumerate(content["nodes"]):
        node = _load_node(entry, index, path, graph_ns, graph_env)
        if node.name in names:
            raise UserError(f"graph file '{path}': node name '{node.name}' appears twice")
        names.add(node.name)
        nodes.append(node)
    return GraphSpec(path=path, description=str(content.get("description") or ""), nodes=tuple(nodes))


def _load_node(entry, index: int, path: Path, graph_ns: str, graph_env: dict) -> NodeSpec:
    where = f"graph file '{path}' node {index + 1}"
    if not isinstance(entry, dict):
        raise UserError(f"{where}: expected a mapping, got {type(entry).__name__}")
    unknown = set(entry) - _NODE_KEYS
    if unknown:
        raise UserError(f"{where}: unknown keys {sorted(unknown)} (allowed: {sorted(_NODE_KEYS)})")
    for key in ("package", "executable"):
        if not entry.get(key):
            raise UserError(f"{where}: '{key}' is missing")
    name = str(entry.get("name") or entry["executable"])
    where = f"graph file '{path}' node '{name}'"
    try:
        executable = find_executable(str(entry["package"]), str(entry["executable"]))
    except UserError as exc:
        raise UserError(f"{where}: {exc}") from None
    files, values = [], {}
    parameters = entry.get("parameters") or []
    if not isinstance(parameters, list):
        raise UserError(f"{where}: 'parameters' must be a list of files and mappings")
    for item in parameters:
        if isinstance(item, str):
            file = (path.parent / item).resolve()
            try:
                validate_params_file(file)
            except UserError as exc:
                raise UserError(f"{where}: {exc}") from None
            files.append(file)
        elif isinstance(item, dict):
            values.update(item)
        else:
            raise UserError(f"{where}: a 'parameters' entry must be a file name or a mapping, got {item!r}")
    return NodeSpec(
        name=name,
        package=str(entry["package"]),
        executable=executable,
        namespace=str(entry.get("namespace", graph_ns) or ""),
        parameter_files=tuple(files),
        parameter_values=values,
        remappings=_string_map(entry.get("remappings") or {}, path, f"node '{name}' remappings"),
        environment={**graph_env, **_string_map(entry.get("environment") or {}, path, f"node '{name}' environment")},
        arguments=tuple(str(a) for a in entry.get("arguments") or ()),
        required=bool(entry.get("required", True)),
        stop_timeout_s=_stop_timeout(entry.get("stop_timeout_s"), where),
    )


def _stop_timeout(value, where: str) -> float | None:
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 < value < float("inf"):
        raise UserError(f"{where}: 'stop_timeout_s' must be a positive number of seconds, got {value!r}")
    return float(value)


def _string_map(value, path: Path, what: str) -> dict:
    if not isinstance(value, dict):
        raise UserError(f"graph file '{path}': {what} must be a mapping")
    return {str(k): str(v) for k, v in value.items()}
