from setuptools import find_packages, setup

PACKAGE = "cleanbot_coverage"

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
    description="Surface coverage planning and the TSP/GTSP solver layer",
    license="BSD-3-Clause",
    entry_points={
        "console_scripts": [
            "tour_solver = cleanbot_coverage.nodes.tour_solver:main",
            "coverage_planner = cleanbot_coverage.nodes.coverage_planner:main",
            "compare_coverage_methods = cleanbot_coverage.compare_methods:main",
        ],
    },
)
