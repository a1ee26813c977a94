"""nurbs_cnc: an ament_python package that also installs with plain pip (see README)."""
import runpy
from glob import glob
from pathlib import Path

from setuptools import find_packages, setup

PACKAGE = "nurbs_cnc"

# ROS executables (lib/nurbs_cnc/<name>, found by `ros2 run nurbs_cnc <name>`); the nurbs-cnc CLI
# goes to bin/. Each node is a thin rclpy wrapper in nurbs_cnc/ros/nodes. The list is declared
# once, in a standard-library-only module read here without importing the package.
EXECUTABLES = runpy.run_path(str(Path(__file__).parent / PACKAGE / "ros" / "executables.py"))["EXECUTABLES"]

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(include=[PACKAGE, f"{PACKAGE}.*"]),
    package_data={f"{PACKAGE}.examples": ["data/*.json"]},  # the committed fits of the examples
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", glob("config/*.xml") + glob("config/*.yaml")),
        (f"share/{PACKAGE}/config/machines", glob("config/machines/*.yaml")),
        (f"share/{PACKAGE}/config/params", glob("config/params/*.yaml")),
        (f"share/{PACKAGE}/config/foxglove", glob("config/foxglove/*.json")),
    ],
    python_requires=">=3.10",
    # Ranges here; exact versions in config/constraints.txt (what `make setup` installs).
    install_requires=[
        "numpy>=1.26",
        "scipy>=1.11",
        "pyyaml>=6.0",
        "mcap>=1.1",
        "mcap-ros2-support>=0.5",
        "zstandard>=0.22",
        "lz4>=4.0",
        "psutil>=5.9",
    ],
    extras_require={
        # On a stock ROS install rclpy and the messages come from the distribution instead.
        "ros": ["ros-jazzy-rclpy[fastrtps]==7.1.6", "ros-jazzy-common-interfaces==5.3.6"],
        "plot": ["matplotlib>=3.8"],
        "test": [
            "pytest>=8",
            "pytest-timeout>=2.3",
            "geomdl>=5.3",
            "rosbags>=0.10",
            "toppra>=0.6",
            "ruckig>=0.12",
            "control>=0.10",
            # the package built as a ROS user builds it, and its URDF read by ROS's own parser
            "colcon-core>=0.17",
            "colcon-ros>=0.5",
            "colcon-python-setup-py>=0.2.8",
            "urdfdom-py>=1.2",
        ],
    },
    zip_safe=True,
    maintainer="nurbs_cnc developers",
    maintainer_email="nurbs-cnc@example.com",
    description="Simulated 5-axis CNC as a ROS 2 node graph (NURBS toolpaths, feed scheduling, servo loops)",
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={
        "console_scripts": ["nurbs-cnc = nurbs_cnc.cli.main:main"]
        + [f"{e.name} = {e.entry_point}" for e in EXECUTABLES],
    },
)
