"""launch/arm_selforg.launch.py: what it starts (arm_selforg/graph/launching.py, no ROS) and,
where ros2 launch is installed, the real launch file: preset + overlay, one time base for every
node, robot_state_publisher optional, a bad file starts nothing, and any node that exits takes
the others down (no orphans)."""
import importlib.util
import os
import signal
import subprocess
import sys
import time

import psutil
import pytest

from arm_selforg.core.params import ParameterError
from arm_selforg.graph import launching

from common import wait_for
from nodes_helpers import REPO, copy_sources, write_yaml

SHARE = REPO            # the source tree has the installed share layout: config/, urdf/


def plan(*args, rsp_installed=True, **kw):
    return launching.plan(*args, share=SHARE, is_installed=lambda pkg: rsp_installed, **kw)


def by_name(p):
    return {n.name: n for n in p.nodes}


def overrides(node):
    return node.parameters[-1]


def test_default_is_the_ed_suite_on_the_controllers_clock():
    p = plan('ed.yaml')
    nodes = by_name(p)
    assert list(nodes) == ['targets', 'controller', 'metrics', 'robot_state_publisher']
    assert p.files == [os.path.join(REPO, 'config', 'ed.yaml')]
    for name in ('targets', 'controller', 'metrics'):
        assert nodes[name].package == 'arm_selforg' and nodes[name].executable == name
        assert list(nodes[name].parameters[:-1]) == p.files
    # the controller publishes /clock: everybody else runs on it, the controller stamps k * dt
    assert [overrides(nodes[n])['use_sim_time'] for n in ('targets', 'metrics')] == [True] * 2
    assert overrides(nodes['controller'])['use_sim_time'] is False
    rsp = overrides(nodes['robot_state_publisher'])
    assert rsp['use_sim_time'] is True
    with open(os.path.join(REPO, 'urdf', 'arm.urdf'), encoding='utf-8') as fh:
        assert rsp['robot_description'] == fh.read()


def test_preset_and_overlay_combine_and_the_driver_runs_on_wall_time():
    p = plan('tp.yaml', 'external.yaml', arm_driver='mock')
    nodes = by_name(p)
    assert p.files == [os.path.join(REPO, 'config', f) for f in ('tp.yaml', 'external.yaml')]
    assert 'mock_arm_driver' in nodes
    # external.yaml: publish_clock false, so nobody is on sim time (the driver stamps wall time)
    assert {n: overrides(v)['use_sim_time'] for n, v in nodes.items()} == dict.fromkeys(
        nodes, False)
    assert overrides(nodes['controller'])['arm_driver'] == 'mock'   # the nodes check it too
    # a list in one argument is the same, and the overlay's own arm_driver starts its driver
    q = plan('tp.yaml,mujoco.yaml')
    assert 'mujoco_arm_driver' in by_name(q) and 'arm_driver' not in overrides(q.nodes[0])
    assert q.files[-1].endswith('mujoco.yaml')


def test_lockstep_through_mujoco_keeps_the_controllers_clock(tmp_path):
    lock = write_yaml(tmp_path / 'l.yaml', time_mode='lockstep', publish_clock=True)
    nodes = by_name(plan('ed.yaml', f'mujoco.yaml,{lock}'))
    assert overrides(nodes['mujoco_arm_driver'])['use_sim_time'] is True
    assert overrides(nodes['targets'])['use_sim_time'] is True


def test_robot_state_publisher_is_optional_and_its_absence_is_said():
    p = plan('ed.yaml', rsp_installed=False)
    assert 'robot_state_publisher' not in by_name(p)
    assert any('robot_state_publisher is not installed' in n and 'apt install' in n
               for n in p.notes)
    p = plan('ed.yaml', robot_state_publisher='false', rsp_installed=False)
    assert 'robot_state_publisher' not in by_name(p) and not p.notes


@pytest.mark.parametrize('robot, joints', [('ur5', 6), ('panda', 7)])
def test_robot_starts_the_suite_on_that_robot_with_its_urdf(robot, joints):
    """robot:=ur5: its preset after the variant's file, every node the same files, and
    robot_state_publisher the robot's own URDF (the one the model reads)."""
    from arm_selforg.core.config import command_line
    from arm_selforg.graph.joints import joints_of
    p = plan('tp.yaml', robot=robot)
    nodes = by_name(p)
    assert p.files == [os.path.join(REPO, 'config', f) for f in ('tp.yaml', f'{robot}.yaml')]
    for name in ('targets', 'controller', 'metrics'):
        assert list(nodes[name].parameters[:-1]) == p.files
    params = command_line(p.files).params
    assert params.variant == 'TP' and params.arm == 'chain' and joints_of(params).n == joints
    with open(os.path.join(REPO, 'urdf', 'robots', f'{robot}.urdf'), encoding='utf-8') as fh:
        assert overrides(nodes['robot_state_publisher'])['robot_description'] == fh.read()
    # planar: the paper's arm, also over a chain's files
    back = plan('ed.yaml', robot='planar')
    assert overrides(back.nodes[0])['arm'] == 'planar'
    with pytest.raises(ParameterError, match=r"robot:='ur6'.*allowed planar, ur5"):
        plan('ed.yaml', robot='ur6')
    with pytest.raises(ParameterError, match='ros2_control:=true .*arm_selforg ros2-control'):
        plan('ed.yaml', 'external.yaml', robot=robot, ros2_control='true')


@pytest.mark.parametrize('args, kw, words', [
    (('nope.yaml',), {}, ['config', 'nope.yaml']),
    (('ed.yaml', './nope.yaml'), {}, ['overlay', 'nope.yaml']),
    ((' , ',), {}, ['config', 'at least one']),
    (('ed.yaml',), {'arm_driver': 'ur5'}, ['arm_driver', 'mock']),
    (('ed.yaml',), {'robot_state_publisher': 'maybe'}, ['robot_state_publisher', 'true']),
    (('ed.yaml', 'external.yaml'), {'arm_driver': 'mock'}, []),     # fine: the control case
])
def test_bad_arguments_are_one_line_naming_them(args, kw, words):
    if not words:
        plan(*args, **kw)
        return
    with pytest.raises(ParameterError) as exc:
        plan(*args, **kw)
    assert all(w in str(exc.value) for w in words), str(exc.value)
    assert '\n' not in str(exc.value)


def test_a_time_base_the_suite_cannot_have_is_refused_before_start(tmp_path):
    """use_sim_time true with a driver of ours and no /clock stamps everything 0; false while
    the controller owns /clock mixes two time bases; lockstep needs a driver that steps."""
    sim = write_yaml(tmp_path / 'sim.yaml', use_sim_time=True)
    wall = write_yaml(tmp_path / 'wall.yaml', use_sim_time=False)
    lock = write_yaml(tmp_path / 'lock.yaml', time_mode='lockstep')
    for args, kw, words in [
            (('ed.yaml', f'external.yaml,{sim}'), {'arm_driver': 'mock'},
             ['use_sim_time', 'nothing publishes /clock']),
            (('ed.yaml', wall), {}, ['use_sim_time', 'wall time']),
            (('ed.yaml', f'external.yaml,{lock}'), {'arm_driver': 'mock'}, ['lockstep'])]:
        with pytest.raises(ParameterError) as exc:
            plan(*args, **kw)
        assert all(w in str(exc.value) for w in words), str(exc.value)
    # agreeing explicit values are taken as given, by every node but a controller that
    # publishes /clock (its node clock stays on wall time; it stamps step * dt)
    for p in (plan('ed.yaml', sim), plan('ed.yaml', use_sim_time='true')):
        nodes = by_name(p)
        assert {n: overrides(v)['use_sim_time'] for n, v in nodes.items()} == {
            **dict.fromkeys(nodes, True), 'controller': False}
    # an external arm with no driver of ours, in a simulator that owns /clock: every node,
    # robot_state_publisher too, on that clock (it used to stay on wall time)
    nodes = by_name(plan('ed.yaml', 'external.yaml', use_sim_time='true'))
    assert {overrides(n)['use_sim_time'] for n in nodes.values()} == {True}
    with pytest.raises(ParameterError, match='nothing publishes /clock'):
        plan('ed.yaml', 'external.yaml', arm_driver='mock', use_sim_time='true')
    with pytest.raises(ParameterError, match='use_sim_time'):
        plan('ed.yaml', use_sim_time='yes')


def test_the_launch_file_is_a_thin_shell_over_launching():
    """Its node list, parameters and conditions come from launching.plan only."""
    with open(os.path.join(REPO, 'launch', 'arm_selforg.launch.py'), encoding='utf-8') as fh:
        text = fh.read()
    assert 'launching.plan(' in text and 'Shutdown(' in text
    for word in ('IfCondition', "'targets'", "'controller'", "{'use_sim_time'"):
        assert word not in text, word


def launch_file_text(name):
    with open(os.path.join(REPO, 'launch', name), encoding='utf-8') as fh:
        return fh.read()


def test_both_launch_files_take_one_set_of_arguments_with_one_meaning():
    """ros2_control.launch.py is arm_selforg.launch.py with other defaults: the same arguments
    (launching.ARGUMENTS) build the same node list through launching.plan (issue 20, item 7)."""
    for name in ('arm_selforg.launch.py', 'ros2_control.launch.py'):
        text = launch_file_text(name)
        assert 'launching.ARGUMENTS' in text, name
        assert "Node(package='arm_selforg'" not in text and "'external.yaml'" not in text, name
    assert 'launching.plan(' in launch_file_text('arm_selforg.launch.py')
    assert 'arm_selforg.launch.py' in launch_file_text('ros2_control.launch.py')   # includes it
    ros2_control = plan(**launching.defaults(**launching.ROS2_CONTROL_DEFAULTS))
    same = plan(**launching.defaults(overlay='external.yaml', ros2_control='true'))
    assert ros2_control == same
    # the suite's part is what arm_selforg.launch.py starts for those files
    suite = plan('ed.yaml', 'external.yaml')
    assert [n for n in ros2_control.nodes if n.package != 'controller_manager'] == suite.nodes
    assert ros2_control.files == suite.files
    assert {n.executable for n in ros2_control.nodes} - {n.executable for n in suite.nodes} == \
        {'ros2_control_node', 'spawner'}
    # config and overlay mean the same in both: a preset, then the overlay, bare names found
    # in the package's config/ (the ros2_control file used to take paths only)
    a = plan(**launching.defaults(config='tp.yaml', overlay='external.yaml'))
    b = plan(**launching.defaults(**launching.ROS2_CONTROL_DEFAULTS, config='tp.yaml'))
    assert a.files == b.files == [os.path.join(REPO, 'config', f)
                                  for f in ('tp.yaml', 'external.yaml')]
    # ros2_control is the arm: only for an external arm, and no driver of ours beside it
    for kw in ({'overlay': ''}, {'arm_driver': 'mock'}):
        with pytest.raises(ParameterError, match='ros2_control'):
            plan(**launching.defaults(**{**launching.ROS2_CONTROL_DEFAULTS, **kw}))
    with pytest.raises(KeyError):
        launching.defaults(overlays='x.yaml')


def test_the_namespace_argument_puts_every_node_in_it():
    """namespace:=a (issue 23, item 5: it was ignored): the plan carries /a, the launch file
    pushes it for every node, robot_state_publisher prefixes the frames as the suite does."""
    assert plan('ed.yaml').namespace == '/'
    for given in ('a', '/a', '/a/'):
        p = plan('ed.yaml', namespace=given)
        assert p.namespace == '/a'
        assert overrides(by_name(p)['robot_state_publisher'])['frame_prefix'] == 'a/'
    assert 'frame_prefix' not in overrides(by_name(plan('ed.yaml'))['robot_state_publisher'])
    assert plan(**launching.defaults(**launching.ROS2_CONTROL_DEFAULTS,
                                     namespace='x/y')).namespace == '/x/y'
    for bad in ('1a', 'a b', 'a//b', 'a-b'):
        with pytest.raises(ParameterError, match='namespace') as exc:
            plan('ed.yaml', namespace=bad)
        assert '\n' not in str(exc.value)
    text = launch_file_text('arm_selforg.launch.py')
    assert 'PushRosNamespace(plan.namespace)' in text and 'GroupAction(' in text


# --- the real launch file (where ros2 launch is installed) ---------------------------------
def _have_launch() -> str:
    for module in ('launch_ros', 'launch'):
        spec = importlib.util.find_spec(module)
        if spec is None or spec.origin is None:      # a namespace package: the repo's launch/
            return f'{module} is not installed (no ros2 launch here: PyPI has no wheels)'
    return ''


RUN_LAUNCH = '''
import sys
from launch import LaunchDescription, LaunchService
from launch.actions import IncludeLaunchDescription
from launch.launch_description_sources import PythonLaunchDescriptionSource
path, *args = sys.argv[1:]
service = LaunchService(argv=args)
service.include_launch_description(LaunchDescription([IncludeLaunchDescription(
    PythonLaunchDescriptionSource(path),
    launch_arguments=[tuple(a.split(':=', 1)) for a in args])]))
sys.exit(service.run())
'''
"""``ros2 launch FILE name:=value ...`` as ros2launch does it (LaunchService)."""


@pytest.fixture(scope='module')
def installed_package(tmp_path_factory):
    reason = _have_launch()
    if reason:
        pytest.skip(reason)
    base = tmp_path_factory.mktemp('launch_ws')
    copy_sources(str(base / 'src' / 'arm_selforg'))
    colcon = os.path.join(os.path.dirname(sys.executable), 'colcon')
    res = subprocess.run([colcon, '--log-base', str(base / 'log'), 'build', '--base-paths',
                          str(base / 'src'), '--build-base', str(base / 'build'),
                          '--install-base', str(base / 'install')],
                         cwd=base, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-2000:]
    return base / 'install' / 'arm_selforg'


def launch(env, prefix, log, *args):
    import glob
    env = dict(env, AMENT_PREFIX_PATH=os.pathsep.join([str(prefix), env.get(
        'AMENT_PREFIX_PATH', '')]), PYTHONPATH=os.pathsep.join(
        glob.glob(str(prefix / 'lib' / 'python*' / 'site-packages')) + sys.path[1:]))
    path = prefix / 'share' / 'arm_selforg' / 'launch' / 'arm_selforg.launch.py'
    with open(log, 'w', encoding='utf-8') as out:
        return subprocess.Popen([sys.executable, '-c', RUN_LAUNCH, str(path), *args], env=env,
                                stdout=out, stderr=subprocess.STDOUT, start_new_session=True)


def suite_children(proc):
    try:
        return [c for c in psutil.Process(proc.pid).children(recursive=True)
                if 'arm_selforg' in ' '.join(c.cmdline())]
    except psutil.NoSuchProcess:
        return []


@pytest.mark.ros
@pytest.mark.slow
def test_the_launch_file_starts_preset_and_overlay_and_a_dying_node_stops_all(
        installed_package, ros_env, tmp_path):
    log = tmp_path / 'launch.log'
    proc = launch(ros_env, installed_package, log, 'config:=tp.yaml',
                  'overlay:=external.yaml', 'arm_driver:=mock')
    try:
        assert wait_for(lambda: len(suite_children(proc)) >= 4, timeout=120), log.read_text()
        children = suite_children(proc)
        cmd = {c.pid: ' '.join(c.cmdline()) for c in children}
        assert all('tp.yaml' in c and 'external.yaml' in c for c in cmd.values()), cmd
        controller = next(c for c in children if 'lib/arm_selforg/controller' in cmd[c.pid])
        time.sleep(3)
        controller.send_signal(signal.SIGKILL)          # a required node dies
        proc.wait(timeout=60)
        gone, alive = psutil.wait_procs(children, timeout=20)
        assert not alive, f'orphans: {alive}\n{log.read_text()[-3000:]}'
        assert 'was required: shutting down' in log.read_text()
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)


@pytest.mark.ros
@pytest.mark.slow
def test_the_launch_file_refuses_a_bad_file_and_starts_nothing(installed_package, ros_env,
                                                               tmp_path):
    log = tmp_path / 'launch.log'
    proc = launch(ros_env, installed_package, log, 'config:=ed.yaml', 'overlay:=./nope.yaml',
                  'robot_state_publisher:=false')
    assert proc.wait(timeout=60) != 0
    text = log.read_text()
    assert 'nope.yaml' in text and 'process started' not in text, text[-2000:]
