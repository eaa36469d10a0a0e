"""The ros2_control files of any serial chain (issue 22 item 4; no ROS needed to write them).

For a chain read from its URDF (:func:`arm_selforg.core.urdf.read_chain`): the controllers
YAML of the suite's external mode -- a ``joint_state_broadcaster`` and a
``forward_command_controller`` named ``forward_velocity_controller`` on the velocity interface
of the chain's joints, in the order the suite's velocity commands take them -- and the URDF's
``<ros2_control>`` block: per joint a velocity command interface (bounded by the URDF's
velocity limit) and position and velocity state interfaces, with a hardware plugin (default
``mock_components/GenericSystem``, which runs on any ROS install; a real arm names its own
driver's). ``config/ros2_controllers.yaml`` and ``urdf/arm.urdf``'s block are what these give
for the paper's arm (``test/test_ros2_control_files.py``).
"""
from __future__ import annotations

from xml.sax.saxutils import quoteattr

from .joints import command_order
from .launching import CONTROLLERS

MOCK_PLUGIN = 'mock_components/GenericSystem'


class ControlError(ValueError):
    """Joints that do not match the chain: one line naming them."""


def joint_order(chain, joints=None) -> tuple[str, ...]:
    """The command order: ``joints`` (every joint of the chain once, in any order), or the
    chain's own order from the base; ControlError naming what is missing or extra."""
    names = tuple(j.name for j in chain.joints)
    try:
        return tuple(names[i] for i in command_order(names, joints))
    except ValueError as exc:
        raise ControlError(f'--joints: {exc} (the chain {chain.base_link} -> {chain.tip_link} '
                           f'has {", ".join(names)})') from None


def controllers_yaml(chain, joints=None, update_rate: int = 100) -> str:
    """The controllers YAML (ROS 2 parameter file) for ``chain``, commands in ``joints``'
    order (:func:`joint_order`); ``update_rate`` (Hz) of the controller manager."""
    order = joint_order(chain, joints)
    lines = [
        f'# ros2_control for {chain.base_link} -> {chain.tip_link} (written by arm_selforg '
        'ros2-control): a joint_state_broadcaster',
        '# publishes joint_states, a forward_command_controller takes the suite\'s velocity '
        'commands',
        '# on forward_velocity_controller/commands (std_msgs/Float64MultiArray, joints in this '
        'order).',
        '/**/controller_manager:',
        '  ros__parameters:',
        f'    update_rate: {int(update_rate)}                 # Hz',
        '',
        f'    {CONTROLLERS[0]}:',
        '      type: joint_state_broadcaster/JointStateBroadcaster',
        '',
        f'    {CONTROLLERS[1]}:',
        '      type: forward_command_controller/ForwardCommandController',
        '',
        f'/**/{CONTROLLERS[1]}:',
        '  ros__parameters:',
        '    joints:',
        *[f'      - {name}' for name in order],
        '    interface_name: velocity',
    ]
    return '\n'.join(lines) + '\n'


def ros2_control_block(chain, name: str = 'arm_selforg', plugin: str = MOCK_PLUGIN,
                       indent: str = '  ') -> str:
    """The URDF's ``<ros2_control>`` block for ``chain`` (paste it into the robot's URDF):
    each joint's velocity command interface, bounded by its URDF velocity limit where it has
    one, and its position and velocity state interfaces."""
    out = [f'{indent}<ros2_control name={quoteattr(name)} type="system">',
           f'{indent}  <hardware>',
           f'{indent}    <plugin>{plugin}</plugin>']
    if plugin == MOCK_PLUGIN:
        out.append(f'{indent}    <param name="calculate_dynamics">true</param>')
    out.append(f'{indent}  </hardware>')
    for j in chain.joints:
        out.append(f'{indent}  <joint name={quoteattr(j.name)}>')
        if j.velocity is not None:
            out += [f'{indent}    <command_interface name="velocity">',
                    f'{indent}      <param name="min">{-j.velocity!r}</param>',
                    f'{indent}      <param name="max">{j.velocity!r}</param>',
                    f'{indent}    </command_interface>']
        else:
            out.append(f'{indent}    <command_interface name="velocity"/>')
        out += [f'{indent}    <state_interface name="position"/>',
                f'{indent}    <state_interface name="velocity"/>',
                f'{indent}  </joint>']
    out.append(f'{indent}</ros2_control>')
    return '\n'.join(out) + '\n'
