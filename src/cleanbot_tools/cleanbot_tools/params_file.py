"""Check a ROS 2 parameters file before a node sees it, so a mistake gives one clear line, not an rcl traceback.

The layout rcl accepts: a mapping of node names (or '/**' wildcards, possibly nested under namespaces)
to mappings that hold a `ros__parameters` mapping.
"""
from __future__ import annotations

from pathlib import Path

from cleanbot_tools.errors import UserError
from cleanbot_tools.yaml_file import read_yaml


def validate_params_file(path: str | Path) -> dict:
    """Load and check a parameters file; raise UserError with the file (and line) on any problem."""
    path = Path(path)
    content = read_yaml(path, "parameters file")
    if not isinstance(content, dict) or not content:
        raise UserError(f"parameters file '{path}': expected a mapping of node names to {{ros__parameters: ...}}")
    if not _has_ros_parameters(content, path, depth=0):
        raise UserError(f"parameters file '{path}': no 'ros__parameters' section found")
    return content


def _has_ros_parameters(section: dict, path: Path, depth: int) -> bool:
    found = False
    for key, value in section.items():
        if key == "ros__parameters":
            if not isinstance(value, dict):
                raise UserError(
                    f"parameters file '{path}': 'ros__parameters' must be a mapping, got {type(value).__name__}"
                )
            found = True
        elif isinstance(value, dict) and depth < 8:
            found = _has_ros_parameters(value, path, depth + 1) or found
        else:
            raise UserError(
                f"parameters file '{path}': key '{key}' must hold a mapping (a node name or namespace), "
                f"got {type(value).__name__}")
    return found


def params_files_in_ros_args(argv: list[str]) -> list[str]:
    """The files named by --params-file in the --ros-args part of a command line."""
    files, in_ros_args = [], False
    for i, arg in enumerate(argv):
        if arg == "--ros-args":
            in_ros_args = True
        elif arg == "--":
            in_ros_args = False
        elif in_ros_args and arg == "--params-file" and i + 1 < len(argv):
            files.append(argv[i + 1])
    return files
