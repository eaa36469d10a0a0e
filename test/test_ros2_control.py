"""The ros2_control files agree with each other, the URDF and the controller node. They cannot
run here (ros2_control is not on PyPI): what is checked is that they parse, name the same joints
and interfaces, and that the launch file points at files the package installs."""
import os
import xml.etree.ElementTree as ET

import yaml

from arm_selforg.core.config import command_line
from arm_selforg.graph import launching
from arm_selforg.graph.joints import joints_of
from arm_selforg.graph.parameters import (CONTROLLER_SETTINGS, MUJOCO_DRIVER_SETTINGS,
                                          derive_settings)
from arm_selforg.graph.topics import TOPIC_COMMANDS

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def urdf():
    return ET.parse(os.path.join(REPO, 'urdf', 'arm.urdf')).getroot()


def controllers():
    with open(os.path.join(REPO, 'config', 'ros2_controllers.yaml'), encoding='utf-8') as fh:
        return yaml.safe_load(fh)


def test_the_ros2_control_block_has_velocity_commands_on_the_urdfs_joints():
    root = urdf()
    movable = [j.get('name') for j in root.findall('joint') if j.get('type') != 'fixed']
    (block,) = root.findall('ros2_control')
    assert block.get('type') == 'system'
    assert block.find('hardware/plugin').text == 'mock_components/GenericSystem'
    joints = block.findall('joint')
    assert [j.get('name') for j in joints] == movable == ['shoulder_joint', 'elbow_joint']
    for j in joints:
        assert [c.get('name') for c in j.findall('command_interface')] == ['velocity']
        assert {s.get('name') for s in j.findall('state_interface')} == {'position', 'velocity'}


def test_the_controllers_drive_those_interfaces_in_the_controllers_order():
    c = controllers()
    manager = c['/**/controller_manager']['ros__parameters']
    assert manager['joint_state_broadcaster']['type'] == \
        'joint_state_broadcaster/JointStateBroadcaster'
    assert manager['forward_velocity_controller']['type'] == \
        'forward_command_controller/ForwardCommandController'
    fwd = c['/**/forward_velocity_controller']['ros__parameters']
    assert fwd['interface_name'] == 'velocity'
    # command order: the controller's and the drivers' (empty: the arm's own order)
    params = command_line([os.path.join(REPO, 'config', 'model.yaml')]).params
    for table in (CONTROLLER_SETTINGS, MUJOCO_DRIVER_SETTINGS):
        cfg = derive_settings(params, {'joints': table['joints'].default})
        assert fwd['joints'] == cfg['joints'] == list(joints_of(params).names)
    # the controller publishes where a forward_command_controller named so subscribes
    assert TOPIC_COMMANDS == 'forward_velocity_controller/commands'
    assert manager['update_rate'] > 0


def test_the_launch_file_starts_the_manager_spawners_and_suite_with_installed_files():
    """What ros2_control.launch.py starts by default (launching.plan with its defaults)."""
    p = launching.plan(**launching.defaults(**launching.ROS2_CONTROL_DEFAULTS), share=REPO,
                       is_installed=lambda pkg: True)
    execs = {n.executable for n in p.nodes}
    assert execs == {'ros2_control_node', 'spawner', 'robot_state_publisher', 'controller',
                     'targets', 'metrics'}
    spawners = [n for n in p.nodes if n.executable == 'spawner']
    assert {a for n in spawners for a in n.arguments} == set(
        controllers()['/**/controller_manager']['ros__parameters']) - {'update_rate'}
    assert not any(n.required for n in spawners)      # they exit once their controller is in
    assert all(n.required for n in p.nodes if n.executable != 'spawner')
    (manager,) = [n for n in p.nodes if n.executable == 'ros2_control_node']
    assert manager.parameters[1] == os.path.join(REPO, 'config', 'ros2_controllers.yaml')
    with open(os.path.join(REPO, 'urdf', 'arm.urdf'), encoding='utf-8') as fh:
        assert manager.parameters[0] == {'robot_description': fh.read()}
    assert [os.path.basename(f) for f in p.files] == ['ed.yaml', 'external.yaml']
    with open(os.path.join(REPO, 'setup.py'), encoding='utf-8') as fh:
        setup = fh.read()
    assert "glob('config/*.yaml')" in setup and "glob('urdf/*.urdf')" in setup
    assert "glob('launch/*.launch.py')" in setup
    with open(os.path.join(REPO, 'config', 'external.yaml'), encoding='utf-8') as fh:
        overlay = yaml.safe_load(fh)['/**']['ros__parameters']
    assert overlay['arm_interface'] == 'external'
