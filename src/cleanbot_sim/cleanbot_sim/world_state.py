"""The vacuum robot's world carried from one run of the simulator to the next (no ROS here).

A real floor does not start clean each morning, and a real robot's clock does not restart: the dirt a robot
finds today arrived since it last cleaned there, yesterday. Learning a dirt map over several runs (Eq. 6.6 sums
over samples whose intervals reach back to the previous cleaning, thesis Sec. 6.1.3) needs the same of the
simulator. So a run can end by saving its world (simulated time, the dirt on every cell, when each cell was last
cleaned, the random generator's state) and the next run can resume it: its clock goes on from the saved time plus
the time between the runs, during which the floor gets dirty by Eq. 6.1; the robot starts again at the scenario's
start pose (not its dock), odometry at zero. A chain of runs from the same seed is deterministic.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from cleanbot_sim.vacuum import VacuumSimulation
from cleanbot_tools.files import atomic_write

FORMAT = 1


def save_world_state(sim: VacuumSimulation, path: str | Path) -> None:
    """Write the world's state as .npz, atomically."""
    with atomic_write(path, "wb") as handle:
        np.savez(handle, format=FORMAT, scenario=sim.scenario.name, time_s=sim.time_s, seed=sim.seed,
                 dirt=sim.floor_dirt(), last_cleaned_s=sim.dirt.last_cleaned_s,
                 rng_state=json.dumps(sim.rng.bit_generator.state))


def resume_world_state(sim: VacuumSimulation, path: str | Path, after_s: float) -> str:
    """Continue the world saved at path, after_s simulated seconds later; returns a line for the log.
    A file of another scenario or grid, or one that cannot be read, is a ValueError that says which."""
    if not np.isfinite(after_s) or after_s < 0:
        raise ValueError(f"the time between runs must be a non-negative number of seconds, got {after_s}")
    try:
        with np.load(path) as data:
            state = {key: data[key] for key in data.files}
    except Exception as exc:   # numpy raises OSError, ValueError, EOFError or zipfile errors for a bad file
        raise ValueError(f"world state file '{path}' cannot be read: {type(exc).__name__}: {exc}") from None
    missing = {"format", "scenario", "time_s", "dirt", "last_cleaned_s", "rng_state"} - set(state)
    if missing:
        raise ValueError(f"world state file '{path}' lacks {sorted(missing)}")
    if int(state["format"]) != FORMAT:
        raise ValueError(f"world state file '{path}' has format {int(state['format'])}, this simulator reads {FORMAT}")
    if str(state["scenario"]) != sim.scenario.name:
        raise ValueError(f"world state file '{path}' is of scenario '{state['scenario']}', not "
                         f"'{sim.scenario.name}'")
    if state["dirt"].shape != sim.dirt.grid.shape or state["last_cleaned_s"].shape != sim.dirt.grid.shape:
        raise ValueError(f"world state file '{path}' has a dirt grid of {state['dirt'].shape}, the scenario "
                         f"{sim.dirt.grid.shape}")
    saved_s = float(state["time_s"])
    sim.reset()
    sim.rng.bit_generator.state = json.loads(str(state["rng_state"]))
    sim.dirt.rng = sim.rng
    sim.dirt.dirt = state["dirt"].astype(np.int64)
    sim.dirt.last_cleaned_s = state["last_cleaned_s"].astype(float)
    sim.time_s = saved_s + after_s
    sim.dirt.polluted_s[:] = saved_s    # saved settled; Eq. 6.1 over the time between the runs
    added = sim.dirt.settle(sim.time_s)
    return (f"resumed the world of '{path}' saved at {saved_s:.1f} s, {after_s:g} s later: the clock starts at "
            f"{sim.time_s:.1f} s, {added} specks arrived meanwhile, {int(sim.dirt.dirt.sum())} on the floor")
