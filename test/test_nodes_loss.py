"""Real time loses nothing to a stalled reader: the suite's keep-last publishers keep
qos.STALL_S seconds of history (arm_selforg.nodes.qos.history_depth), so a recorder that
gets no CPU for seconds still records every message (bench_loss.py measures it on a busy
machine)."""
import json
import os
import subprocess
import sys

import psutil
import pytest

from arm_selforg.bag import BagReader

from common import wait_for

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
STREAMS = ('/joint_states', '/hand', '/controller/internals', '/clock', '/targets')


def test_history_depth_holds_stall_seconds_at_the_topic_rate():
    from arm_selforg.nodes.qos import MAX_DEPTH, STALL_S, history_depth
    assert STALL_S >= 6.0          # a stall plus two of Fast DDS's 3 s heartbeat periods
    assert history_depth(100.0) == 1000                 # the suite's 100 Hz streams
    assert history_depth(10.0) == 100                   # markers, p_close, p_new
    assert history_depth(0.0) == 10 and history_depth(0.5) == 10    # rare topics: at least 10
    assert history_depth(1e6) == MAX_DEPTH


@pytest.mark.ros
@pytest.mark.timeout(240)
def test_a_recorder_stopped_for_3_s_at_100_hz_loses_nothing(ros_env, tmp_path):
    """SIGSTOP the recorder for 3 s mid-run: with keep-last 100 (1 s) this lost about 200
    messages per 100 Hz topic (bench_loss.py, medians of 3); with STALL_S seconds of history
    every message arrives after it resumes."""
    bag, logs = tmp_path / 'run', tmp_path / 'logs'
    up = subprocess.Popen([sys.executable, '-m', 'arm_selforg', 'up', '--config',
                           os.path.join(REPO, 'config', 'ed.yaml'), '--duration', '14',
                           '--record', str(bag), '--log-dir', str(logs)], env=ros_env,
                          stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        def recording():
            try:
                with open(logs / 'recorder.log', encoding='utf-8') as fh:
                    text = fh.read()
                return all(f'recording {t} ' in text for t in STREAMS)
            except OSError:
                return False
        assert wait_for(recording, timeout=120), 'the recorder never subscribed to the streams'
        recorder = next(c for c in psutil.Process(up.pid).children()
                        if 'arm_selforg.nodes.recorder' in c.cmdline())
        wait_for(lambda: False, timeout=2.0)      # messages flowing into the bag
        recorder.suspend()
        wait_for(lambda: False, timeout=3.0)
        recorder.resume()
        out, _ = up.communicate(timeout=120)
    finally:
        if up.poll() is None:
            up.kill()
            up.wait()
    assert up.returncode == 0, out[-3000:]
    reader = BagReader(str(bag))
    stats = json.loads(reader.custom_data()['arm_selforg.recorder'])
    seqs = {t: [] for t in STREAMS}
    times = []
    for m in reader.messages(topics=STREAMS):
        seqs[m.topic].append(m.sequence)
        if m.topic == '/joint_states':
            times.append(m.log_time)
    # the stop happened while the arm was stepping: 3 s without a received joint_states
    assert max(b - a for a, b in zip(times, times[1:])) > 2.5e9
    for topic in STREAMS:
        s = seqs[topic]
        assert len(s) > 900, (topic, len(s))             # >= 9 s of 100 Hz
        assert s == list(range(s[0], s[0] + len(s))), topic     # no gap in the sequence
        assert stats[topic]['lost_upstream'] == 0, (topic, stats[topic])
    assert all(v['lost_upstream'] == 0 for v in stats.values()), stats
