"""Reading the YAML files users write (parameters, graphs, scenarios) with errors that name the file and line."""
from __future__ import annotations

from pathlib import Path

import yaml

from cleanbot_tools.errors import UserError


def read_yaml(path: str | Path, what: str):
    """The file's content; a missing file or invalid YAML is a UserError like "graph file 'g.yaml' line 3: ..."."""
    path = Path(path)
    if not path.is_file():
        raise UserError(f"{what} '{path}' does not exist")
    try:
        return yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" line {mark.line + 1}" if mark is not None else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise UserError(f"{what} '{path}'{where}: invalid YAML: {problem}") from None
