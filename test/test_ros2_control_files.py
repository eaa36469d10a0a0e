"""``arm_selforg ros2-control`` (graph/ros2_control.py): the ros2_control files of any chain.
For the paper's arm they are the package's own (config/ros2_controllers.yaml, urdf/arm.urdf's
block); for the UR5 its six joints in the URDF's order or the order given; bad joints refused
in one line."""
import os
import xml.etree.ElementTree as ET

import pytest

from arm_selforg.cli import main
from arm_selforg.core.arms.chain import chain_of
from arm_selforg.core.config import load_yaml
from arm_selforg.graph.ros2_control import ControlError, controllers_yaml, ros2_control_block

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def chain(name, tip=''):
    return chain_of({'robot_description': name, 'base_link': '', 'tip_link': tip,
                     'tool_offset': [], 'joint_limits': ''})


def joints_of(block_xml):
    """(joint, command interfaces, state interfaces) of a <ros2_control> element."""
    return [(j.get('name'), [c.get('name') for c in j.findall('command_interface')],
             [s.get('name') for s in j.findall('state_interface')])
            for j in block_xml.findall('joint')]


def test_the_papers_arm_gives_the_packages_own_files():
    arm = chain(os.path.join(ROOT, 'urdf', 'arm.urdf'))
    with open(os.path.join(ROOT, 'config', 'ros2_controllers.yaml'), encoding='utf-8') as fh:
        assert load_yaml(controllers_yaml(arm)) == load_yaml(fh)
    ours = ET.fromstring(ros2_control_block(arm))
    theirs = ET.parse(os.path.join(ROOT, 'urdf', 'arm.urdf')).getroot().find('ros2_control')
    assert joints_of(ours) == joints_of(theirs)
    assert ours.find('hardware/plugin').text == theirs.find('hardware/plugin').text


def test_a_ur5_in_its_urdfs_order_or_the_drivers(tmp_path, capsys):
    ur5 = chain('ur5', 'tool0')
    names = [j.name for j in ur5.joints]
    doc = load_yaml(controllers_yaml(ur5))
    assert doc['/**/forward_velocity_controller']['ros__parameters']['joints'] == names
    order = names[2:] + names[:2]          # e.g. a driver that lists the elbow first
    doc = load_yaml(controllers_yaml(ur5, order, update_rate=500))
    assert doc['/**/forward_velocity_controller']['ros__parameters']['joints'] == order
    assert doc['/**/controller_manager']['ros__parameters']['update_rate'] == 500
    block = ET.fromstring(ros2_control_block(
        ur5, plugin="ur_robot_driver/URPositionHardwareInterface"))
    assert [j[0] for j in joints_of(block)] == names
    for el, j in zip(block.findall('joint'), ur5.joints):
        params = {p.get('name'): float(p.text) for p in el.find('command_interface')}
        assert params == {'min': -j.velocity, 'max': j.velocity}
    assert main(['ros2-control', '--urdf', 'ur5', '--tip-link', 'tool0', '--out',
                 str(tmp_path)]) == 0
    assert load_yaml(open(tmp_path / 'ros2_controllers.yaml', encoding='utf-8').read()) == \
        load_yaml(controllers_yaml(ur5))
    ET.parse(tmp_path / 'ros2_control.urdf.xml')


@pytest.mark.parametrize('joints,match', [
    (['shoulder_pan_joint'], 'missing shoulder_lift_joint'),
    (None, 'not joints of the arm: gripper'),
    (None, 'given twice: elbow_joint'),
])
def test_joints_that_do_not_match_the_chain_are_refused_in_one_line(joints, match):
    ur5 = chain('ur5', 'tool0')
    names = [j.name for j in ur5.joints]
    if joints is None:
        joints = names + ['gripper'] if 'gripper' in match else names + ['elbow_joint']
    with pytest.raises(ControlError, match=match) as info:
        controllers_yaml(ur5, joints)
    assert '\n' not in str(info.value)


def test_the_command_refuses_bad_input_with_exit_2(capsys):
    assert main(['ros2-control', '--urdf', '/no/such.urdf']) == 2
    assert main(['ros2-control', '--urdf', 'ur5', '--tip-link', 'tool0', '--joints',
                 'elbow_joint']) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and 'missing' in err[1]
