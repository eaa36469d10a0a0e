"""The suite on a ros2_control arm (ros2 launch arm_selforg ros2_control.launch.py).

arm_selforg.launch.py with other defaults: ``overlay:=external.yaml`` and
``ros2_control:=true``, so it starts ``ros2_control_node`` with urdf/arm.urdf's
``<ros2_control>`` block (default hardware: ``mock_components/GenericSystem``, which mirrors
the velocity commands into the states, so this runs on any ROS install with ros2_control) and
config/ros2_controllers.yaml, the spawners of ``joint_state_broadcaster`` and
``forward_velocity_controller`` (a forward_command_controller on the joints' velocity
interfaces), robot_state_publisher, and the suite in external mode (default config ed.yaml).
Every argument (config, overlay, arm_driver, ros2_control, robot_state_publisher,
use_sim_time, namespace) means what it means there (arm_selforg/graph/launching.py:
ARGUMENTS). For a real arm swap the URDF's <hardware> plugin for the arm's own. Every
long-running node is required: when one exits the launch shuts down (the spawners exit once
their controller is loaded).
"""
import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, IncludeLaunchDescription
from launch.launch_description_sources import PythonLaunchDescriptionSource
from launch.substitutions import LaunchConfiguration

from arm_selforg.graph import launching


def generate_launch_description():
    suite = os.path.join(get_package_share_directory('arm_selforg'), 'launch',
                         'arm_selforg.launch.py')
    values = launching.defaults(**launching.ROS2_CONTROL_DEFAULTS)
    return LaunchDescription(
        [DeclareLaunchArgument(k, default_value=values[k], description=d)
         for k, (_, d) in launching.ARGUMENTS.items()] +
        [IncludeLaunchDescription(PythonLaunchDescriptionSource(suite), launch_arguments=[
            (k, LaunchConfiguration(k)) for k in launching.ARGUMENTS])])
