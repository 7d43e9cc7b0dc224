from setuptools import find_packages, setup

PACKAGE = "cleanbot_tools"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml", "../../config/fastdds_large_data.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="cleanbot developers",
    description="cleanbot command line, node entry-point helper and test harness",
    license="BSD-3-Clause",
    entry_points={
        "console_scripts": [
            "cleanbot = cleanbot_tools.cli:main",
        ],
    },
)
