"""Small helpers shared by the topic-level tests."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "config"
CLEANBOT = Path(sys.prefix) / "bin" / "cleanbot"
PACKAGES = ["cleanbot_msgs", "cleanbot_tools", "cleanbot_sim", "cleanbot_slam", "cleanbot_coverage", "cleanbot_dirt"]


def run_cleanbot(
    *args: str, env: dict | None = None, timeout: float = 60.0, cwd: Path = ROOT
) -> subprocess.CompletedProcess:
    return subprocess.run([str(CLEANBOT), *args], capture_output=True, text=True, timeout=timeout, cwd=cwd,
                          env={**os.environ, **(env or {})})


def next_log_line(graph, process, seen: int, text: str, timeout_s: float, where: str) -> tuple[str, int]:
    """The first line of a node process's output holding `text` after character `seen` (waiting for it, failing if
    the node dies), and the position after that line: the cursor for the next call."""
    graph.wait_for(lambda: text in process.output()[seen:], timeout_s, f"'{text}' in {where}")
    output = process.output()
    start = output.index(text, seen)
    line_start = output.rfind("\n", 0, start) + 1
    line_end = output.find("\n", start)
    end = line_end if line_end >= 0 else len(output)
    return output[line_start:end], end
