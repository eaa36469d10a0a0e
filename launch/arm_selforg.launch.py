"""Launch the arm_selforg suite on a normal ROS 2 install:

    ros2 launch arm_selforg arm_selforg.launch.py                      # ED, simulated arm
    ros2 launch arm_selforg arm_selforg.launch.py config:=tp.yaml overlay:=external.yaml \
        arm_driver:=mock                                               # preset + overlay

``config`` and ``overlay``: parameter files, each one or more (comma-separated; a bare name is
one of the package's config files, ./NAME a local one), loaded in that order, as
``arm_selforg up --config A --config B``. ``arm_driver`` (none, mock, mujoco; empty: what the
files say) starts an arm driver, ``robot_state_publisher`` (true/false) the node that draws the
arm from urdf/arm.urdf (skipped with a note where it is not installed). Every node runs on the
suite's one time base (/clock when the controller publishes it). What starts is computed by
arm_selforg/graph/launching.py (without ROS, tested); this file only turns it into launch
actions. Every node is required: when one exits, the launch shuts the others down.
`ros2 launch arm_selforg arm_selforg.launch.py -s` lists the arguments.
"""
from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, LogInfo, OpaqueFunction, Shutdown
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from arm_selforg.graph import launching

ARGUMENTS = {
    'config': ('ed.yaml', 'parameter file(s), comma-separated: a preset (ed.yaml, tp.yaml, '
               'at.yaml, dt.yaml) or your own'),
    'overlay': ('', 'parameter file(s) loaded after config, e.g. external.yaml or mujoco.yaml'),
    'arm_driver': ('', 'none, mock or mujoco (empty: the files\' arm_driver, default none)'),
    'robot_state_publisher': ('true', 'start robot_state_publisher with urdf/arm.urdf'),
    'use_sim_time': ('', 'empty: /clock exactly when the controller publishes it '
                     '(publish_clock); true/false: checked against that'),
}


def _suite(context):
    args = {k: LaunchConfiguration(k).perform(context) for k in ARGUMENTS}
    try:
        plan = launching.plan(**args, share=get_package_share_directory('arm_selforg'))
    except launching.ParameterError as exc:
        raise RuntimeError(f'arm_selforg.launch.py: {exc}') from None   # nothing started
    actions = [LogInfo(msg=f'arm_selforg: parameter files {", ".join(plan.files)}')]
    actions += [LogInfo(msg=f'arm_selforg: {note}') for note in plan.notes]
    for node in plan.nodes:
        actions.append(Node(package=node.package, executable=node.executable, name=node.name,
                            parameters=list(node.parameters), output='screen',
                            on_exit=Shutdown(reason=f'{node.name} exited')))
    return actions


def generate_launch_description():
    return LaunchDescription(
        [DeclareLaunchArgument(k, default_value=v, description=d)
         for k, (v, d) in ARGUMENTS.items()] + [OpaqueFunction(function=_suite)])
