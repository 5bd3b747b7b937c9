"""ros2 launch snare_ros pipeline.launch.py: the simulator, the segmenter and the grounder.

The pip-only stand-in is `launch_pipeline` (snare_ros/launcher.py), which starts the same executables
with the same parameter files.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, SetEnvironmentVariable
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def generate_launch_description() -> LaunchDescription:
    config = os.path.join(get_package_share_directory("snare_ros"), "config")
    scene = LaunchConfiguration("scene_file")
    namespace = LaunchConfiguration("namespace")
    return LaunchDescription([
        DeclareLaunchArgument("scene_file", default_value=os.path.join(config, "scenes", "two_blocks.json"),
                              description="JSON scene for the simulated table"),
        DeclareLaunchArgument("namespace", default_value="",
                              description="namespace of every node (launch_pipeline's --namespace), e.g. robot1"),
        SetEnvironmentVariable("FASTRTPS_DEFAULT_PROFILES_FILE", os.path.join(config, "fastdds.xml")),
        Node(package="snare_ros", executable="sim", output="screen", namespace=namespace,
             parameters=[os.path.join(config, "sim.yaml"), {"scene_file": scene}]),
        Node(package="snare_ros", executable="segmenter", output="screen", namespace=namespace,
             parameters=[os.path.join(config, "segmenter.yaml")]),
        Node(package="snare_ros", executable="grounder", output="screen", namespace=namespace,
             parameters=[os.path.join(config, "grounder.yaml")]),
    ])
