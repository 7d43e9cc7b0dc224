"""The workspace is laid out as `ros2 run` expects on a real ROS 2 system."""
import importlib.metadata
import os
from pathlib import Path

import pytest
from ament_index_python.packages import get_package_prefix, get_package_share_directory

from helpers import PACKAGES


@pytest.mark.parametrize("package", PACKAGES + ["tf2_msgs"])
def test_every_package_is_in_the_ament_index(package):
    prefix = Path(get_package_prefix(package))
    assert (prefix / "share" / "ament_index" / "resource_index" / "packages" / package).is_file()
    assert (Path(get_package_share_directory(package)) / "package.xml").is_file()


@pytest.mark.parametrize("package", [p for p in PACKAGES if p != "cleanbot_msgs"])
def test_every_console_script_is_an_executable_under_lib_package(package):
    scripts = [e.name for e in importlib.metadata.distribution(package).entry_points if e.group == "console_scripts"]
    assert scripts, f"{package} declares no executables"
    for name in scripts:
        path = Path(get_package_prefix(package)) / "lib" / package / name
        assert path.is_file() and os.access(path, os.X_OK), path


def test_interface_types_import_without_environment_variables():
    from cleanbot_msgs.action import PlanCoverage
    from cleanbot_msgs.msg import DirtMap, PoseGraphEdge, PoseGraphUpdate
    from cleanbot_msgs.srv import SaveTrajectory

    edge = PoseGraphEdge(kind=PoseGraphEdge.KIND_ODOMETRY, inlier_count=3)
    assert len(edge.information) == 36
    assert PoseGraphUpdate(edges=[edge]).edges[0].kind == 1
    assert DirtMap().info.resolution == 0.0
    assert SaveTrajectory.Request(path="x").path == "x"
    assert PlanCoverage.Goal(method="curvature_gtsp").method == "curvature_gtsp"
