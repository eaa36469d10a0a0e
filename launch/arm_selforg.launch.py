"""Launch the arm_selforg suite on a normal ROS 2 install (ros2 launch arm_selforg
arm_selforg.launch.py config:=/path/to.yaml).

The controller owns /clock (publish_clock, default true), so every other node runs on sim time.
With ``mock_driver:=true`` a mock_arm_driver is started too, with ``mujoco_driver:=true`` the
MuJoCo arm mujoco_arm_driver (for a YAML with ``arm_interface: external``).
robot_state_publisher draws the arm from joint_states and urdf/arm.urdf. Where launch is not
installed (PyPI wheels), ``arm_selforg up`` does the same.
"""
import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def generate_launch_description():
    share = get_package_share_directory('arm_selforg')
    with open(os.path.join(share, 'urdf', 'arm.urdf'), encoding='utf-8') as fh:
        robot_description = fh.read()
    config = LaunchConfiguration('config')
    sim_time = LaunchConfiguration('use_sim_time')
    return LaunchDescription([
        DeclareLaunchArgument('config', default_value=os.path.join(share, 'config', 'ed.yaml'),
                              description='ROS 2 parameter YAML (config/ed.yaml, tp.yaml, ...)'),
        DeclareLaunchArgument('use_sim_time', default_value='true',
                              description='false when the controller does not publish /clock'),
        DeclareLaunchArgument('mock_driver', default_value='false',
                              description='start mock_arm_driver (arm_interface: external)'),
        DeclareLaunchArgument('mujoco_driver', default_value='false',
                              description='start mujoco_arm_driver (arm_interface: external)'),
        Node(package='arm_selforg', executable='controller', name='controller',
             parameters=[config], output='screen'),
        Node(package='arm_selforg', executable='targets', name='targets',
             parameters=[config, {'use_sim_time': sim_time}], output='screen'),
        Node(package='arm_selforg', executable='metrics', name='metrics',
             parameters=[config, {'use_sim_time': sim_time}], output='screen'),
        Node(package='arm_selforg', executable='mock_arm_driver', name='mock_arm_driver',
             parameters=[config, {'use_sim_time': sim_time}], output='screen',
             condition=IfCondition(LaunchConfiguration('mock_driver'))),
        Node(package='arm_selforg', executable='mujoco_arm_driver', name='mujoco_arm_driver',
             parameters=[config, {'use_sim_time': sim_time}], output='screen',
             condition=IfCondition(LaunchConfiguration('mujoco_driver'))),
        Node(package='robot_state_publisher', executable='robot_state_publisher',
             parameters=[{'robot_description': robot_description,
                          'use_sim_time': sim_time}], output='screen'),
    ])
