"""Thesis ch. 5 on the simulated PR2: Table 5.1 (learning time, execution time and cleaning steps of the learned
greedy policy against sweeping every cell) and Fig. 5.5 (the learned effect of one wipe) for both table set-ups.

The robot is the simulator in-process (cleanbot_sim.manipulation; the table_cleaner node talks to the same
simulator over ROS): its head camera gives the views, its right arm runs the trajectories at simulated time. Each
seed draws a new paint pattern (the table's seed) and seeds the run's random choices; every seed runs the learned
policy (learning from scratch) and the sweeping baseline on the same table. The remaining paint is the simulator's
own (ground truth, for evaluation only; the cleaner never reads it).

Times: motion is simulated seconds of arm motion (the thesis's robot times); perception and planning are this
computer's seconds; execution = their sum, as the thesis's execution time includes observing. A Welch t-test at 5 %
compares the two policies' execution times and steps, as Table 5.1 does.

    .venv/bin/python benchmarks/table_cleaning.py [--seeds 10] [--first-seed 0] [--smear 0.0] [--image-noise 0.0]

Results: results/benchmarks/table_cleaning.{json,md} and table_cleaning_fig5_5.png.
"""
from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from scipy import stats

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
from common import RESULTS, machine, versions, write_result  # noqa: E402

from cleanbot_coverage.arm_kinematics import Pr2RightArm  # noqa: E402
from cleanbot_dirt.plots import draw_transition_matrix  # noqa: E402
from cleanbot_dirt.table_cleaning import (  # noqa: E402
    ArmMotionFailed,
    TableCleaningParameters,
    TableCleaningReport,
    clean_table,
    sweep_table,
)
from cleanbot_dirt.table_perception import rgb_to_lab  # noqa: E402
from cleanbot_models.pinhole import PinholeIntrinsics, frame_points  # noqa: E402
from cleanbot_models.pr2 import RIGHT_ARM_JOINTS  # noqa: E402
from cleanbot_models.scenario import Scenario, load_scenario  # noqa: E402
from cleanbot_sim.camera import CameraIntrinsics  # noqa: E402
from cleanbot_sim.manipulation import ManipulationConfig, ManipulationSimulation  # noqa: E402
from cleanbot_sim.pr2 import TrajectoryRejected  # noqa: E402
from cleanbot_sim.table_surface import PAINT  # noqa: E402
from cleanbot_tools.files import atomic_write, save_figure_png  # noqa: E402

SCENARIOS = ROOT / "config" / "scenarios"
SETUPS = (("table", 2), ("table_cloth", 3))
# The head camera at the Kinect's 640 x 480 (the sim node's default): at 320 x 240 a 1 cm speck of paint covers
# about 3 % of a 4 cm cell's pixels, under the stop rule's 0.03, and stays.
CAMERA = CameraIntrinsics.from_vertical_fov(640, 480, 45.6)
# Table 5.1 and Sec. 5.2 (mean +- standard deviation over the thesis's runs; sweeping over its 132 cells).
THESIS = {"learning_time_s": (22.8, 1.24), "execution_time_s": (93.1, 25.7), "cleaning_steps": (16.5, 7.6),
          "sweeping_time_s": (393.2, 4.3), "sweeping_steps": 132, "learning_cells": {"table": 2, "table_cloth": 4},
          "p_remove_paint": 0.93}


class SimulatedTable:
    """The in-process simulated PR2 as a TableRobot (cleanbot_dirt.table_cleaning): views from the head camera in
    the world frame (the PR2 stands at the origin, so it is the arm's frame), trajectories at simulated time."""

    def __init__(self, sim: ManipulationSimulation):
        self.sim = sim
        k = sim.config.camera
        self._intrinsics = PinholeIntrinsics(k.fx, k.fy, k.cx, k.cy)

    def observe(self) -> tuple[np.ndarray, np.ndarray]:
        rgb, depth = self.sim.render()
        optical, colours = frame_points(depth, rgb, self._intrinsics, stride=1)
        pose = self.sim.pr2.head_camera_pose()
        return optical @ pose[:3, :3].T + pose[:3, 3], colours

    def execute(self, trajectory) -> float:
        # The simulator prepends the arm's positions itself: the trajectory's first row is where the arm is.
        try:
            validated = self.sim.pr2.validate(RIGHT_ARM_JOINTS, trajectory.times_s[1:], trajectory.joints[1:])
        except TrajectoryRejected as exc:
            raise ArmMotionFailed(f"rejected: {exc}") from exc
        self.sim.pr2.start(validated, self.sim.time_s)
        started = self.sim.time_s
        while self.sim.pr2.moving:
            self.sim.step()
        return self.sim.time_s - started

    def arm_positions(self) -> np.ndarray:
        return self.sim.pr2.arm_positions()

    def paint_cells(self) -> int:
        """Ground truth, for evaluation only: the simulator's table cells that hold paint."""
        return int((self.sim.table.classes == PAINT).sum())


def table_scenario(name: str, seed: int | None, smear: float = 0.0, image_noise: float = 0.0) -> Scenario:
    """The scenario with the table's paint drawn from `seed` (None: the scenario's own, as the sim node draws it)
    and the smearing / image-noise options."""
    scenario = load_scenario(name, [SCENARIOS])
    table = scenario.table if seed is None else dataclasses.replace(scenario.table, seed=seed)
    if smear or image_noise:
        table = dataclasses.replace(table, smear_probability=smear, image_noise_std=image_noise)
    return dataclasses.replace(scenario, table=table)


def run_policy(scenario: Scenario, policy: str, classes: int, seed: int,
               parameters: TableCleaningParameters | None = None) -> tuple[TableCleaningReport, dict]:
    """One run of 'learned' (clean_table) or 'sweeping' (sweep_table) on a fresh simulator; the report and the
    ground-truth paint before and after."""
    parameters = parameters or TableCleaningParameters(classes=classes)
    sim = ManipulationSimulation(scenario, ManipulationConfig(camera=CAMERA), seed=seed)
    try:
        robot = SimulatedTable(sim)
        arm = Pr2RightArm(scenario.pr2.base_xy_yaw, scenario.pr2.torso_m)
        before = robot.paint_cells()
        started = time.perf_counter()
        runner = clean_table if policy == "learned" else sweep_table
        report = runner(robot, arm, parameters, np.random.default_rng(seed))
        truth = {"paint_cells_before": before, "paint_cells_after": robot.paint_cells(),
                 "sim_cells": int(sim.table.classes.size), "wall_s": time.perf_counter() - started}
    finally:
        sim.close()
    return report, truth


def _row(report: TableCleaningReport, truth: dict) -> dict:
    return {"cells": report.cell_count, "reachable_cells": report.reachable_cells,
            "learning_cells": report.learning_cells, "learning_time_s": report.learning_time_s,
            "execution_time_s": report.execution_time_s, "motion_time_s": report.motion_time_s,
            "perception_time_s": report.perception_time_s, "planning_time_s": report.planning_time_s,
            "cleaning_steps": report.cleaning_steps, "rounds": [len(r) for r in report.rounds],
            "converged": report.converged, "stop_reason": report.stop_reason, "arm_failures": report.arm_failures,
            "transition_estimate": None if report.transitions is None else report.transitions.estimate().tolist(),
            "class_colours_lab": None if report.class_colours_lab is None else report.class_colours_lab.tolist(),
            **truth}


def _mean_std(values) -> list[float]:
    values = np.asarray(values, float)
    return [float(values.mean()), float(values.std(ddof=1)) if len(values) > 1 else 0.0]


def summarise(runs: dict) -> dict:
    learned, sweeping = runs["learned"], runs["sweeping"]
    out = {key: _mean_std([r[key] for r in learned]) for key in
           ("learning_time_s", "execution_time_s", "motion_time_s", "cleaning_steps")}
    out["learning_cells"] = _mean_std([len(r["learning_cells"]) for r in learned])
    out["sweeping_time_s"] = _mean_std([r["execution_time_s"] for r in sweeping])
    out["sweeping_motion_s"] = _mean_std([r["motion_time_s"] for r in sweeping])
    out["sweeping_steps"] = _mean_std([r["cleaning_steps"] for r in sweeping])
    out["paint_left_learned"] = _mean_std([r["paint_cells_after"] for r in learned])
    out["paint_left_sweeping"] = _mean_std([r["paint_cells_after"] for r in sweeping])
    out["paint_left_no_more_than_sweeping"] = sum(a["paint_cells_after"] <= b["paint_cells_after"]
                                                  for a, b in zip(learned, sweeping))
    out["execution_ratio"] = out["execution_time_s"][0] / out["sweeping_time_s"][0]
    out["steps_ratio"] = out["cleaning_steps"][0] / out["sweeping_steps"][0]
    if len(learned) > 1:
        for key, other in (("execution_time_s", "execution_time_s"), ("cleaning_steps", "cleaning_steps")):
            t = stats.ttest_ind([r[key] for r in learned], [r[other] for r in sweeping], equal_var=False)
            out[f"t_test_{key}"] = {"t": float(t.statistic), "p": float(t.pvalue),
                                    "significant_at_5_percent": bool(t.pvalue < 0.05)}
    return out


def class_names(scenario: Scenario, class_colours_lab) -> list[str]:
    """For the figure only: each learned class named after the scenario's colour nearest to its mean (Lab)."""
    table = scenario.table
    named = {"paint": table.paint_color, **{f"cloth {j + 1}": c for j, c in enumerate(table.cloth_colors)}}
    lab = rgb_to_lab(np.array(list(named.values()), float) / 255.0)
    return [list(named)[int(np.argmin(np.linalg.norm(lab - np.asarray(mean), axis=1)))] for mean in class_colours_lab]


def draw_figure(matrices: dict, path: Path) -> Path:
    figure = Figure(figsize=(5.0 * len(matrices), 4.4))
    for k, (label, (estimate, names)) in enumerate(matrices.items()):
        axes = figure.add_subplot(1, len(matrices), k + 1)
        draw_transition_matrix(axes, estimate, names, label)
    figure.suptitle("Learned effect of one wipe, P-hat(after | before) (thesis Fig. 5.5)")
    figure.tight_layout()
    return save_figure_png(figure, path)


def markdown(result: dict) -> str:
    lines = ["# Table cleaning (thesis ch. 5, Table 5.1 / Fig. 5.5)", "",
             f"{result['seeds']} seeds from {result['first_seed']}; smear {result['smear']}, image noise "
             f"{result['image_noise']}; machine {result['machine']['cpu']}, commit {result['machine']['commit']}.", "",
             "| set-up | cells | learning cells | learning s | execution s | steps | sweeping s | sweeping steps | "
             "exec. ratio | steps ratio | paint left (learned / sweeping) | t-test p (exec., steps) |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for name, s in result["setups"].items():
        summary = s["summary"]
        p = [summary.get(f"t_test_{k}", {}).get("p", float("nan")) for k in ("execution_time_s", "cleaning_steps")]
        lines.append(
            f"| {name} | {s['runs']['learned'][0]['cells']} | {summary['learning_cells'][0]:.1f} "
            f"| {summary['learning_time_s'][0]:.1f} ± {summary['learning_time_s'][1]:.1f} "
            f"| {summary['execution_time_s'][0]:.1f} ± {summary['execution_time_s'][1]:.1f} "
            f"| {summary['cleaning_steps'][0]:.1f} ± {summary['cleaning_steps'][1]:.1f} "
            f"| {summary['sweeping_time_s'][0]:.1f} ± {summary['sweeping_time_s'][1]:.1f} "
            f"| {summary['sweeping_steps'][0]:.0f} | {summary['execution_ratio']:.2f} | {summary['steps_ratio']:.3f} "
            f"| {summary['paint_left_learned'][0]:.1f} / {summary['paint_left_sweeping'][0]:.1f} "
            f"| {p[0]:.2g}, {p[1]:.2g} |")
    t = THESIS
    lines += ["", f"Thesis (Table 5.1, `table`): learning {t['learning_time_s'][0]} ± {t['learning_time_s'][1]} s, "
              f"execution {t['execution_time_s'][0]} ± {t['execution_time_s'][1]} s, steps {t['cleaning_steps'][0]} "
              f"± {t['cleaning_steps'][1]}, sweeping {t['sweeping_time_s'][0]} ± {t['sweeping_time_s'][1]} s over "
              f"{t['sweeping_steps']} cells (execution ratio 0.24, steps ratio 0.125); learning cells: 2 (`table`), "
              "4 (`table_cloth`); Fig. 5.5a: paint removed with 0.93.", ""]
    for name, s in result["setups"].items():
        lines.append(f"Learned matrix, {name} (first seed; rows before, columns after: {s['class_names']}): "
                     f"{np.round(s['matrix'], 3).tolist()}")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--first-seed", type=int, default=0)
    parser.add_argument("--smear", type=float, default=0.0, help="the table's smear_probability")
    parser.add_argument("--image-noise", type=float, default=0.0, help="the table's image_noise_std (0..255)")
    parser.add_argument("--setups", nargs="+", default=[name for name, _ in SETUPS])
    parser.add_argument("--name", default="table_cleaning", help="results/benchmarks/<name>.{json,md,png}")
    args = parser.parse_args(argv)
    from tqdm import tqdm
    result = {"machine": machine(), "versions": versions("numpy", "scikit-learn", "pybullet", "pin"),
              "seeds": args.seeds, "first_seed": args.first_seed, "smear": args.smear,
              "image_noise": args.image_noise, "thesis": THESIS, "setups": {}}
    matrices = {}
    for name, classes in SETUPS:
        if name not in args.setups:
            continue
        runs = {"learned": [], "sweeping": []}
        for seed in tqdm(range(args.first_seed, args.first_seed + args.seeds), desc=name, file=sys.stderr):
            scenario = table_scenario(name, seed, args.smear, args.image_noise)
            for policy in runs:
                runs[policy].append(_row(*run_policy(scenario, policy, classes, seed)))
        matrix = runs["learned"][0]["transition_estimate"]
        result["setups"][name] = {"classes": classes, "runs": runs, "summary": summarise(runs), "matrix": matrix}
        names = class_names(table_scenario(name, args.first_seed), runs["learned"][0]["class_colours_lab"])
        result["setups"][name]["class_names"] = names
        learned_on = len(runs["learned"][0]["learning_cells"])
        matrices[f"{name} (K = {classes}, seed {args.first_seed}, {learned_on} learning cells)"] = (np.array(matrix),
                                                                                               names)
        print(f"{name}: {result['setups'][name]['summary']}", file=sys.stderr)
    path = write_result(args.name, result)
    with atomic_write(RESULTS / f"{args.name}.md") as handle:
        handle.write(markdown(result))
    draw_figure(matrices, RESULTS / f"{args.name}_fig5_5.png")
    print((RESULTS / f"{args.name}.md").read_text())
    print(f"written: {path}, {RESULTS / (args.name + '.md')}, {RESULTS / (args.name + '_fig5_5.png')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
