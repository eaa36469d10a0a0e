"""The arm's joints as ROS sees them (arm_selforg/graph/joints.py, no ROS): names in the URDF's
order, the paper's angles <-> joint positions, the objects' disc in the base frame from the
kernels' own equation, the command order, and the last guard on commands."""
import math
import os

import pytest

from arm_selforg.core import arms
from arm_selforg.core.config import command_line
from arm_selforg.core.params import ParameterError
from arm_selforg.graph.joints import joints_of, robot_description

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def params_of(name):
    return command_line([os.path.join(REPO, 'config', name)]).params


def test_the_papers_arm_maps_its_angles_to_the_urdfs_joints():
    arm = joints_of(params_of('ed.yaml'))
    assert arm.names == ('shoulder_joint', 'elbow_joint') and arm.planar and arm.dim == 2
    assert arm.positions((0.3, 2.0)) == [0.3, math.pi - 2.0]        # elbow = pi - beta
    assert arm.velocities((0.5, 0.25)) == [0.5, -0.25]
    assert arm.coordinates(arm.positions((0.3, 2.0))) == pytest.approx([0.3, 2.0], abs=1e-15)
    assert arm.origin == (0.0, 0.0, 0.0) and arm.hand_point((1.0, 2.0)) == (1.0, 2.0, 0.0)
    assert all(math.isinf(v) for v in arm.lower + arm.upper + arm.velocity)


@pytest.mark.parametrize('robot, n', [('ur5', 6), ('panda', 7)])
def test_a_chain_has_the_urdfs_joints_limits_and_the_presets_disc(robot, n):
    params = params_of(f'{robot}.yaml')
    arm = joints_of(params)
    chain_names = arms.of(params).COORDINATES
    assert arm.n == n and arm.names == chain_names and not arm.planar and arm.dim == 3
    q = [0.1 * i for i in range(n)]
    assert arm.positions(q) == q == arm.coordinates(q) and arm.velocities(q) == q
    # the disc where the kernels put the objects: object_point of (x, y)
    assert arm.point(0.01, -0.02) == arms.of(params).object_point.py_func(0.01, -0.02, params)
    assert arm.origin == (params.disc_x, params.disc_y, params.disc_z)
    assert all(lo < hi for lo, hi in zip(arm.lower, arm.upper))
    assert all(0 < v < math.inf for v in arm.velocity)
    with open(os.path.join(REPO, 'urdf', 'robots', f'{robot}.urdf'), encoding='utf-8') as fh:
        assert robot_description(params) == fh.read()


def test_the_command_order_names_what_is_wrong_in_one_line():
    arm = joints_of(params_of('ur5.yaml'))
    names = list(arm.names)
    assert arm.order([]) == tuple(range(6))
    assert arm.order(names[::-1]) == tuple(range(5, -1, -1))
    for joints, words in [(names[:5], 'missing wrist_3_joint'),
                          (names + ['gripper'], 'not joints of the arm: gripper'),
                          (names[:5] + ['elbow_joint'], 'given twice: elbow_joint')]:
        with pytest.raises(ParameterError, match=words) as exc:
            arm.order(joints)
        assert "parameter 'joints'" in str(exc.value) and '\n' not in str(exc.value)


def test_the_last_guard_keeps_commands_inside_the_limits():
    arm = joints_of(params_of('ur5.yaml'))
    dt = 0.01
    q = [0.0] * 6
    v, clamped = arm.clamp(q, [1.0] * 6, dt)
    assert v == [1.0] * 6 and clamped == []                       # inside: untouched
    v, clamped = arm.clamp(q, [10.0, -10.0, 0, 0, 0, 0], dt)
    assert v[:2] == [arm.velocity[0], -arm.velocity[1]] and clamped == [0, 1]
    # near the elbow's upper limit: no further than the limit in dt
    q[2] = arm.upper[2] - 0.005
    v, clamped = arm.clamp(q, [0, 0, 3.0, 0, 0, 0], dt)
    assert v[2] == pytest.approx(0.5) and clamped == [2]
    assert q[2] + dt * v[2] <= arm.upper[2] + 1e-15
    # beyond it (a measured overshoot): only back in
    q[2] = arm.upper[2] + 0.01
    v, _ = arm.clamp(q, [0, 0, 1.0, 0, 0, 0], dt)
    assert v[2] == 0.0
    v, clamped = arm.clamp(q, [0, 0, -1.0, 0, 0, 0], dt)
    assert v[2] == -1.0 and clamped == []
    # the paper's arm has no limits: nothing is ever clamped
    planar = joints_of(params_of('ed.yaml'))
    assert planar.clamp([0.0, 3.0], [50.0, -50.0], dt) == ([50.0, -50.0], [])


def test_the_viewers_get_the_meshes_when_example_robot_data_is_there(tmp_path, monkeypatch):
    """robot_state_publisher's URDF: the package robot with its meshes from an installed
    example-robot-data (package:// made file://), the kinematic one without it, or when that
    file names other joints."""
    from arm_selforg.graph import joints as J
    params = params_of('ur5.yaml')
    plain = robot_description(params)
    monkeypatch.setattr(J, 'mesh_root', lambda: None)
    assert J.display_description(params) == plain
    member = tmp_path / J.MESH_URDFS['ur5']
    member.parent.mkdir(parents=True)
    mesh = '<visual><geometry><mesh filename="package://example-robot-data/robots/' \
        'ur_description/meshes/ur5/visual/base.dae"/></geometry></visual>'
    member.write_text(plain.replace('<link name="base_link">', '<link name="base_link">' + mesh))
    monkeypatch.setattr(J, 'mesh_root', lambda: str(tmp_path))
    shown = J.display_description(params)
    assert f'file://{tmp_path}/ur_description/meshes/ur5/visual/base.dae' in shown
    assert 'package://' not in shown and J.joint_names(shown) == J.joint_names(plain)
    member.write_text(plain.replace('wrist_3_joint', 'other_joint'))
    assert J.display_description(params) == plain
    assert J.display_description(params_of('ed.yaml')) == robot_description(params_of('ed.yaml'))
