"""ament_python package: `colcon build` installs executables under lib/rpr_flex_ros/ (for
`ros2 run`), and `pip install -e .` gives the same entry points in a plain venv."""
from glob import glob

from setuptools import find_packages, setup

PACKAGE = "rpr_flex_ros"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*", "benchmarks"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/msg_config", glob("msg_config/*.yaml") + glob("msg_config/*.xml")),
        (f"share/{PACKAGE}/msg_config/manipulators", glob("msg_config/manipulators/*.yaml")),
        (f"share/{PACKAGE}/msg_config/studies", glob("msg_config/studies/*.yaml")),
        (f"share/{PACKAGE}/launch", glob("launch/*.launch.py")),
    ],
    install_requires=["setuptools"],
    zip_safe=False,
    maintainer="rpr_flex_ros developers",
    maintainer_email="dev@rpr-flex.invalid",
    description="Flexible-link 1/2/3-RPR planar manipulators: DAE simulation, ROS 2 nodes, MCAP analysis",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "rpr-flex = rpr_flex_ros.cli:main",
            "simulator_node = rpr_flex_ros.nodes.simulator:main",
            "trajectory_node = rpr_flex_ros.nodes.trajectory:main",
            "recorder_node = rpr_flex_ros.nodes.recorder:main",
        ],
    },
)
