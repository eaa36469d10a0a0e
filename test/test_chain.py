"""Serial chains from a URDF (core/urdf.py, core/chain_kinematics.py): forward kinematics and
Jacobian of UR5, Panda, xArm7 and SO-101 against MuJoCo's own URDF compiler, numpy against the
compiled kin(q), the paper's planar arm through the chain path against arms.planar.hand, bad
input, ros2_control joint_limits, reach and reachability."""
import math
import os
import re
import subprocess
import sys

import numpy as np
import pytest

from arm_selforg.core.arms.planar import hand
from arm_selforg.core.chain_kinematics import (compiled_kinematics, fk_jacobian,
                                               kinematics_source, reach, reachable)
from arm_selforg.core.jit import Family
from arm_selforg.core.paths import robot_urdf
from arm_selforg.core.urdf import URDFError, joint_limits, read_chain

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
ROBOTS = os.path.join(REPO, 'urdf', 'robots')
ARM = os.path.join(REPO, 'urdf', 'arm.urdf')

CHAINS = {
    # name: (file, tip_link, tool offset in the tip frame (m)[, base_link])
    'ur5': (os.path.join(ROBOTS, 'ur5.urdf'), 'tool0', (0.01, -0.02, 0.15)),
    'panda': (os.path.join(ROBOTS, 'panda.urdf'), 'panda_hand_tcp', (0.0, 0.0, 0.0)),
    'xarm7': (os.path.join(ROBOTS, 'xarm7.urdf'), None, (0.0, 0.03, 0.1)),
    'so101': (os.path.join(ROBOTS, 'so101.urdf'), 'gripper_frame_link', (0.0, 0.0, 0.0)),
    # a prismatic joint at the end: the Panda's left finger (8 joints)
    'panda_finger': (os.path.join(ROBOTS, 'panda.urdf'), 'panda_leftfinger', (0.0, 0.01, 0.0)),
    'planar': (ARM, None, (0.0, 0.0, 0.0)),
    # a base that is not the root: the UR5 from its shoulder link on (5 joints)
    'ur5_shoulder': (os.path.join(ROBOTS, 'ur5.urdf'), 'tool0', (0.0, 0.0, 0.1), 'shoulder_link'),
}
TOL_MUJOCO = 1e-9       # m, m/rad: the bound
TOL_PATHS = 1e-12       # numpy against compiled


def chain_of(name):
    path, tip, tool, *base = CHAINS[name]
    return read_chain(path, base_link=(base or [None])[0], tip_link=tip, tool_offset=tool)


def configurations(chain, n, seed, margin=0.0):
    """n configurations uniform within the limits (continuous joints: [-pi, pi])."""
    rng = np.random.default_rng(seed)
    lo = [(-math.pi if j.lower is None else j.lower) + margin for j in chain.joints]
    hi = [(math.pi if j.upper is None else j.upper) - margin for j in chain.joints]
    return rng.uniform(lo, hi, (n, chain.n))


_compiled = {}


def compiled(chain):
    if chain.key not in _compiled:
        _compiled[chain.key] = compiled_kinematics(chain, Family('chain', chain.key))
    return _compiled[chain.key]


def compiled_batch(chain, Q):
    """r (n, 3), J (n, 3, N) from the compiled kin(q), one call per configuration."""
    kin = compiled(chain)
    out = np.array([kin(tuple(map(float, q))) for q in Q])
    return out[:, :3], out[:, 3:].reshape(len(Q), chain.n, 3).transpose(0, 2, 1)


def mujoco_fk(path, chain, Q):
    """r, J at Q from MuJoCo's URDF import (fixed-joint bodies kept), a site at the tip,
    mj_kinematics + mj_jacSite, expressed in the base link's frame."""
    import mujoco
    with open(path, encoding='utf-8') as fh:
        text = fh.read()
    text = re.sub(r'(<robot[^>]*>)', r'\1<mujoco><compiler fusestatic="false" '
                  r'discardvisual="true"/></mujoco>', text, count=1)
    spec = mujoco.MjSpec.from_string(text)
    spec.body(chain.tip_link).add_site(name='chain_tip', pos=list(chain.tool_offset))
    model = spec.compile()
    data = mujoco.MjData(model)
    qadr = [model.joint(n).qposadr[0] for n in chain.names]
    dofs = [model.joint(n).dofadr[0] for n in chain.names]
    site = model.site('chain_tip').id
    base = model.body(chain.base_link).id if chain.base_link != 'world' else 0
    jacp = np.zeros((3, model.nv))
    r, J = np.empty((len(Q), 3)), np.empty((len(Q), 3, chain.n))
    for i, q in enumerate(Q):
        data.qpos[:] = 0.3          # joints outside the chain too: a base link can move
        data.qpos[qadr] = q
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        mujoco.mj_jacSite(model, data, jacp, None, site)
        Rb = data.xmat[base].reshape(3, 3)
        r[i] = Rb.T @ (data.site_xpos[site] - data.xpos[base])
        J[i] = Rb.T @ jacp[:, dofs]
    return r, J


# --- the robots' files ------------------------------------------------------------------
@pytest.mark.parametrize('name, n, joints', [
    ('ur5', 6, ('shoulder_pan_joint', 'shoulder_lift_joint', 'elbow_joint', 'wrist_1_joint',
                'wrist_2_joint', 'wrist_3_joint')),
    ('panda', 7, tuple(f'panda_joint{k}' for k in range(1, 8))),
    ('xarm7', 7, tuple(f'joint{k}' for k in range(1, 8))),
    ('so101', 5, ('shoulder_pan', 'shoulder_lift', 'elbow_flex', 'wrist_flex', 'wrist_roll')),
])
def test_robot_urdfs_give_their_arms_with_limits(name, n, joints):
    c = chain_of(name)
    assert c.n == n and c.names == joints
    for j in c.joints:
        assert j.type == 'revolute' and j.lower < j.upper and j.velocity > 0 and j.effort > 0
        assert abs(math.sqrt(sum(x * x for x in j.axis)) - 1.0) < 1e-15
    with open(CHAINS[name][0], encoding='utf-8') as fh:
        text = fh.read()
    assert 'example-robot-data' in text and '<mesh' not in text and '<inertial>' in text
    assert os.path.getsize(CHAINS[name][0]) < 20000


def test_robot_urdf_finds_the_files_and_names_the_robots():
    assert robot_urdf('panda') == CHAINS['panda'][0]
    with pytest.raises(FileNotFoundError, match="robot 'ur10'.*panda, so101, ur5, xarm7"):
        robot_urdf('ur10')


def test_reading_a_chain_loads_no_numba():
    """urdf.py and the numpy kinematics stay cheap: numba comes with compiled_kinematics."""
    code = ('import sys; from arm_selforg.core.chain_kinematics import fk_jacobian, reach; '
            'from arm_selforg.core.urdf import read_chain; '
            f'c = read_chain({ARM!r}); fk_jacobian(c, [[0.1, 0.2]]); reach(c); '
            'print("numba" in sys.modules)')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         check=True).stdout.strip()
    assert out == 'False'


def test_the_robot_files_are_installed_with_their_licence(monkeypatch):
    """setup.py's data_files install every file of urdf/robots, the LICENSE among them."""
    import runpy
    import types
    seen = {}
    fake = types.ModuleType('setuptools')           # setup.py run with setup() recording
    fake.setup, fake.find_packages = (lambda **kw: seen.update(kw)), (lambda **kw: [])
    monkeypatch.setitem(sys.modules, 'setuptools', fake)
    monkeypatch.chdir(REPO)
    runpy.run_path(os.path.join(REPO, 'setup.py'))
    installed = {os.path.basename(f) for dest, files in seen['data_files']
                 if dest == 'share/arm_selforg/urdf/robots' for f in files}
    assert installed == set(os.listdir(ROBOTS))
    assert {'LICENSE', 'ur5.urdf', 'panda.urdf', 'xarm7.urdf', 'so101.urdf'} <= installed
    with open(os.path.join(ROBOTS, 'LICENSE'), encoding='utf-8') as fh:
        text = fh.read()
    assert 'BSD 2-Clause' in text and 'Apache License' in text


# --- against MuJoCo ---------------------------------------------------------------------
@pytest.mark.parametrize('name', ['ur5', 'panda', 'xarm7', 'so101', 'panda_finger', 'planar',
                                  'ur5_shoulder'])
def test_fk_and_jacobian_agree_with_mujoco_and_between_paths(name):
    c = chain_of(name)
    Q = configurations(c, 1000, seed=11)
    r_mj, J_mj = mujoco_fk(CHAINS[name][0], c, Q)
    r_np, J_np = fk_jacobian(c, Q)
    r_c, J_c = compiled_batch(c, Q)
    assert np.abs(r_np - r_mj).max() <= TOL_MUJOCO and np.abs(J_np - J_mj).max() <= TOL_MUJOCO
    assert np.abs(r_c - r_mj).max() <= TOL_MUJOCO and np.abs(J_c - J_mj).max() <= TOL_MUJOCO
    assert np.abs(r_c - r_np).max() <= TOL_PATHS and np.abs(J_c - J_np).max() <= TOL_PATHS
    assert np.ptp(r_np, axis=0).max() > 0.1         # the hand moved: not a degenerate check


@pytest.mark.parametrize('name', ['ur5', 'panda', 'xarm7', 'so101', 'panda_finger'])
def test_jacobian_is_the_derivative_of_fk(name):
    """Central differences with step h = 1e-6 (rad, m): truncation ~ h^2 |r'''| < 1e-11,
    rounding ~ 1e-16 / h = 1e-10; tolerance 1e-8."""
    c, h = chain_of(name), 1e-6
    Q = configurations(c, 50, seed=5, margin=2e-6)
    _, J = fk_jacobian(c, Q)
    for k in range(c.n):
        dq = np.zeros(c.n)
        dq[k] = h
        fd = (fk_jacobian(c, Q + dq)[0] - fk_jacobian(c, Q - dq)[0]) / (2 * h)
        assert np.abs(fd - J[:, :, k]).max() < 1e-8, c.names[k]


# --- the paper's planar arm -------------------------------------------------------------
def test_planar_arm_through_the_chain_is_the_planar_hand():
    """urdf/arm.urdf: shoulder_joint = alpha, elbow_joint = pi - beta, so r = (r1, r2, 0),
    dr/dalpha = J[:, 0] and dr/dbeta = -J[:, 1] (dq2/dbeta = -1)."""
    c = chain_of('planar')
    rng = np.random.default_rng(2)
    AB = rng.uniform(-2 * math.pi, 2 * math.pi, (500, 2))
    Q = np.stack([AB[:, 0], math.pi - AB[:, 1]], axis=1)
    want = np.array([hand(a, b, 1.0, 1.0) for a, b in AB])
    for r, J in (fk_jacobian(c, Q), compiled_batch(c, Q)):
        got = np.stack([r[:, 0], r[:, 1], J[:, 0, 0], J[:, 1, 0], -J[:, 0, 1], -J[:, 1, 1]],
                       axis=1)
        assert np.abs(got - want).max() <= 1e-12
        assert np.abs(r[:, 2]).max() == 0.0 and np.abs(J[:, 2]).max() == 0.0


# --- the generated code -----------------------------------------------------------------
def test_kin_source_folds_exact_zeros_and_ones():
    src = kinematics_source(chain_of('ur5'))
    assert src.count('sincos(') == 6
    for pattern in (r'\b0\.0 \*', r'\* 0\.0\b', r'\b1\.0 \*', r'\* 1\.0\b', r'-1\.0 \*'):
        assert not re.search(pattern, src), pattern
    # a hundred operations, not a dense 4x4 product per joint (6 x 64 multiplications)
    assert src.count(' * ') < 250


def test_names_do_not_enter_the_key_or_the_source():
    """Renamed joints and links (even to text that would end a string literal): the same key
    and the same generated code; only numbers from the URDF reach exec."""
    odd = 'e\\"""x' + "'''"
    xml = odd.replace('"', '&quot;')
    renamed = read_chain(_arm_text().replace('elbow_joint', xml).replace('forearm', xml + 'f')
                         .replace('"hand"', f'"{xml}h"'))
    assert renamed.names[1] == odd and renamed.tip_link == odd + 'h'
    assert renamed.key == chain_of('planar').key
    assert kinematics_source(renamed) == kinematics_source(chain_of('planar'))


def test_kin_returns_3_plus_3n_floats_column_major():
    c = chain_of('panda')
    q = tuple(configurations(c, 1, seed=3)[0])
    out = compiled(c)(q)
    r, J = fk_jacobian(c, np.array([q]))
    assert len(out) == 3 + 3 * c.n
    assert np.abs(np.array(out[3:6]) - J[0, :, 0]).max() < 1e-12     # column 0 = dr/dq_0
    assert np.abs(np.array(out[6:9]) - J[0, :, 1]).max() < 1e-12


def _lanes(kin, n, family):
    """A numba loop calling kin on W = 8 lanes of a block at a time, the lanes innermost (the
    kernels' SIMD layout): row k of block b holds joint k of its 8 configurations."""
    args = ', '.join(f'B[b, {k * 8} + j]' for k in range(n))
    src = ('def lanes(B, out):\n    for b in range(B.shape[0]):\n        for j in range(8):\n'
           f'            v = kin(({args},))\n' + ''.join(
               f'            out[b, {m * 8} + j] = v[{m}]\n' for m in range(3 + 3 * n)))
    scope = {'kin': kin, '__name__': __name__}
    exec(src, scope)
    return family.helper(scope['lanes'])


def test_kin_gives_the_same_bits_in_a_lane_loop_and_without_jit():
    """The compiled kin called from Python, inlined into a SIMD lane loop, and run as plain
    Python (NUMBA_DISABLE_JIT=1, another process) give identical floats."""
    c = chain_of('ur5')
    Q = configurations(c, 64, seed=21)
    direct = np.array([compiled(c)(tuple(q)) for q in Q])
    B = Q.reshape(8, 8, c.n).transpose(0, 2, 1).reshape(8, 8 * c.n).copy()
    out = np.empty((8, 8 * (3 + 3 * c.n)))
    _lanes(compiled(c), c.n, Family('chain_lanes', c.key))(B, out)
    lanes = out.reshape(8, 3 + 3 * c.n, 8).transpose(0, 2, 1).reshape(64, -1)
    assert np.array_equal(lanes, direct)
    code = ('import numpy as np; from arm_selforg.core.urdf import read_chain; '
            'from arm_selforg.core.chain_kinematics import compiled_kinematics; '
            'from arm_selforg.core.jit import Family; '
            f'c = read_chain({CHAINS["ur5"][0]!r}, tip_link="tool0", '
            f'tool_offset={CHAINS["ur5"][2]!r}); '
            'kin = compiled_kinematics(c, Family("chain", c.key)); '
            f'Q = np.array({Q.tolist()!r}); '
            'print(" ".join(x.hex() for q in Q for x in kin(tuple(q))))')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         check=True, env={**os.environ, 'NUMBA_DISABLE_JIT': '1'}).stdout
    assert out.split() == [float(x).hex() for x in direct.ravel()]


def test_chain_key_and_source_are_the_same_in_any_process():
    code = ('import hashlib; from arm_selforg.core.urdf import read_chain; '
            'from arm_selforg.core.chain_kinematics import kinematics_source; '
            f'c = read_chain({CHAINS["ur5"][0]!r}, tip_link="tool0", tool_offset=(0.01, 0, 0)); '
            'print(c.key, hashlib.sha256(kinematics_source(c).encode()).hexdigest())')
    outs = {subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                           check=True, env={**os.environ, 'PYTHONHASHSEED': seed}).stdout
            for seed in ('1', '2')}
    assert len(outs) == 1
    c = read_chain(CHAINS['ur5'][0], tip_link='tool0', tool_offset=(0.01, 0, 0))
    assert outs.pop().split()[0] == c.key


def test_chain_key_covers_the_tool_offset_and_the_limits():
    base = chain_of('ur5')
    assert read_chain(CHAINS['ur5'][0], tip_link='tool0', tool_offset=(0.01, -0.02, 0.15)).key \
        == base.key
    assert read_chain(CHAINS['ur5'][0], tip_link='tool0').key != base.key
    tighter = joint_limits({'joint_limits': {'elbow_joint': {
        'has_velocity_limits': True, 'max_velocity': 1.0}}}, base)
    assert tighter.key != base.key


# --- bad input --------------------------------------------------------------------------
def _arm_text(old='', new=''):
    with open(ARM, encoding='utf-8') as fh:
        text = fh.read()
    assert old in text
    return text.replace(old, new, 1)


SHOULDER = '<joint name="shoulder_joint" type="continuous">'
ELBOW_AXIS = ('<origin xyz="1.0 0 0" rpy="0 0 0"/>\n    <axis xyz="0 0 1"/>')
XACRO_ROBOT = ('<robot name="a" xmlns:xacro="http://www.ros.org/wiki/xacro">'
               '<xacro:property name="l" value="1"/>')


def _shoulder(kind, limit=''):
    """arm.urdf's text with the shoulder joint of type ``kind`` (and a <limit> element)."""
    return lambda p: _arm_text(SHOULDER, SHOULDER.replace('continuous', kind) + limit)


BAD = {
    # case: (robot_description (a callable of tmp_path), kwargs, what the message must name)
    'unparsable XML': (lambda p: '<robot name="x"><link name="a"></robot>', {},
                       ['robot_description text', 'not well-formed XML']),
    'missing file': (lambda p: str(p / 'nothing.urdf'), {}, ['nothing.urdf', 'no such file']),
    'xacro file': (lambda p: str(p / 'arm.urdf.xacro'), {},
                   ['arm.urdf.xacro', 'a .xacro file', 'run `xacro`']),
    'xacro element': (lambda p: _arm_text('<robot name="arm_selforg">', XACRO_ROBOT), {},
                      ['robot_description text', '<xacro:property>', 'run `xacro`']),
    'xacro without namespace': (lambda p: '<robot name="a"><xacro:macro name="m"/></robot>',
                                {}, ['robot_description text', '<xacro:', 'run `xacro`']),
    'no chain': (lambda p: ARM, {'base_link': 'forearm', 'tip_link': 'upper_arm'},
                 ['arm.urdf', "base_link 'forearm', tip_link 'upper_arm'", 'no chain']),
    'unknown tip link': (lambda p: ARM, {'tip_link': 'gripper'},
                         ['arm.urdf', "tip_link 'gripper'", 'unknown link']),
    'unknown link in a joint': (
        lambda p: _arm_text('<child link="forearm"/>', '<child link="forarm"/>'), {},
        ["joint 'elbow_joint'", "<child link='forarm'>", 'unknown link']),
    'branching without tip_link': (lambda p: os.path.join(ROBOTS, 'ur5.urdf'), {},
                                   ['ur5.urdf', "link 'base_link'", 'branches', 'tip_link']),
    'floating joint': (_shoulder('floating'), {},
                       ["joint 'shoulder_joint' type='floating'", 'cannot be in the chain']),
    'planar joint': (_shoulder('planar'), {},
                     ["joint 'shoulder_joint' type='planar'", 'cannot be in the chain']),
    'revolute without limit': (_shoulder('revolute'), {},
                               ["joint 'shoulder_joint' <limit>", 'lower, upper, velocity']),
    'prismatic without velocity': (_shoulder('prismatic', '<limit lower="0" upper="1"/>'), {},
                                   ["joint 'shoulder_joint' <limit>", 'missing: velocity']),
    'zero axis': (lambda p: _arm_text(ELBOW_AXIS, ELBOW_AXIS.replace('0 0 1', '0 0 0')), {},
                  ["joint 'elbow_joint' <axis xyz>", 'zero']),
}


@pytest.mark.parametrize('case', sorted(BAD))
def test_bad_urdf_is_one_line_naming_file_and_element(case, tmp_path):
    make, kwargs, names = BAD[case]
    with pytest.raises(URDFError) as exc:
        read_chain(make(tmp_path), **kwargs)
    msg = str(exc.value)
    assert '\n' not in msg and isinstance(exc.value, ValueError)
    for part in names:
        assert part in msg, (part, msg)


def test_a_declared_but_unused_xacro_namespace_and_a_fixed_joints_zero_axis_are_fine():
    # ur5.urdf's source declares xmlns:xacro (written by xacro); so101's gripper frame joint
    # is fixed with <axis xyz="0 0 0">
    text = _arm_text('<robot name="arm_selforg">',
                     '<robot name="a" xmlns:xacro="http://www.ros.org/wiki/xacro">')
    text = text.replace('<joint name="hand_joint" type="fixed">',
                        '<joint name="hand_joint" type="fixed"><axis xyz="0 0 0"/>')
    assert read_chain(text).key == read_chain(ARM).key


# --- ros2_control joint_limits ----------------------------------------------------------
def test_joint_limits_yaml_tightens_never_loosens(tmp_path):
    c = chain_of('ur5')
    path = tmp_path / 'joint_limits.yaml'
    path.write_text('joint_limits:\n'
                    '  shoulder_pan_joint: {has_velocity_limits: true, max_velocity: 1.5}\n'
                    '  elbow_joint: {has_position_limits: true, min_position: -1.0,\n'
                    '                max_position: 5.0, has_velocity_limits: false,\n'
                    '                max_velocity: 0.1}\n'
                    '  wrist_1_joint: {has_velocity_limits: true, max_velocity: 10.0,\n'
                    '                  has_acceleration_limits: true, max_acceleration: 5.0}\n')
    t = {j.name: j for j in joint_limits(str(path), c).joints}
    u = {j.name: j for j in c.joints}
    assert t['shoulder_pan_joint'].velocity == 1.5                       # tighter: taken
    assert (t['elbow_joint'].lower, t['elbow_joint'].upper) == (-1.0, u['elbow_joint'].upper)
    assert t['elbow_joint'].velocity == u['elbow_joint'].velocity        # has_...: false
    assert t['wrist_1_joint'].velocity == u['wrist_1_joint'].velocity    # looser: URDF's
    assert t['wrist_2_joint'] == u['wrist_2_joint']


def test_joint_limits_bound_a_continuous_joint():
    c = chain_of('planar')
    t = joint_limits({'joint_limits': {'elbow_joint': {
        'has_position_limits': True, 'min_position': 0.1, 'max_position': 3.0,
        'has_velocity_limits': True, 'max_velocity': 2.0}}}, c)
    j = t.joints[1]
    assert (j.lower, j.upper, j.velocity) == (0.1, 3.0, 2.0)


@pytest.mark.parametrize('table, names', [
    ({'wrist_9_joint': {'has_velocity_limits': True, 'max_velocity': 1.0}},
     ['joint_limits.wrist_9_joint', 'no such joint']),
    ({'elbow_joint': {'has_velocity_limits': True, 'max_velocty': 1.0}},
     ['joint_limits.elbow_joint.max_velocty', 'not a ros2_control joint limit']),
    ({'elbow_joint': {'has_velocity_limits': True}},
     ['joint_limits.elbow_joint.max_velocity', 'not a finite positive number']),
    ({'elbow_joint': {'has_position_limits': True, 'min_position': 4.0, 'max_position': 5.0}},
     ['joint_limits.elbow_joint', 'leave nothing']),
])
def test_bad_joint_limits_name_the_joint(table, names):
    with pytest.raises(URDFError) as exc:
        joint_limits({'joint_limits': table}, chain_of('ur5'))
    for part in names:
        assert part in str(exc.value), (part, str(exc.value))


# --- reach and reachability -------------------------------------------------------------
@pytest.mark.parametrize('name', ['ur5', 'panda', 'xarm7', 'so101', 'panda_finger'])
def test_reach_bounds_the_hand_and_is_not_loose(name):
    c = chain_of(name)
    r, _ = fk_jacobian(c, configurations(c, 20000, seed=4))
    farthest = np.linalg.norm(r, axis=1).max()
    assert farthest <= reach(c) < 1.2 * farthest


def test_reach_of_the_planar_arm_is_l1_plus_l2():
    assert reach(chain_of('planar')) == 2.0


@pytest.mark.parametrize('name', ['ur5', 'panda', 'xarm7', 'so101'])
def test_reachable_inside_and_not_far_outside(name):
    c = chain_of(name)
    margin = 0.05
    inside, _ = fk_jacobian(c, configurations(c, 100, seed=8, margin=margin))
    assert reachable(c, inside, margin=margin / 2).all()
    rng = np.random.default_rng(9)
    far = rng.normal(size=(20, 3))
    far *= 1.5 * reach(c) / np.linalg.norm(far, axis=1, keepdims=True)
    assert not reachable(c, far, margin=margin).any()


def test_reachable_sees_the_plane_and_the_margin():
    """The planar arm reaches no point off its plane; with the elbow limited to [0, 0.5] rad
    the hand stays at |r| = 2 cos(q2 / 2) in [1.938, 2] m, and a margin of 0.2 rad narrows
    that to [1.9775, 1.990] m."""
    c = chain_of('planar')
    assert not reachable(c, [[1.0, 0.0, 0.5], [0.0, 0.3, -0.2]]).any()
    assert reachable(c, [[1.0, 0.5, 0.0], [0.0, -1.9, 0.0]]).all()
    limited = joint_limits({'joint_limits': {'elbow_joint': {
        'has_position_limits': True, 'min_position': 0.0, 'max_position': 0.5}}}, c)
    points = [[1.97, 0.0, 0.0], [0.0, 1.9, 0.0], [0.0, 1.985, 0.0]]
    assert reachable(limited, points).tolist() == [True, False, True]
    assert reachable(limited, points, margin=0.2).tolist() == [False, False, True]
