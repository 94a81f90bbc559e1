"""Launch the cdpr_stability suite (needs a full ROS 2 Jazzy install with launch / launch_ros).

    ros2 launch cdpr_stability cdpr_stability.launch.py controller:=pd omega0:=0.8 \
        scenario:=$(ros2 pkg prefix cdpr_stability)/share/cdpr_stability/config/demo_scenario.yaml

Arguments: ``record`` (true: start the recorder), ``bag_dir``, ``namespace`` (cdpr; the shipped
params file has sections for /cdpr only: with another namespace pass a ``params_file`` whose
sections name it), ``params_file``, ``controller``, ``omega0`` and ``time_scale`` (to the plant),
``scenario`` (the player, if set). Every node logs as ``<namespace>.<node>`` (rclpy's logger name of
a node in a namespace, e.g. ``[cdpr.monitor]``). The visualizer publishes ``markers/domain`` and
``markers/live`` for RViz / Foxglove (fixed frame ``cdpr_base``).

Without launch (pip-only installs) use ``cdpr-stability up`` instead, which starts the same
nodes with the same parameters. Set ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST to stay on loopback.
"""

import os
import sys

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, SetEnvironmentVariable
from launch.conditions import IfCondition
from launch.substitutions import EnvironmentVariable, LaunchConfiguration, PythonExpression
from launch_ros.actions import Node


def generate_launch_description():
    share = get_package_share_directory("cdpr_stability")
    default_params = os.path.join(share, "config", "params.yaml")
    params = LaunchConfiguration("params_file")
    scenario = LaunchConfiguration("scenario")
    time_scale = LaunchConfiguration("time_scale")
    record = LaunchConfiguration("record")
    recording = ["'", record, "'.lower() in ('true', '1')"]
    common = {"namespace": LaunchConfiguration("namespace"), "output": "screen", "emulate_tty": True}
    return LaunchDescription([
        DeclareLaunchArgument("params_file", default_value=default_params, description="ROS params YAML"),
        DeclareLaunchArgument("controller", default_value="pid", description="pd or pid"),
        DeclareLaunchArgument("omega0", default_value="0.5", description="controller natural frequency [rad/s]"),
        DeclareLaunchArgument("time_scale", default_value="1.0", description="simulated s per wall-clock s"),
        DeclareLaunchArgument("scenario", default_value="", description="scenario YAML for the player ('' = none)"),
        DeclareLaunchArgument("bag_dir", default_value="bags/", description="recorder output directory"),
        DeclareLaunchArgument("record", default_value="true", description="start the recorder (true/false)"),
        DeclareLaunchArgument("namespace", default_value="cdpr", description="namespace of every node"),
        # Loopback-only discovery unless the user chose otherwise.
        SetEnvironmentVariable("ROS_AUTOMATIC_DISCOVERY_RANGE",
                               EnvironmentVariable("ROS_AUTOMATIC_DISCOVERY_RANGE", default_value="LOCALHOST")),
        # emulate_tty makes every node believe it writes to a terminal, so rcutils would colour its log
        # lines even when ros2 launch's own output is a pipe or a file (CI logs, `| tee`), filling them
        # with ANSI escapes: colours only if launch itself writes to a terminal, unless the user chose.
        SetEnvironmentVariable("RCUTILS_COLORIZED_OUTPUT",
                               os.environ.get("RCUTILS_COLORIZED_OUTPUT", "1" if sys.stdout.isatty() else "0")),
        Node(package="cdpr_stability", executable="recorder", name="recorder",
             parameters=[params, {"output_dir": LaunchConfiguration("bag_dir")}],
             condition=IfCondition(record), **common),
        Node(package="cdpr_stability", executable="plant", name="plant",
             parameters=[params, {"controller": LaunchConfiguration("controller"),
                                  "omega0": LaunchConfiguration("omega0"),
                                  "time_scale": time_scale}], **common),
        Node(package="cdpr_stability", executable="monitor", name="monitor", parameters=[params], **common),
        Node(package="cdpr_stability", executable="visualizer", name="visualizer", parameters=[params], **common),
        Node(package="cdpr_stability", executable="scenario_player", name="scenario_player",
             parameters=[params, {"scenario_file": scenario, "time_scale": time_scale,
                                  # the monitor (+ the recorder); the plant's state: + this player
                                  "wait_for_subscribers": PythonExpression(["2 if ", *recording, " else 1"]),
                                  "wait_for_state_subscribers": PythonExpression(["3 if ", *recording, " else 2"])}],
             condition=IfCondition(PythonExpression(["'", scenario, "' != ''"])), **common),
    ])
