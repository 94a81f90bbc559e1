"""Launch the cdpr_stability suite (needs a full ROS 2 Jazzy install with launch / launch_ros).

    ros2 launch cdpr_stability cdpr_stability.launch.py controller:=pd omega0:=0.8 \
        scenario:=$(ros2 pkg prefix cdpr_stability)/share/cdpr_stability/config/demo_scenario.yaml

Without launch (pip-only installs) use ``cdpr-stability up`` instead, which starts the same
nodes with the same parameters. Set ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST to stay on loopback.
"""

import os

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
    common = {"namespace": "cdpr", "output": "screen", "emulate_tty": True}
    return LaunchDescription([
        DeclareLaunchArgument("params_file", default_value=default_params, description="ROS params YAML"),
        DeclareLaunchArgument("controller", default_value="pid", description="pd or pid"),
        DeclareLaunchArgument("omega0", default_value="0.5", description="controller natural frequency [rad/s]"),
        DeclareLaunchArgument("time_scale", default_value="1.0", description="simulated s per wall-clock s"),
        DeclareLaunchArgument("scenario", default_value="", description="scenario YAML for the player ('' = none)"),
        DeclareLaunchArgument("bag_dir", default_value="bags/", description="recorder output directory"),
        # Loopback-only discovery unless the user chose otherwise.
        SetEnvironmentVariable("ROS_AUTOMATIC_DISCOVERY_RANGE",
                               EnvironmentVariable("ROS_AUTOMATIC_DISCOVERY_RANGE", default_value="LOCALHOST")),
        Node(package="cdpr_stability", executable="recorder", name="recorder",
             parameters=[params, {"output_dir": LaunchConfiguration("bag_dir")}], **common),
        Node(package="cdpr_stability", executable="plant", name="plant",
             parameters=[params, {"controller": LaunchConfiguration("controller"),
                                  "omega0": LaunchConfiguration("omega0"),
                                  "time_scale": time_scale}], **common),
        Node(package="cdpr_stability", executable="monitor", name="monitor", parameters=[params], **common),
        Node(package="cdpr_stability", executable="scenario_player", name="scenario_player",
             parameters=[params, {"scenario_file": scenario, "time_scale": time_scale,
                                  "wait_for_subscribers": 2, "wait_for_state_subscribers": 3}],
             condition=IfCondition(PythonExpression(["'", scenario, "' != ''"])), **common),
    ])
