"""ament_python package residual_estimator_ros (installed editable into .venv by `make`)."""

import glob
import os

from setuptools import find_packages, setup

PACKAGE = "residual_estimator_ros"


def _tree(src: str, dest_root: str) -> list[tuple[str, list[str]]]:
    """data_files entries that reproduce the folder ``src`` under ``dest_root``."""
    entries: dict[str, list[str]] = {}
    for path in sorted(glob.glob(os.path.join(src, "**", "*"), recursive=True)):
        if os.path.isfile(path):
            rel_dir = os.path.dirname(os.path.relpath(path, src))
            entries.setdefault(os.path.join(dest_root, rel_dir), []).append(path)
    return sorted(entries.items())


# One executable per ROS node (ROS convention), plus the `rgf` tool.
NODES = ["testcell", "window", "estimator", "rtmodel", "recorder", "player", "liveview"]

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(include=[PACKAGE, PACKAGE + ".*"]),
    python_requires="==3.11.*",
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
        ("share/" + PACKAGE, ["package.xml"]),
        *_tree("config", "share/" + PACKAGE + "/config"),
    ],
    install_requires=[],  # pinned in requirements/*.txt; pip resolves nothing at install time
    zip_safe=False,
    maintainer="residual_estimator developers",
    description="On-line residual gas estimation for engine test cells (SAE 2008-01-0093) on ROS 2 Jazzy",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "rgf = residual_estimator_ros.cli:main",
            *[f"rgf_{n} = residual_estimator_ros.nodes.{n}_node:main" for n in NODES],
        ],
    },
)
