"""The package layering (README "Layers", .importlinter): checked on the installed packages with import-linter
and grimp, and by importing the planners with the simulator made unimportable, as on a real robot."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import grimp
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("cleanbot_tools", "cleanbot_models", "cleanbot_slam", "cleanbot_coverage", "cleanbot_dirt", "cleanbot_sim")


def test_import_linter_contracts_hold():
    lint_imports = Path(sys.executable).with_name("lint-imports")
    done = subprocess.run([str(lint_imports), "--config", str(ROOT / ".importlinter"), "--no-cache"], cwd=ROOT,
                          capture_output=True, text=True, timeout=240)
    assert done.returncode == 0, f"broken import contracts:\n{done.stdout}\n{done.stderr}"


def test_packages_import_each_other_without_cycles():
    graph = grimp.build_graph(*PACKAGES)
    index = {name: k for k, name in enumerate(PACKAGES)}
    rows, cols, uses = [], [], []
    for importer in PACKAGES:
        for imported in PACKAGES:
            if importer != imported and graph.direct_import_exists(
                importer=importer, imported=imported, as_packages=True
            ):
                rows.append(index[importer])
                cols.append(index[imported])
                uses.append(f"{importer} -> {imported}")
    matrix = csr_matrix(([1] * len(rows), (rows, cols)), shape=(len(PACKAGES), len(PACKAGES)))
    count, labels = connected_components(matrix, directed=True, connection="strong")
    cycles = [[p for p in PACKAGES if labels[index[p]] == label] for label in range(count)]
    cycles = [c for c in cycles if len(c) > 1]
    assert not cycles, f"packages that import each other in a circle: {cycles} (imports: {', '.join(uses)})"


def _imports_without(blocked: list[str], modules: list[str]) -> subprocess.CompletedProcess:
    # A module set to None in sys.modules raises ImportError on import: as if it were not installed.
    code = "import sys\n" + "".join(f"sys.modules[{name!r}] = None\n" for name in blocked) + \
        "".join(f"import {module}\n" for module in modules)
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=240)


def test_planners_import_without_pybullet():
    done = _imports_without(["pybullet", "pybullet_data"], [
        "cleanbot_coverage.coverage_plan", "cleanbot_coverage.nodes.coverage_planner",
        "cleanbot_coverage.nodes.tour_solver", "cleanbot_slam.frontend", "cleanbot_slam.nodes.rgbd_frontend",
        "cleanbot_dirt.poisson_dirt_map", "cleanbot_dirt.nodes.dirt_map", "cleanbot_dirt.nodes.cleaning_planner",
        "cleanbot_dirt.nodes.localizer", "cleanbot_dirt.nodes.path_follower"])
    assert done.returncode == 0, done.stderr


# All that cleanbot_dirt may take of cleanbot_coverage: the solver layer (its cleaning tours) and the arm's
# kinematics with its joint-space timing (ch. 5's table cleaner wipes through the one IK in the tree); no coverage
# planning, no surface model.
SOLVER_LAYER = {"cleanbot_coverage", "cleanbot_coverage.tsp", "cleanbot_coverage.gtsp", "cleanbot_coverage.backends",
                "cleanbot_coverage.interruption"}
# (+ the one JointTrajectory converter, cleanbot_coverage.convert, for the table_cleaner node)
ARM_LAYER = {"cleanbot_coverage.arm_kinematics", "cleanbot_coverage.serial_chain", "cleanbot_coverage.joint_costs",
             "cleanbot_coverage.convert"}


def test_the_dirt_package_takes_only_the_solver_layer_and_the_arm_kinematics_of_coverage():
    graph = grimp.build_graph(*PACKAGES)
    taken = set()
    for module in graph.find_children("cleanbot_dirt") | graph.find_descendants("cleanbot_dirt"):
        taken |= {m for m in graph.find_upstream_modules(module) if m.split(".")[0] == "cleanbot_coverage"}
    assert "cleanbot_coverage.tsp" in taken, "the cleaning tours no longer use the solver layer: check this test"
    assert "cleanbot_coverage.arm_kinematics" in taken, "the table cleaner no longer uses the arm's IK: check this test"
    allowed = SOLVER_LAYER | ARM_LAYER
    assert taken <= allowed, f"cleanbot_dirt pulls in more of cleanbot_coverage: {sorted(taken - allowed)}"


def test_the_simulator_needs_pybullet_so_the_check_above_can_fail():
    done = _imports_without(["pybullet"], ["cleanbot_sim.world"])
    assert done.returncode != 0 and "pybullet" in done.stderr


def test_models_import_without_ros():
    models = sorted(module for module in grimp.build_graph("cleanbot_models").modules)
    done = _imports_without(["rclpy", "pybullet"], models)
    assert done.returncode == 0, done.stderr
