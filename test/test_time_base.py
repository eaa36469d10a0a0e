"""One time base for the suite however it is started: nodes started the README's ``ros2 run``
way (each with a config/*.yaml and nothing else) run on the controller's /clock when it
publishes one and on wall time when it does not (graph.parameters.use_sim_time); a given
use_sim_time that mixes time bases is a warning in a node and an error in ``up`` (the launch
file's side: test_launch.py)."""
import subprocess
import sys

import pytest

from arm_selforg.graph import parameters as gp
from arm_selforg.graph.topics import TOPIC_JOINT_STATES, TOPIC_TARGETS

from common import wait_for
from nodes_helpers import CONFIG, Probe, log_text, start_node, stop

WALL_S = 1.0e9
"""Any stamp past this many seconds is wall time (2001 on); sim time here is a few seconds."""


def test_the_rule_and_its_problems():
    sim = {'publish_clock': True}
    wall = {'publish_clock': False, 'arm_interface': 'external', 'arm_driver': 'mock'}
    assert [gp.use_sim_time(n, sim) for n in ('targets', 'metrics', 'controller')] == \
        [True, True, False]
    assert not any(gp.use_sim_time(n, wall) for n in gp.SUITE_NODES)
    assert gp.time_base_problem('targets', sim, False)          # wall time beside /clock
    assert gp.time_base_problem('controller', sim, False) is None   # stamps k * dt anyway
    assert gp.time_base_problem('mock_arm_driver', wall, True)  # nobody publishes /clock
    # a driver of someone else's (a simulator) may own /clock: not refused
    assert gp.time_base_problem('targets', dict(wall, arm_driver='none'), True) is None


def test_up_refuses_a_use_sim_time_that_mixes_time_bases(tmp_path):
    for extra, word in [(['--set', 'use_sim_time=false'], 'wall time'),
                        (['--config', f'{CONFIG}/external.yaml', '--mock-driver', '--set',
                          'use_sim_time=true'], 'nothing publishes /clock'),
                        (['--set', 'use_sim_time=3'], 'true or false')]:
        res = subprocess.run([sys.executable, '-m', 'arm_selforg', 'up', '--no-record',
                              '--config', f'{CONFIG}/ed.yaml', *extra],
                             capture_output=True, text=True, timeout=60)
        assert res.returncode == 2, res.stderr
        assert 'use_sim_time' in res.stderr and word in res.stderr, res.stderr
        assert 'Traceback' not in res.stderr and 'started' not in res.stderr


@pytest.mark.ros
def test_ros2_run_with_a_preset_puts_every_stamp_on_the_controllers_clock(ros_env, tmp_path):
    """targets, controller and metrics each started with config/ed.yaml only: the objects are
    stamped in sim time like joint_states (before, targets stamped wall time)."""
    from geometry_msgs.msg import PoseArray
    from sensor_msgs.msg import JointState
    from arm_selforg.nodes.qos import qos_latched
    probe = Probe(ros_env, 'time_probe')
    probe.subscribe(JointState, TOPIC_JOINT_STATES)
    probe.subscribe(PoseArray, TOPIC_TARGETS, qos_latched(1))
    procs = [start_node(n, ros_env, tmp_path) for n in ('targets', 'controller', 'metrics')]
    try:
        def stamped():
            js = probe.messages(TOPIC_JOINT_STATES)
            tg = [m for m in probe.messages(TOPIC_TARGETS) if m.header.stamp.sec or
                  m.header.stamp.nanosec]
            return len(js) > 50 and len(tg) > 50
        assert wait_for(stamped, timeout=90), [log_text(p)[-1500:] for p in procs]
        values = {n: probe.get_parameters(n, 'use_sim_time')[0]
                  for n in ('targets', 'controller', 'metrics')}
    finally:
        codes = stop(*procs)
        probe.close()
    assert codes == [0, 0, 0], [log_text(p)[-1500:] for p in procs]
    assert values == {'targets': True, 'controller': False, 'metrics': True}
    last_js = probe.messages(TOPIC_JOINT_STATES)[-1].header.stamp
    last_tg = probe.messages(TOPIC_TARGETS)[-1].header.stamp
    assert last_js.sec < WALL_S and 0 < last_tg.sec + last_tg.nanosec * 1e-9 < WALL_S
    assert abs((last_tg.sec - last_js.sec)) < 30        # the same clock, seconds apart at most
    assert 'use_sim_time true: the controller publishes /clock' in log_text(procs[0])


@pytest.mark.ros
def test_a_node_warns_when_its_given_use_sim_time_mixes_time_bases(ros_env, tmp_path):
    external = f'{CONFIG}/external.yaml'
    procs = [start_node('targets', ros_env, tmp_path, params={'use_sim_time': 'false'}),
             start_node('mock_arm_driver', ros_env, tmp_path, extra_files=[external],
                        params={'use_sim_time': 'true', 'clock_timeout': 3.0})]
    try:
        said = wait_for(lambda: 'wall time' in log_text(procs[0]) and
                        'nothing publishes /clock' in log_text(procs[1]), timeout=60)
        # and at run time: still no /clock after its clock_timeout, its stamps are 0
        late = said and wait_for(
            lambda: 'no /clock came in 3 s (clock_timeout)' in log_text(procs[1]), timeout=60)
    finally:
        codes = stop(*procs)
    assert said and late, [log_text(p)[-1500:] for p in procs]
    assert codes == [0, 0], [log_text(p)[-1500:] for p in procs]   # a warning: they run as told


@pytest.mark.ros
def test_external_overlay_keeps_the_ros2_run_driver_on_wall_time(ros_env, tmp_path):
    from rclpy.clock import Clock
    from sensor_msgs.msg import JointState
    probe = Probe(ros_env, 'wall_probe')
    probe.subscribe(JointState, TOPIC_JOINT_STATES)
    procs = [start_node('mock_arm_driver', ros_env, tmp_path,
                        extra_files=[f'{CONFIG}/external.yaml'])]
    try:
        assert wait_for(lambda: len(probe.messages(TOPIC_JOINT_STATES)) > 5, timeout=60), \
            log_text(procs[0])[-1500:]
        value = probe.get_parameters('mock_arm_driver', 'use_sim_time')[0]
    finally:
        codes = stop(*procs)
        probe.close()
    assert codes == [0], log_text(procs[0])[-1500:]
    assert value is False
    stamp = probe.messages(TOPIC_JOINT_STATES)[-1].header.stamp
    assert abs(stamp.sec - Clock().now().nanoseconds * 1e-9) < 60   # wall time, not 0
