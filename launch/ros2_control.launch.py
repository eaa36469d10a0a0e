"""The suite on a ros2_control arm (ros2 launch arm_selforg ros2_control.launch.py).

Starts ``ros2_control_node`` with urdf/arm.urdf's ``<ros2_control>`` block (default hardware:
``mock_components/GenericSystem``, which mirrors the velocity commands into the states, so this
runs on any ROS install with ros2_control) and config/ros2_controllers.yaml, the spawners of
``joint_state_broadcaster`` and ``forward_velocity_controller`` (a forward_command_controller on
the joints' velocity interfaces), robot_state_publisher, and the suite in external mode
(``config`` over ``overlay``, default config/ed.yaml with config/external.yaml). For a real arm
swap the URDF's <hardware> plugin for the arm's own. Every long-running node is required: when
one exits the launch shuts down (the spawners exit once their controller is loaded).
"""
import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, Shutdown
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def required():
    """on_exit of a node the others need: its exit shuts the launch down (no orphans)."""
    return Shutdown(reason='a required node exited')


def generate_launch_description():
    share = get_package_share_directory('arm_selforg')
    with open(os.path.join(share, 'urdf', 'arm.urdf'), encoding='utf-8') as fh:
        robot_description = {'robot_description': fh.read()}
    controllers = os.path.join(share, 'config', 'ros2_controllers.yaml')
    config = LaunchConfiguration('config')
    overlay = LaunchConfiguration('overlay')
    suite = [config, overlay]
    return LaunchDescription([
        DeclareLaunchArgument('config', default_value=os.path.join(share, 'config', 'ed.yaml'),
                              description='the preset (config/ed.yaml, tp.yaml, ...)'),
        DeclareLaunchArgument('overlay',
                              default_value=os.path.join(share, 'config', 'external.yaml'),
                              description='the external-arm overlay loaded after config'),
        Node(package='controller_manager', executable='ros2_control_node',
             parameters=[robot_description, controllers], output='screen', on_exit=required()),
        Node(package='controller_manager', executable='spawner',
             arguments=['joint_state_broadcaster'], output='screen'),
        Node(package='controller_manager', executable='spawner',
             arguments=['forward_velocity_controller'], output='screen'),
        Node(package='robot_state_publisher', executable='robot_state_publisher',
             parameters=[robot_description], output='screen', on_exit=required()),
        Node(package='arm_selforg', executable='controller', name='controller',
             parameters=suite, output='screen', on_exit=required()),
        Node(package='arm_selforg', executable='targets', name='targets',
             parameters=suite, output='screen', on_exit=required()),
        Node(package='arm_selforg', executable='metrics', name='metrics',
             parameters=suite, output='screen', on_exit=required()),
    ])
