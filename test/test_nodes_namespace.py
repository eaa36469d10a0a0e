"""Two suites in one ROS domain, in namespaces /suite_a and /suite_b: each follows its own
clock (<ns>/clock, also rclpy's use_sim_time clock) and frames (<ns>/base_link), and neither
disturbs the other (issue 11: namespaced suites shared one global /clock), also when
``arm_selforg up --namespace`` starts them (issue 23, item 5)."""
import json
import subprocess
import sys

import pytest

from common import wait_for
from nodes_helpers import CONFIG, Probe, log_text, start_node, stop

pytestmark = pytest.mark.ros


def test_namespaced_suites_keep_their_own_clock_and_frames(ros_env, tmp_path):
    from geometry_msgs.msg import PointStamped, PoseArray
    from rosgraph_msgs.msg import Clock
    from arm_selforg.nodes.clocks import ns_of
    from arm_selforg.nodes.qos import qos_latched
    probe = Probe(ros_env)
    for ns in ('suite_a', 'suite_b'):
        probe.subscribe(Clock, f'/{ns}/clock')
        probe.subscribe(PointStamped, f'/{ns}/hand')
        probe.subscribe(PoseArray, f'/{ns}/targets', qos_latched(1000))
    probe.subscribe(Clock, '/clock')
    procs, summaries = [], {}
    for ns, mode in (('suite_a', 'lockstep'), ('suite_b', 'realtime')):
        d = tmp_path / ns
        d.mkdir()
        summaries[ns] = d / 'metrics.json'
        remap = {'__ns': f'/{ns}'}
        procs += [start_node('targets', ros_env, d, remaps=remap,
                             params={'time_mode': mode, 'use_sim_time': 'true'}),
                  start_node('metrics', ros_env, d, remaps=remap,
                             params={'summary_file': str(summaries[ns])}),
                  start_node('controller', ros_env, d, remaps=remap,
                             params={'time_mode': mode})]

    def summary(ns):
        try:
            return json.loads(summaries[ns].read_text())
        except (OSError, ValueError):
            return {}
    try:
        assert wait_for(lambda: summary('suite_a').get('steps', 0) >= 2000 and
                        summary('suite_b').get('steps', 0) >= 200, timeout=120), \
            [log_text(p)[-1500:] for p in procs]
        for ns in ('suite_a', 'suite_b'):
            s = summary(ns)
            assert s['missed_steps'] == 0 and s['stray_rows'] == 0 and s['segments'] == 1, s
            assert s['rejected'] == 0 and s['out_of_order'] == 0, s
            hands = probe.messages(f'/{ns}/hand')
            assert hands and {m.header.frame_id for m in hands} == {f'{ns}/base_link'}
            targets = probe.messages(f'/{ns}/targets')
            assert targets and {m.header.frame_id for m in targets} == {f'{ns}/base_link'}
            assert probe.messages(f'/{ns}/clock')
        assert probe.messages('/clock') == []          # nobody publishes the global clock
        # suite_b's targets stamp on suite_b's sim time (use_sim_time follows <ns>/clock):
        # seconds since its start, not wall time (1.7e9 s)
        stamps = [ns_of(m.header.stamp) * 1e-9 for m in probe.messages('/suite_b/targets')]
        assert max(stamps) < 1e6, stamps[-3:]
        for p in procs:
            assert p.poll() is None, log_text(p)[-2000:]
    finally:
        codes = stop(*procs)
        probe.close()
    assert codes == [0] * len(procs), [log_text(p)[-2000:] for p in procs]


def test_up_namespace_runs_two_suites_side_by_side(ros_env, tmp_path):
    """Two ``up --namespace`` runs at once in one domain, each recording its own suite:
    each sees only its own steps (one segment, nothing stray or missed), and nothing is
    published on the root's topics."""
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    probe = Probe(ros_env)
    probe.subscribe(Clock, '/clock')
    probe.subscribe(JointState, '/joint_states')
    probe.subscribe(Clock, '/suite_b/clock')
    runs = {}
    for ns in ('suite_a', 'suite_b'):
        runs[ns] = subprocess.Popen(
            [sys.executable, '-m', 'arm_selforg', 'up', '--namespace', ns, '--config',
             f'{CONFIG}/ed.yaml', '--set', 'time_mode=lockstep', '--duration', '4',
             '--json', str(tmp_path / f'{ns}.json'), '--record', str(tmp_path / ns)],
            env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        outs = {ns: p.communicate(timeout=240)[0] for ns, p in runs.items()}
        for ns, p in runs.items():
            assert p.returncode == 0, outs[ns][-3000:]
            assert f'namespace /{ns}' in outs[ns]
            s = json.loads((tmp_path / f'{ns}.json').read_text())
            assert s['steps'] > 400, s
            assert s['missed_steps'] == 0 and s['stray_rows'] == 0 and s['segments'] == 1, s
            assert s['rejected'] == 0 and s['out_of_order'] == 0, s
            bag = tmp_path / ns
            meta = (bag / 'metadata.yaml').read_text()
            assert f'/{ns}/controller/internals' in meta and f'/{ns}/clock' in meta, meta
        assert probe.messages('/suite_b/clock')
        assert probe.messages('/clock') == [] and probe.messages('/joint_states') == []
    finally:
        for p in runs.values():
            if p.poll() is None:
                p.kill()
        probe.close()


def test_up_refuses_a_namespace_ros_would_refuse():
    res = subprocess.run([sys.executable, '-m', 'arm_selforg', 'up', '--no-record',
                          '--namespace', '2a', '--config', f'{CONFIG}/ed.yaml'],
                         capture_output=True, text=True, timeout=60)
    assert res.returncode == 2, res.stderr
    assert "--namespace '2a'" in res.stderr and 'Traceback' not in res.stderr
