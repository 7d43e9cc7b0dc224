from glob import glob

from setuptools import find_packages, setup

PACKAGE = "cleanbot_models"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        # The scenarios of config/scenarios, installed so find_scenario finds them from any working directory.
        (f"share/{PACKAGE}/scenarios", sorted(glob("../../config/scenarios/*.yaml"))),
        # The recorded maps they name (robot_map: maps/<name>.yaml), beside them as in the source tree.
        (f"share/{PACKAGE}/scenarios/maps", sorted(glob("../../config/scenarios/maps/*"))),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="cleanbot developers",
    description="robot and world models shared by every cleanbot package (no ROS runtime, no simulator)",
    license="BSD-3-Clause",
)
