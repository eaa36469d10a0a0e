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


def lockstep_run(env, folder, tag, config='ed.yaml', probe_topics=(), until=None,
                 **overrides):
    """targets + controller + metrics in lockstep for STEPS steps; the recorded
    joint_states as tuples and the metrics summary (and the probe, closed, when
    ``probe_topics`` lists (type, topic, qos) to record as well; ``until(probe)`` is waited
    for before the nodes stop)."""
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray
    folder.mkdir()
    extra = write_yaml(folder / 'lockstep.yaml', time_mode='lockstep', max_steps=STEPS,
                       wait_for_subscribers=2, **overrides)
    probe = Probe(env, f'probe_{tag}')
    probe.subscribe(JointState, TOPIC_JOINT_STATES)
    probe.subscribe(Float64MultiArray, TOPIC_INTERNALS)
    for msg_type, topic, qos in probe_topics:
        probe.subscribe(msg_type, topic, qos)
    summary = folder / 'metrics.json'
    procs = [start_node('metrics', env, folder, config=config, extra_files=[extra],
                        params={'use_sim_time': 'true', 'summary_file': str(summary)}),
             start_node('targets', env, folder, config=config, extra_files=[extra],
                        params={'use_sim_time': 'true'}),
             start_node('controller', env, folder, config=config, extra_files=[extra])]
    try:
        # both streams: the probe's executor takes their queues in its own order, so on a
        # busy machine one can be complete while the other is still behind (seen: 1340 of
        # 1500 joint_states once the internals were all in, load 3)
        done = wait_for(lambda: len(probe.messages(TOPIC_INTERNALS)) >= STEPS and
                        len(probe.messages(TOPIC_JOINT_STATES)) >= STEPS, timeout=90)
        assert done, [log_text(p)[-1500:] for p in procs]
        # metrics has its own queue: wait until its summary shows every step
        assert wait_for(lambda: summary.exists() and
                        json.loads(summary.read_text())['steps'] >= STEPS, timeout=30)
        if until is not None:       # discovery of late publishers can lag on a busy machine
            assert wait_for(lambda: until(probe), timeout=60)
    finally:
        codes = stop(*procs)
        probe.close()
    assert codes == [0, 0, 0], [log_text(p)[-1500:] for p in procs]
    js = [((m.header.stamp.sec, m.header.stamp.nanosec), tuple(m.position), tuple(m.velocity))
          for m in probe.messages(TOPIC_JOINT_STATES)]
    if probe_topics:
        return js, json.loads(summary.read_text()), probe, procs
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


def test_lockstep_with_noise_equals_the_engine(ros_env, tmp_path):
    """Noise on (velocities and sensed objects): the controller draws the engine's numbers
    (core/noise.py: a counter hash of the run's key and the step), so the graph still gives
    the engine's joint angles bit for bit, and they differ from the noise-free run."""
    noise = dict(sigma_v=0.3, sigma_x=0.02, noise_seed=3)
    js, summary = lockstep_run(ros_env, tmp_path / 'n', 'n', **noise)
    assert len(js) == STEPS
    ref = engine_run(preset('ED', **noise), STEPS, trace_every=1, trace_rows=STEPS)
    col = ref.columns
    assert [p[0] for _, p, _ in js] == list(ref.trace[:, col['alpha']])
    assert [p[1] for _, p, _ in js] == [math.pi - b for b in ref.trace[:, col['beta']]]
    assert summary['p_close'] == ref.p_close
    free = engine_run(preset('ED'), STEPS, trace_every=1, trace_rows=STEPS)
    assert js[-1][1][0] != free.trace[-1, col['alpha']]


def test_a_live_runaway_is_flagged_where_the_engine_flags_it(ros_env, tmp_path):
    """TP with s_v = 0.01 (f_limit -0.47 1/s) runs away within the run: metrics reports the
    engine's first step and count, latches metrics/runaway true, sends the event once, and the
    controller and metrics warn."""
    from std_msgs.msg import Bool, String
    from arm_selforg.core import following as fl
    from arm_selforg.graph.topics import TOPIC_EPISODES, TOPIC_RUNAWAY
    from arm_selforg.nodes.qos import qos_latched

    def flagged(probe):
        return any(m.data for m in probe.messages(TOPIC_RUNAWAY)) and \
            any('runaway' in m.data for m in probe.messages(TOPIC_EPISODES))
    _, summary, probe, procs = lockstep_run(
        ros_env, tmp_path / 'r', 'r', config='tp.yaml', s_v=0.01, until=flagged,
        probe_topics=[(Bool, TOPIC_RUNAWAY, qos_latched(1)),
                      (String, TOPIC_EPISODES, qos_latched(100))])
    ref = engine_run(preset('TP', s_v=0.01), STEPS)
    assert ref.runaway and summary['runaway'] is True
    assert summary['runaway_step'] == ref.stats[fl.RUNAWAY_AT] - 1
    assert summary['runaway_rows'] == ref.stats[fl.RUNAWAY_STEPS] > 0
    assert summary['runaway_t'] == pytest.approx(ref.runaway_t)
    assert [m.data for m in probe.messages(TOPIC_RUNAWAY)][-1] is True
    events = [json.loads(m.data) for m in probe.messages(TOPIC_EPISODES)]
    runaway = [e for e in events if e['event'] == 'runaway']
    assert len(runaway) == 1 and runaway[0]['step'] == summary['runaway_step']
    assert runaway[0]['f'] < runaway[0]['f_limit']
    logs = {name: log_text(p) for name, p in zip(('metrics', 'targets', 'controller'), procs)}
    assert 'below the stability limit' in logs['controller']
    assert 'runaway since t =' in logs['metrics'] and 'RUNAWAY from t =' in logs['metrics']


def test_live_metrics_with_the_gap_criterion_equal_the_engine(ros_env, tmp_path):
    """criterion gap (tau_gap 0.5 s) in the file: the metrics node merges the gaps as the
    engine does, from the same rows."""
    _, summary = lockstep_run(ros_env, tmp_path / 'g', 'g', criterion='gap', tau_gap=0.5)
    ref = engine_run(preset('ED', criterion='gap', tau_gap=0.5), STEPS)
    plain = engine_run(preset('ED'), STEPS)
    assert summary['steps'] == STEPS and summary['gap_steps'] == 50
    assert summary['p_close'] == ref.p_close and summary['episodes'] == ref.n_episodes >= 1
    assert summary['following_steps'] > plain.stats[1] and \
        ref.n_episodes < plain.n_episodes       # a gap of 0.33 s was merged
