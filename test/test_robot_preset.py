"""A robot preset from a URDF alone (core/arms/workspace.py, `arm_selforg robot-preset`, the
launch file's robot_description:=FILE): the presets' rule reproduces the four package presets
exactly, the file it writes resolves to the same model, and a URDF it cannot use is one line."""
import os

import pytest
import yaml

from arm_selforg.cli import main
from arm_selforg.core.arms.workspace import derive
from arm_selforg.core.config import command_line
from arm_selforg.graph import launching

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
ROBOTS = {'ur5': 'tool0', 'panda': 'panda_hand_tcp', 'xarm7': '', 'so101': 'gripper_frame_link'}


def preset_values(robot):
    with open(os.path.join(REPO, 'config', f'{robot}.yaml'), encoding='utf-8') as fh:
        return yaml.safe_load(fh)['/**']['ros__parameters']


@pytest.mark.parametrize('robot', ROBOTS)
def test_the_rule_gives_the_package_presets(robot):
    values, rho = derive({'robot_description': robot, 'tip_link': ROBOTS[robot]})
    preset = preset_values(robot)
    assert {k: preset[k] for k in values} == values
    assert 0.4 < rho < 1.0 and values['r_area'] == round(0.3 * rho, 4)


def test_the_command_writes_a_preset_that_resolves_to_the_same_model(tmp_path, capsys):
    out = tmp_path / 'my_ur5.yaml'
    urdf = os.path.join(REPO, 'urdf', 'robots', 'ur5.urdf')
    assert main(['robot-preset', '--urdf', urdf, '--tip-link', 'tool0', '--out', str(out)]) == 0
    mine = command_line([str(out)]).params
    ours = command_line([os.path.join(REPO, 'config', 'ur5.yaml')]).params
    differ = sorted(k for k in ours if mine[k] != ours[k])
    assert differ == ['robot_description'] and mine.robot_description == urdf
    assert main(['robot-preset', '--urdf', 'panda']) == 2          # the tree branches
    err = capsys.readouterr().err
    assert 'give tip_link' in err and err.count('\n') == 1
    assert main(['robot-preset', '--urdf', str(tmp_path / 'none.urdf')]) == 2


def test_the_launch_file_takes_a_urdf_file_as_the_arm():
    urdf = os.path.join(REPO, 'urdf', 'robots', 'xarm7.urdf')
    p = launching.plan('tp.yaml', robot_description=urdf, share=REPO,
                       is_installed=lambda pkg: True)
    nodes = {n.name: n for n in p.nodes}
    given = nodes['controller'].parameters[-1]
    assert given['robot_description'] == urdf and given['arm'] == 'chain'
    preset = preset_values('xarm7')
    assert all(given[k] == preset[k] for k in ('q0', 'disc_x', 'r_area', 's_R', 'v_max'))
    with open(urdf, encoding='utf-8') as fh:
        assert nodes['robot_state_publisher'].parameters[0]['robot_description'] == fh.read()
    # a branching tree: the tip from robot:=, else one line saying how
    p = launching.plan('ed.yaml', robot='panda', share=REPO, is_installed=lambda pkg: True,
                       robot_description=os.path.join(REPO, 'urdf', 'robots', 'panda.urdf'))
    assert p.nodes[1].parameters[-1]['tip_link'] == 'panda_hand_tcp'
    with pytest.raises(launching.ParameterError, match='give tip_link.*arm_selforg robot-preset'):
        launching.plan('ed.yaml', share=REPO,
                       robot_description=os.path.join(REPO, 'urdf', 'robots', 'panda.urdf'))
    with pytest.raises(launching.ParameterError, match='no such file'):
        launching.plan('ed.yaml', share=REPO, robot_description='/no/such.urdf')
