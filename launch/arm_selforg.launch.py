"""Launch the arm_selforg suite on a normal ROS 2 install:

    ros2 launch arm_selforg arm_selforg.launch.py                      # ED, simulated arm
    ros2 launch arm_selforg arm_selforg.launch.py config:=tp.yaml overlay:=external.yaml \
        arm_driver:=mock                                               # preset + overlay
    ros2 launch arm_selforg arm_selforg.launch.py namespace:=a         # a second suite in /a
    ros2 launch arm_selforg arm_selforg.launch.py robot:=ur5 config:=tp.yaml   # TP on a UR5

``config`` and ``overlay``: parameter files, each one or more (comma-separated; a bare name is
one of the package's config files, ./NAME a local one), loaded in that order, as
``arm_selforg up --config A --config B``. ``arm_driver`` (none, mock, mujoco; empty: what the
files say) starts an arm driver, ``ros2_control`` (true/false) ros2_control_node and its
controllers (what ros2_control.launch.py starts by default), ``robot_state_publisher``
(true/false) the node that draws the arm from urdf/arm.urdf (skipped with a note where it is
not installed), ``namespace`` puts every node into that namespace (as ``up --namespace``).
Every node runs on the suite's one time base (/clock when the controller publishes it). The
arguments and what starts are arm_selforg/graph/launching.py's (without ROS, tested); this
file only turns them into launch actions. Every long-running node is required: when one
exits, the launch shuts the others down.
`ros2 launch arm_selforg arm_selforg.launch.py -s` lists the arguments.
"""
from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, GroupAction, LogInfo, OpaqueFunction, Shutdown
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node, PushRosNamespace

from arm_selforg.graph import launching


def _suite(context):
    args = {k: LaunchConfiguration(k).perform(context) for k in launching.ARGUMENTS}
    try:
        plan = launching.plan(**args, share=get_package_share_directory('arm_selforg'))
    except launching.ParameterError as exc:
        raise RuntimeError(f'arm_selforg launch: {exc}') from None   # nothing started
    actions = [LogInfo(msg=f'arm_selforg: parameter files {", ".join(plan.files)}, '
                           f'namespace {plan.namespace}')]
    actions += [LogInfo(msg=f'arm_selforg: {note}') for note in plan.notes]
    nodes = [PushRosNamespace(plan.namespace)] if plan.namespace != '/' else []
    for node in plan.nodes:
        nodes.append(Node(package=node.package, executable=node.executable, name=node.name,
                          parameters=list(node.parameters), arguments=list(node.arguments),
                          output='screen', on_exit=Shutdown(
                              reason=f'{node.name or node.executable} exited')
                          if node.required else None))
    return actions + [GroupAction(nodes)]


def generate_launch_description():
    return LaunchDescription(
        [DeclareLaunchArgument(k, default_value=v, description=d)
         for k, (v, d) in launching.ARGUMENTS.items()] + [OpaqueFunction(function=_suite)])
