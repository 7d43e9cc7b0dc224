"""What every benchmark records beside its figures: machine, versions, seed, and an atomic JSON write."""
from __future__ import annotations

import json
import os
import platform
import subprocess
from datetime import datetime, timezone
from importlib import metadata
from pathlib import Path

from cleanbot_tools.files import atomic_write

RESULTS = Path(__file__).resolve().parents[1] / "results" / "benchmarks"


def machine() -> dict:
    cpu = next((line.split(":", 1)[1].strip() for line in Path("/proc/cpuinfo").read_text().splitlines()
                if line.startswith("model name")), platform.processor())
    try:
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                                cwd=Path(__file__).parent, check=False).stdout.strip()
    except OSError:
        commit = ""
    return {"cpu": cpu, "cores": os.cpu_count(), "python": platform.python_version(), "platform": platform.platform(),
            "commit": commit, "when": datetime.now(timezone.utc).isoformat(timespec="seconds")}


def versions(*packages: str) -> dict:
    found = {}
    for name in packages:
        try:
            found[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            found[name] = None
    return found


def write_result(name: str, payload: dict) -> Path:
    path = RESULTS / f"{name}.json"
    with atomic_write(path) as handle:
        json.dump(payload, handle, indent=2, default=float)
    return path
