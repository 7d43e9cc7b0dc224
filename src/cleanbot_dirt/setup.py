from setuptools import find_packages, setup

PACKAGE = "cleanbot_dirt"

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
    description="Poisson dirt maps, cleaning-unit and dirt-sensor models",
    license="BSD-3-Clause",
    entry_points={
        "console_scripts": [
            "dirt_map = cleanbot_dirt.nodes.dirt_map:main",
            "localizer = cleanbot_dirt.nodes.localizer:main",
            "replanning_localizer = cleanbot_dirt.nodes.replanning_localizer:main",
            "path_follower = cleanbot_dirt.nodes.path_follower:main",
            "cleaning_planner = cleanbot_dirt.nodes.cleaning_planner:main",
            "cleaning_days = cleanbot_dirt.nodes.cleaning_days:main",
            "table_cleaner = cleanbot_dirt.nodes.table_cleaner:main",
            "clean_table_client = cleanbot_dirt.nodes.clean_table_client:main",
        ],
    },
)
