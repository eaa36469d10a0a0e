"""Recorder and player in a live graph: no loss under load (counted), kill -9 then recover,
replay into the metrics node reproduces the analysis exactly."""
import json
import os
import re
import resource
import signal
import subprocess
import sys
import time

import pytest
from rosbags.rosbag2 import Reader as RosbagsReader

from arm_selforg.bag import BagReader
from arm_selforg.core.config import preset_file

from bag_helpers import synthetic_internals, write_internals_bag
from common import wait_for

HERE = os.path.dirname(os.path.abspath(__file__))
LOAD = os.path.join(HERE, '..', 'benchmarks', 'load_publisher.py')
pytestmark = [pytest.mark.ros, pytest.mark.timeout(180)]


def spawn(env, *args, **kw):
    return subprocess.Popen([sys.executable, *args], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, **kw)


def finish(proc, timeout=60):
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, err = proc.communicate()
        pytest.fail(f'process did not end: {err[-2000:]}')
    return out, err


def counts_by_rosbags(bag):
    with RosbagsReader(bag) as r:
        got = {}
        for conn, _, _ in r.messages():
            got[conn.topic] = got.get(conn.topic, 0) + 1
    return got


def test_recorder_loses_nothing_at_100hz_plus_1khz(ros_env, tmp_path):
    bag = tmp_path / 'load'
    rec = spawn(ros_env, '-m', 'arm_selforg', 'record', '--output', str(bag),
                '--include', '/load/.*', '--compression', 'zstd', '--duration', '14')
    pub = spawn(ros_env, LOAD, '--duration', '5', '--rate', '100', '--load-rate', '1000')
    pout, perr = finish(pub, 60)
    published = json.loads(pout.strip().splitlines()[-1])['published']

    def readable_so_far():      # chunks are closed at least every second while recording
        try:
            return sum(1 for _ in BagReader(str(bag)).messages())
        except Exception:       # a chunk being written at this moment
            return 0
    # the stop must not cut messages still in flight: wait (bounded) until the flushed part of
    # the bag holds as many messages as were published, then stop; the counts below decide
    wait_for(lambda: readable_so_far() >= sum(published.values()), timeout=20)
    rec.send_signal(signal.SIGINT)
    rout, rerr = finish(rec, 60)
    assert rec.returncode == 0, (rec.returncode, rout, rerr[-3000:])
    assert published['/load/joint_states'] == 5000
    reader = BagReader(str(bag))
    assert reader.complete
    written = {t: i.message_count for t, i in reader.topics().items()}
    assert written == published, rout
    assert counts_by_rosbags(bag) == published
    stats = json.loads(reader.custom_data()['arm_selforg.recorder'])
    for topic, n in published.items():
        s = stats[topic]
        assert s['received'] == s['written'] == n
        assert s['lost_upstream'] == s['write_errors'] == 0
    assert 'received 5000, written 5000' in rout


def test_kill_9_mid_recording_then_recover(ros_env, tmp_path):
    """Also: when each topic was first seen survives the kill (the publisher starts late)."""
    bag = tmp_path / 'crash'
    rec = spawn(ros_env, '-m', 'arm_selforg', 'record', '--output', str(bag),
                '--include', '/load/.*', '--compression', 'lz4', '--chunk-interval', '0.3')
    mcap = bag / 'crash_0.mcap'
    assert wait_for(lambda: mcap.exists(), timeout=60)          # the recording has started
    time.sleep(1.5)
    launched = time.time_ns()
    pub = spawn(ros_env, LOAD, '--duration', '8', '--load-rate', '1000')
    assert wait_for(lambda: mcap.exists() and mcap.stat().st_size > 200_000, timeout=60)
    rec.send_signal(signal.SIGKILL)
    rec.communicate(timeout=30)
    pub.kill()
    pub.communicate(timeout=30)
    before = BagReader(str(bag))              # readable as it is, up to the last chunk
    assert not before.complete
    n_before = sum(1 for _ in before.messages())
    assert n_before > 0
    res = subprocess.run([sys.executable, '-m', 'arm_selforg', 'recover', str(bag)],
                         env=ros_env, capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    assert 'rebuilt' in res.stdout
    after = BagReader(str(bag))
    assert after.complete and after.problems == []
    n_after = sum(1 for _ in after.messages())
    assert n_after == n_before == after.metadata['message_count']
    assert sum(counts_by_rosbags(bag).values()) == n_after
    seen = after.topics()['/load/joint_states']
    # seen after its publisher was launched, and that was >= 1.5 s after the recording began
    assert seen.first_seen_ns >= launched and seen.seen_after_s >= 1.5, seen
    assert f'/load/joint_states {seen.seen_after_s:.2f} s' in res.stdout
    assert 'first seen after the recording started' in res.stdout


def test_disk_full_recorder_prints_its_summary(ros_env, tmp_path):
    """RLIMIT_FSIZE makes writes past 600 kB fail with EFBIG, as on a full disk: the recorder
    stops with its counts, the write that failed and one error line, exit 1; recover rebuilds
    what reached the disk."""
    bag = tmp_path / 'full'
    limit = 600_000

    def small_disk():
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    rec = spawn(ros_env, '-m', 'arm_selforg', 'record', '--output', str(bag),
                '--include', '/load/.*', '--chunk-interval', '0.2', preexec_fn=small_disk)
    pub = spawn(ros_env, LOAD, '--duration', '30', '--load-rate', '1000')
    rout, rerr = finish(rec, 90)
    pub.kill()
    pub.communicate(timeout=30)
    assert rec.returncode == 1, (rout, rerr[-2000:])
    assert re.search(r'/load/joint_states: received \d+, written \d+, lost upstream 0, '
                     r'write errors \d+', rout), rout
    # the write that failed: a message's (counted on its topic) or the chunk its interval
    # closed (a timer's, no topic's); which one is up to timing
    stop = re.search(r'stopped by a write error while (writing a message of (\S+)|writing the '
                     r'chunk due by chunk_interval): .*File too large', rout)
    assert stop, rout
    if stop.group(2):
        assert re.search(re.escape(stop.group(2)) + r': .*write errors 1 ', rout), rout
    errors = [ln for ln in rerr.splitlines() if ln.startswith('recorder: error:')]
    assert len(errors) == 1 and 'File too large' in errors[0], rerr[-2000:]
    mcap = bag / 'full_0.mcap'
    assert 0 < mcap.stat().st_size <= limit
    before = BagReader(str(bag))
    assert not before.complete
    n_before = sum(1 for _ in before.messages())
    assert n_before > 1000
    res = subprocess.run([sys.executable, '-m', 'arm_selforg', 'recover', str(bag)],
                         env=ros_env, capture_output=True, text=True, timeout=120)
    assert res.returncode == 0 and 'rebuilt' in res.stdout, res.stderr
    after = BagReader(str(bag))
    assert after.complete and sum(1 for _ in after.messages()) == n_before


def test_replay_into_metrics_reproduces_the_analysis(ros_env, tmp_path):
    rows = synthetic_internals(1500, seed=5)
    bag = tmp_path / 'run'
    write_internals_bag(str(bag), rows, compression='zstd')
    summary_file = tmp_path / 'live.json'
    cfg = preset_file('ED')
    # SingleThreadedExecutor: EventsExecutor.spin() of these wheels ignores SIGINT (see
    # docs/CHOICES.md, Bags); nodes/qos.py offers the switch.
    env = dict(ros_env, ARM_SELFORG_EXECUTOR='single')
    metrics = spawn(env, '-m', 'arm_selforg.nodes.metrics', '--ros-args', '--params-file',
                    cfg, '-p', f'summary_file:={summary_file}')
    play = spawn(ros_env, '-m', 'arm_selforg', 'play', str(bag), 'controller/internals',
                 '--rate', '4', '--wait-for-subscribers', '1', '--wait-timeout', '60',
                 '--delay', '1.0')
    pout, perr = finish(play, 120)
    assert play.returncode == 0, perr
    assert 'played 1500 messages' in pout

    def seen():      # metrics writes its summary each second: wait until it has every step
        try:
            return json.loads(summary_file.read_text())['steps'] >= 1500
        except (OSError, ValueError):
            return False
    wait_for(seen, timeout=30)
    metrics.send_signal(signal.SIGINT)
    mout, merr = finish(metrics, 60)
    assert summary_file.exists(), merr
    live = json.loads(summary_file.read_text())
    from arm_selforg.analysis import analyze
    offline = analyze(BagReader(str(bag)), keep_series=False)
    for key in ('steps', 'following_steps', 'p_close', 'episodes', 'missed_steps'):
        assert live[key] == offline[key], key
    assert (live['p_new'] is None and offline['p_new'] != offline['p_new']) or \
        live['p_new'] == offline['p_new']
    assert live['steps'] == 1500 and live['episodes'] > 2


def test_the_recorder_records_every_suite_topic_by_default():
    """Each topic of graph/topics.py (metrics/* included: issue 11) is in the default set."""
    from arm_selforg.graph import topics
    from arm_selforg.nodes.recorder import SUITE_TOPICS
    published = {v for k, v in vars(topics).items() if k.startswith('TOPIC_')}
    assert published == set(SUITE_TOPICS)
