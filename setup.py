"""cdpr_stability: ament_python package, installable with pip or colcon.

`ros2 run cdpr_stability EXE` runs ``<prefix>/lib/cdpr_stability/EXE``. colcon puts console
scripts there (setup.cfg); pip ignores setup.cfg, so the same executables also ship as small
wrappers under ``lib/cdpr_stability`` through data_files (see ``resource/ros2run``).
"""

from pathlib import Path

from setuptools import find_packages, setup

from cdpr_stability import __version__  # read from package.xml

PACKAGE = "cdpr_stability"

# executable name -> module whose main() it runs; resource/ros2run/<name> wraps each one.
EXECUTABLES = {
    "cdpr-stability": "cdpr_stability.cli.main",
    "plant": "cdpr_stability.nodes.plant",
    "monitor": "cdpr_stability.nodes.monitor",
    "recorder": "cdpr_stability.nodes.recorder",
    "scenario_player": "cdpr_stability.nodes.scenario_player",
    "replay": "cdpr_stability.nodes.replay",
    "visualizer": "cdpr_stability.nodes.visualizer",
}

here = Path(__file__).parent
wrappers = sorted(str(p.relative_to(here)) for p in (here / "resource" / "ros2run").iterdir())
config_files = sorted(str(p.relative_to(here)) for p in (here / "config").glob("*"))
launch_files = sorted(str(p.relative_to(here)) for p in (here / "launch").glob("*"))

setup(
    name=PACKAGE,
    version=__version__,
    packages=find_packages(include=[PACKAGE, f"{PACKAGE}.*"]),
    python_requires=">=3.11",
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", config_files),
        (f"share/{PACKAGE}/launch", launch_files),
        (f"lib/{PACKAGE}", wrappers),
    ],
    zip_safe=False,
    maintainer="cdpr_stability developers",
    description="Online stability-domain monitor for a 3-cable planar CDPR (ROS 2 Jazzy).",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [f"{name} = {module}:main" for name, module in EXECUTABLES.items()],
    },
)
