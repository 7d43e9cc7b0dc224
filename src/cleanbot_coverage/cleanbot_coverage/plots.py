"""Coverage plots as PNG files: the joints' displacement along coverage paths (thesis Fig. 4.4).

Built on matplotlib's Agg canvas directly (no pyplot: no display, no global figure state), written atomically.
"""
from __future__ import annotations

from pathlib import Path

from matplotlib.figure import Figure

from cleanbot_coverage.joint_profile import JointProfile
from cleanbot_tools.files import save_figure_png

PANEL_SIZE_IN = (4.2, 3.6)
DPI = 100


def plot_joint_displacement(path: str | Path, profiles: dict[str, JointProfile], title: str = "") -> Path:
    """One panel per labelled profile, side by side on one y scale: each joint's displacement summed along the
    path (Eq. 4.1 per leg) over the leg index, as in Fig. 4.4; the legend gives each joint's total."""
    if not profiles:
        raise ValueError("no profile to plot")
    figure = Figure(figsize=(PANEL_SIZE_IN[0] * len(profiles), PANEL_SIZE_IN[1]))
    axes = figure.subplots(1, len(profiles), sharey=True, squeeze=False)[0]
    for panel, (label, profile) in zip(axes, profiles.items()):
        curves = profile.cumulative_displacement()
        for j, name in enumerate(profile.joint_names):
            short = name.removeprefix("r_").removesuffix("_joint")
            panel.plot(curves[:, j], linewidth=1.2, label=f"q{j + 1} {short}: {curves[-1, j]:.1f}")
        panel.set_title(f"{label}: {curves[-1].sum():.1f} rad", fontsize="medium")
        panel.set_xlabel("leg along the path")
        panel.grid(True, linewidth=0.3)
        panel.legend(loc="upper left", fontsize="x-small")
    axes[0].set_ylabel("displacement so far [rad]")
    if title:
        figure.suptitle(title, fontsize="medium")
    figure.tight_layout()
    return save_figure_png(figure, path, DPI)
