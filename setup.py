"""ament_python package: `colcon build` installs executables under lib/rpr_flex_ros/ (for
`ros2 run`), and `pip install -e .` gives the same entry points in a plain venv.

The compiled kernel, every *.c of rpr_flex_ros/model/kernel/ behind kernel.h (plain C99, no
Python API, loaded with ctypes), is built as the shared object
rpr_flex_ros/model/_kernel<EXT_SUFFIX>: in place by `pip install -e .` (`make setup`), into
site-packages by `pip install .` and colcon. Flags: portable baseline (no -march=native), no
-ffast-math and no FP contraction (FMA), so the results do not depend on the CPU model's
instruction set; hidden visibility, so only the functions kernel.h marks RPR_API are
exported."""
from glob import glob

from setuptools import Extension, find_packages, setup

PACKAGE = "rpr_flex_ros"

KERNEL = Extension(
    f"{PACKAGE}.model._kernel",
    sources=sorted(glob(f"{PACKAGE}/model/kernel/*.c")),
    depends=[f"{PACKAGE}/model/kernel/kernel.h"],
    extra_compile_args=["-std=c99", "-O3", "-fno-fast-math", "-ffp-contract=off",
                        "-fno-strict-aliasing", "-fvisibility=hidden", "-Wall", "-Wextra"],
    libraries=["m"],
)

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*", "benchmarks"]),
    ext_modules=[KERNEL],
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/msg_config", glob("msg_config/*.yaml") + glob("msg_config/*.xml")),
        (f"share/{PACKAGE}/msg_config/manipulators", glob("msg_config/manipulators/*.yaml")),
        (f"share/{PACKAGE}/msg_config/studies", glob("msg_config/studies/*.yaml")),
        (f"share/{PACKAGE}/launch", glob("launch/*.launch.py")),
        (f"share/{PACKAGE}/rviz", glob("rviz/*.rviz")),
        (f"share/{PACKAGE}/foxglove", glob("foxglove/*.json")),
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
            "simulator_node = rpr_flex_ros.nodes.start:simulator",
            "trajectory_node = rpr_flex_ros.nodes.start:trajectory",
            "recorder_node = rpr_flex_ros.nodes.start:recorder",
            "controller_node = rpr_flex_ros.nodes.start:controller",
        ],
        # controller plugins (control.plugin), found by name like pluginlib; a third-party
        # package registers its own in this group
        "rpr_flex_ros.controllers": [
            "pd = rpr_flex_ros.control.laws:Pd",
            "tip = rpr_flex_ros.control.laws:Tip",
        ],
    },
)
