from setuptools import find_packages, setup

PACKAGE = "cleanbot_slam"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml", "../../config/tum_cameras.yaml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="cleanbot developers",
    description="RGB-D SLAM frontend, pose-graph backend, maps and evaluation",
    license="BSD-3-Clause",
    entry_points={
        "console_scripts": [
            "graph_backend = cleanbot_slam.nodes.graph_backend:main",
            "rgbd_frontend = cleanbot_slam.nodes.rgbd_frontend:main",
            "bag_player = cleanbot_slam.nodes.bag_player:main",
            "evaluate_sequence = cleanbot_slam.evaluate_sequence:main",
            "map_builder = cleanbot_slam.nodes.map_builder:main",
        ],
    },
)
