"""The dirt actuator of thesis Eq. 7.4: what the cleaning unit removes from the cells it newly passes over (no ROS
here). The simulator's ground truth draws its dirt removal from it, and the ch. 7 joint filter its particles' dirt,
so both mean the same p_clean and the same pass.

Every speck the unit passes over is sucked in with probability p_clean (a Bernoulli event), so a cell's reduction
is binomial with p_clean over the specks passed. A simulation or filter step covers only a sliver F of a cell (the
covered_fraction of cleanbot_models.cleaning_unit), and within one pass of the unit a speck must be offered once,
not again a few millimetres later: each cell remembers the fraction passed in the current pass and the specks left
behind by it. The specks in the newly covered sliver are the not yet passed ones in proportion of the area not yet
passed (dirt is uniform inside a cell, as the thesis assumes), and p_clean of those are removed. A full pass over a
cell so removes Binom(d, p_clean), Eq. 7.4's law for F = 1, however finely the motion is stepped.
"""
from __future__ import annotations

import numpy as np


def pass_over(dirt, passed_specks, passed_fraction, fraction, p_clean: float, rng: np.random.Generator):
    """One step of the unit over cells (any array shape, element-wise): dirt (specks in the cell), passed_specks
    and passed_fraction (of the current pass), fraction (F of the cell newly covered in this step).
    Returns (removed, dirt after, passed_specks after, passed_fraction after)."""
    dirt = np.asarray(dirt, np.int64)
    passed_specks = np.asarray(passed_specks, np.int64)
    passed_fraction = np.asarray(passed_fraction, float)
    remaining_area = np.clip(1.0 - passed_fraction, 1e-9, None)
    exposed = rng.binomial(dirt - passed_specks, np.clip(np.asarray(fraction, float) / remaining_area, 0.0, 1.0))
    removed = rng.binomial(exposed, p_clean)
    return (removed, dirt - removed, passed_specks + exposed - removed,
            np.clip(passed_fraction + fraction, 0.0, 1.0))
