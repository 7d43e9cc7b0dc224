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
