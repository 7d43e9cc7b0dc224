"""The lint of the whole tree (ruff, configured in ruff.toml), as ROS 2 packages run flake8 among their tests."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_ruff_finds_nothing_in_the_tree():
    ruff = Path(sys.executable).with_name("ruff")
    done = subprocess.run([str(ruff), "check", "--no-cache", "--output-format", "concise", "."], cwd=ROOT,
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, f"ruff findings (fix, or justify an ignore in ruff.toml):\n{done.stdout}{done.stderr}"
