"""Issue 23 with ROS: the replay clock, a live change that would stall the arm, arguments a
node does not use, the preset note and the clock's name under a namespace."""
import os
import signal
import subprocess
import sys
import time

import pytest

from arm_selforg.bag import BagWriter, qos_profile

from bag_helpers import TS, cdr, joint_state_msg
from common import wait_for
from nodes_helpers import CONFIG, Probe, log_text, start_node, stop
from variant_helpers import OVERFLOW_VARIANT

pytestmark = pytest.mark.ros


def clock_msg(t: float) -> bytes:
    Clock = TS.types['rosgraph_msgs/msg/Clock']
    Time = TS.types['builtin_interfaces/msg/Time']
    sec = int(t)
    return cdr('rosgraph_msgs/msg/Clock',
               Clock(clock=Time(sec=sec, nanosec=int(round((t - sec) * 1e9)))))


def test_player_replays_the_bags_own_clock_for_a_sim_time_subscriber(ros_env, tmp_path):
    """A bag of a sim-time run: /clock and joint_states stamped 0 .. 4 s, received (log time)
    at wall time 1.8e9 s. A subscriber on sim time sees each joint_states within 0.5 s of its
    clock (the player published the log times as /clock: 1.8e9 s against 1.2 s)."""
    from rclpy.parameter import Parameter
    from sensor_msgs.msg import JointState
    bag = tmp_path / 'sim'
    wall0 = 1_800_000_000 * 10**9
    with BagWriter(str(bag)) as w:
        w.add_topic('/clock', 'rosgraph_msgs/msg/Clock', [qos_profile()])
        w.add_topic('/joint_states', 'sensor_msgs/msg/JointState', [qos_profile()])
        for k in range(400):
            ns = wall0 + k * 10**7
            w.write('/clock', clock_msg(0.01 * k), ns, ns)
            w.write('/joint_states', joint_state_msg(0.01 * k, [0.0, 1.0], [0.0, 0.0]),
                    ns + 1000, ns + 1000)
    probe = Probe(ros_env)
    try:
        probe.node.set_parameters([Parameter('use_sim_time', value=True)])
        lags = []

        def on_js(msg):
            now = probe.node.get_clock().now().nanoseconds
            stamp = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
            if now > 0:
                lags.append(abs(now - stamp) * 1e-9)
        probe.node.create_subscription(JointState, '/joint_states', on_js, 100)
        r = subprocess.run([sys.executable, '-m', 'arm_selforg', 'play', str(bag),
                            '--wait-for-subscribers', '1', '--wait-timeout', '30',
                            '--delay', '1.0'], env=ros_env, capture_output=True, text=True,
                           timeout=120)
        assert r.returncode == 0, r.stderr[-2000:]
        assert 'the recorded one' in r.stderr, r.stderr[-2000:]
        wait_for(lambda: len(lags) > 300, timeout=10)
        assert len(lags) > 300 and max(lags) < 0.5, (len(lags), max(lags or [0]))
    finally:
        probe.close()


def test_a_live_change_that_would_stall_the_arm_is_refused(ros_env, tmp_path):
    """set_parameters of a degenerate value (U_m = 5e-324 was accepted, then every step was
    non-finite) or of a value under which the arm's state overflows within 1000 steps is
    refused with its reason; the arm keeps stepping and takes a sane change."""
    from std_msgs.msg import Float64MultiArray
    folder = tmp_path / 'plugins'
    folder.mkdir()
    (folder / 'ov_variant.py').write_text(OVERFLOW_VARIANT)
    preset = folder / 'ov_variant.yaml'
    preset.write_text('/**:\n  ros__parameters:\n    variant: ov_variant\n    kappa_v: 2.8\n'
                      '    s_v: 1.0\n    rate: 0.0\n')
    env = dict(ros_env, PYTHONPATH=os.pathsep.join([str(folder)] + [
        p for p in os.environ.get('PYTHONPATH', '').split(os.pathsep) if p]))
    targets = start_node('targets', env, tmp_path, config=str(preset))
    controller = start_node('controller', env, tmp_path, config=str(preset))
    probe = Probe(ros_env)
    try:
        probe.subscribe(Float64MultiArray, '/controller/internals')
        wait_for(lambda: len(probe.messages('/controller/internals')) > 20, timeout=180)
        (u_m,) = probe.set_parameters('controller', U_m=5e-324)
        # rclpy's descriptor range answers first: 'Parameter U_m out of range Min: 1e-06 ...'
        assert not u_m.successful and 'U_m' in u_m.reason and '1e-06' in u_m.reason
        (fast,) = probe.set_parameters('controller', rate=1000.0)
        assert not fast.successful and 'would stall' in fast.reason, fast.reason
        assert probe.get_parameters('controller', 'rate') == [0.0]
        (slow,) = probe.set_parameters('controller', rate=0.01)
        assert slow.successful, slow.reason
        n = len(probe.messages('/controller/internals'))
        wait_for(lambda: len(probe.messages('/controller/internals')) > n + 50, timeout=30)
        assert 'non-finite' not in log_text(controller)
    finally:
        probe.close()
        codes = stop(controller, targets)
    assert codes == [0, 0], log_text(controller)[-3000:]


def test_a_node_names_what_it_ignores_and_only_its_own_preset_changes(ros_env, tmp_path):
    """`targets --params-file x.yaml` (no --ros-args) warns naming the arguments; a -p U_m
    is noted by the controller, which uses it, not by targets; in namespace /a the metrics
    node names /a/clock as its clock."""
    ed = os.path.join(CONFIG, 'ed.yaml')
    logs = {}
    procs = {}
    cmds = {
        'targets': ['--params-file', 'x.yaml', '--ros-args', '--params-file', ed,
                    '-p', 'U_m:=20.0'],
        'controller': ['--ros-args', '--params-file', ed, '-p', 'U_m:=20.0'],
        'metrics': ['--ros-args', '--params-file', ed, '-r', '__ns:=/a'],
    }
    for name, args in cmds.items():
        logs[name] = open(tmp_path / f'{name}.log', 'w+', encoding='utf-8')
        procs[name] = subprocess.Popen([sys.executable, '-m', f'arm_selforg.nodes.{name}',
                                        *args], env=ros_env, stdout=logs[name],
                                       stderr=subprocess.STDOUT, start_new_session=True)

    def text(name):
        return (tmp_path / f'{name}.log').read_text()
    try:
        wait_for(lambda: 'differs from the ED preset' in text('controller') and
                 'use_sim_time true' in text('metrics') and 'use_sim_time' in text('targets'),
                 timeout=120)
        time.sleep(1.0)
    finally:
        for p in procs.values():
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGINT)
        for p in procs.values():
            p.wait(30)
    assert 'ignored arguments --params-file x.yaml' in text('targets'), text('targets')
    assert 'differs from the' not in text('targets'), text('targets')
    assert 'U_m = 20.0 (ED preset 17.0)' in text('controller')
    assert 'ignored arguments' not in text('controller')
    assert 'the controller publishes /a/clock' in text('metrics'), text('metrics')
