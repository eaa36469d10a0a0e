"""Our bags as Foxglove reads them: @mcap/core (Foxglove's MCAP library) opens the file through
its summary and index, validates the chunk CRCs, and @foxglove/rosmsg + rosmsg2-serialization
parse each channel's ros2msg schema and decode its first message. Node.js and those packages
come from scripts/test.sh (test/js/package.json)."""
import json
import os
import shutil
import subprocess
import sys

import pytest
import yaml

from arm_selforg.graph.internals import labels
from arm_selforg.graph import topics as T
from arm_selforg.bag import BagWriter, qos_profile
from arm_selforg.bag.metadata import FIRST_SEEN_KEY, START_KEY

from bag_helpers import TS, cdr, joint_state_msg

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
NODE_MODULES = os.environ.get('ARM_SELFORG_NODE_MODULES',
                              os.path.join(REPO, '.venv', 'npm', 'node_modules'))
SCRIPT = os.path.join(REPO, 'test', 'js', 'read_mcap.cjs')


def foxglove_read(mcap_path: str) -> dict:
    node = shutil.which('node')
    assert node and os.path.isdir(os.path.join(NODE_MODULES, '@mcap', 'core')), \
        'needs Node.js and test/js/package.json installed (bash scripts/test.sh does both)'
    out = subprocess.run([node, SCRIPT, mcap_path], capture_output=True, text=True, timeout=120,
                         env=dict(os.environ, NODE_PATH=NODE_MODULES))
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


def test_foxglove_reads_and_decodes_a_compressed_bag(tmp_path):
    bag = tmp_path / 'bag'
    with BagWriter(str(bag), compression='zstd', chunk_size=2048) as w:
        w.add_topic('/chatter', 'std_msgs/msg/String', [qos_profile(depth=7)])
        w.add_topic('joint_states', 'sensor_msgs/msg/JointState', [qos_profile()])
        for i in range(300):
            t = 1_700_000_000_000_000_000 + i * 10_000_000
            w.write('/chatter', cdr('std_msgs/msg/String',
                                    TS.types['std_msgs/msg/String'](data=f'hello {i}')), t, t)
            w.write('joint_states', joint_state_msg(i * 0.01, [0.1 * i, -0.2], [1.0, -1.0]), t, t)
    seen = foxglove_read(str(bag / 'bag_0.mcap'))
    assert seen['profile'] == 'ros2'
    assert seen['compression'] == ['zstd'] and seen['chunks'] > 1
    assert seen['counts'] == {'/chatter': 300, '/joint_states': 300}
    assert seen['decoded']['/chatter'] == {'data': 'hello 0'}
    js = seen['decoded']['/joint_states']
    assert js['name'] == list(T.JOINT_NAMES) and js['velocity'] == [1.0, -1.0]
    assert seen['first']['/chatter'] == str(1_700_000_000_000_000_000)
    assert seen['last']['/joint_states'] == str(1_700_000_000_000_000_000 + 299 * 10_000_000)
    assert 'rosbag2' in seen['metadata']


@pytest.mark.ros
def test_foxglove_reads_a_recorded_run_of_the_suite(ros_env, tmp_path):
    bag = tmp_path / 'run'
    out = subprocess.run([sys.executable, '-m', 'arm_selforg', 'up', '--config',
                          os.path.join(REPO, 'config', 'ed.yaml'), '--set', 'time_mode=lockstep',
                          '--duration', '3', '--record', str(bag)],
                         env=ros_env, capture_output=True, text=True, timeout=240)
    assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-2000:]
    info = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    files = info['relative_file_paths']
    assert len(files) == 1
    seen = foxglove_read(str(bag / files[0]))
    assert seen['profile'] == 'ros2'
    expected = {t['topic_metadata']['name']: t for t in info['topics_with_message_count']
                if t['message_count'] > 0}
    for name in ('/' + T.TOPIC_JOINT_STATES, '/' + T.TOPIC_TARGETS, '/' + T.TOPIC_INTERNALS,
                 '/' + T.TOPIC_HAND, '/' + T.TOPIC_CLOCK):
        assert name in expected, sorted(expected)
    by_topic = {c['topic']: c for c in seen['channels']}
    for name, meta in expected.items():
        ch = by_topic[name]
        assert ch['messageEncoding'] == 'cdr' and ch['schemaEncoding'] == 'ros2msg'
        assert ch['schemaName'] == meta['topic_metadata']['type']
        assert ch['metadata']['topic_type_hash'].startswith('RIHS01_')
        assert yaml.safe_load(ch['metadata']['offered_qos_profiles']) == \
            meta['topic_metadata']['offered_qos_profiles']
        assert seen['counts'][name] == meta['message_count'] > 0
        # when the recorder first saw the topic: extra channel metadata Foxglove accepts
        assert int(ch['metadata'][FIRST_SEEN_KEY]) >= int(ch['metadata'][START_KEY]) > 0
    js = seen['decoded']['/' + T.TOPIC_JOINT_STATES]
    assert js['name'] == list(T.JOINT_NAMES) and len(js['position']) == 2
    assert len(seen['decoded']['/' + T.TOPIC_TARGETS]['poses']) == 3
    internals = seen['decoded']['/' + T.TOPIC_INTERNALS]
    assert internals['layout']['dim'][0]['label'].split(',') == labels(('f0',), 3)
    assert len(internals['data']) == len(labels(('f0',), 3))
