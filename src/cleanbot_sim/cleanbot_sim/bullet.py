"""pybullet, imported once without its start-up banner (it prints its build time straight to the terminal)."""
from __future__ import annotations

from cleanbot_sim.quiet import quiet_output

with quiet_output():
    import pybullet

__all__ = ["pybullet"]
