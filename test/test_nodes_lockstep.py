"""Lockstep through the graph: the same seed and YAML give a bit-identical joint_states
stream across runs, equal to the core engine's trajectory, and metrics equal to the engine's
Eq. (9) statistics."""
import json
import math

import pytest

from arm_selforg.core.config import preset
from arm_selforg.core.engine import run as engine_run
from arm_selforg.graph.topics import TOPIC_INTERNALS, TOPIC_JOINT_STATES

from common import wait_for
from nodes_helpers import Probe, log_text, start_node, stop, write_yaml

pytestmark = pytest.mark.ros

STEPS = 1500


def lockstep_run(env, folder, tag):
    """targets + controller + metrics in lockstep for STEPS steps; the recorded
    joint_states as tuples and the metrics summary."""
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray
    folder.mkdir()
    extra = write_yaml(folder / 'lockstep.yaml', time_mode='lockstep', max_steps=STEPS,
                       wait_for_subscribers=2)
    probe = Probe(env, f'probe_{tag}')
    probe.subscribe(JointState, TOPIC_JOINT_STATES)
    probe.subscribe(Float64MultiArray, TOPIC_INTERNALS)
    summary = folder / 'metrics.json'
    procs = [start_node('metrics', env, folder, extra_files=[extra],
                        params={'use_sim_time': 'true', 'summary_file': str(summary)}),
             start_node('targets', env, folder, extra_files=[extra],
                        params={'use_sim_time': 'true'}),
             start_node('controller', env, folder, extra_files=[extra])]
    try:
        done = wait_for(lambda: len(probe.messages(TOPIC_INTERNALS)) >= STEPS, timeout=90)
        assert done, [log_text(p)[-1500:] for p in procs]
        # metrics has its own queue: wait until its summary shows every step
        assert wait_for(lambda: summary.exists() and
                        json.loads(summary.read_text())['steps'] >= STEPS, timeout=30)
    finally:
        codes = stop(*procs)
        probe.close()
    assert codes == [0, 0, 0], [log_text(p)[-1500:] for p in procs]
    js = [((m.header.stamp.sec, m.header.stamp.nanosec), tuple(m.position), tuple(m.velocity))
          for m in probe.messages(TOPIC_JOINT_STATES)]
    return js, json.loads(summary.read_text())


def test_lockstep_is_bit_identical_and_equals_the_engine(ros_env, tmp_path):
    first, summary1 = lockstep_run(ros_env, tmp_path / 'a', 'a')
    second, summary2 = lockstep_run(ros_env, tmp_path / 'b', 'b')
    assert len(first) == STEPS
    assert first == second                    # bit-identical: exact float equality
    # stamps are exactly k * dt
    assert [s for s, _, _ in first[:3]] == [(0, 0), (0, 10_000_000), (0, 20_000_000)]
    # the graph reproduces the ensemble engine bit for bit: the same equations, the same
    # transcendentals (core/kernels.py), the object velocity unused by Euler
    params = preset('ED')
    ref = engine_run(params, STEPS, trace_every=1, trace_rows=STEPS)
    col = ref.columns
    assert [p[0] for _, p, _ in first] == list(ref.trace[:, col['alpha']])
    assert [p[1] for _, p, _ in first] == [math.pi - b for b in ref.trace[:, col['beta']]]
    # metrics (from controller/internals only) gives the Eq. (9) numbers of the same steps
    for summary in (summary1, summary2):
        assert summary['steps'] == STEPS and summary['missed_steps'] == 0
        assert summary['p_close'] == ref.p_close
        assert summary['episodes'] == ref.n_episodes >= 1
        assert summary['final'] is True
