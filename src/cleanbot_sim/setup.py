from setuptools import find_packages, setup

PACKAGE = "cleanbot_sim"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="cleanbot developers",
    description="pybullet simulator for the vacuum robot and the PR2",
    license="BSD-3-Clause",
    entry_points={
        "console_scripts": [
            "sim = cleanbot_sim.nodes.sim:main",
            "record_tum_bag = cleanbot_sim.record:main",
            "scan_object = cleanbot_sim.object_scanner:main",
            "dirt_spots = cleanbot_sim.nodes.dirt_spots:main",
        ],
    },
)
