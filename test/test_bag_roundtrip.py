"""Write/read round trip of bags (content and timestamps), in the style of rosbag2's
test_sequential_writer.py, and the same bags read by the independent rosbags library."""
import os

import pytest
import yaml
from rosbags.rosbag2 import Reader as RosbagsReader

from arm_selforg.bag import BagReader, BagWriter, qos_profile
from arm_selforg.bag.msgdefs import SEPARATOR, lookup

from bag_helpers import TS, cdr, joint_state_msg

COMPRESSIONS = ['none', 'zstd', 'lz4']


def string_msg(text: str) -> bytes:
    return cdr('std_msgs/msg/String', TS.types['std_msgs/msg/String'](data=text))


def write_sample(path, compression, n=500, **kw):
    sent = []
    with BagWriter(str(path), compression=compression, chunk_size=4096, **kw) as w:
        w.add_topic('/chatter', 'std_msgs/msg/String', [qos_profile(depth=7)])
        w.add_topic('joint_states', 'sensor_msgs/msg/JointState',
                    [qos_profile(reliability='best_effort')])
        for i in range(n):
            log = 1_700_000_000_000_000_000 + i * 1_000_000
            if i % 3:
                data, topic = string_msg(f'hello {i}'), '/chatter'
            else:
                data, topic = joint_state_msg(i * 0.001, [i, -i], [0.5, 0.25]), 'joint_states'
            w.write(topic, data, log, log - 500 + i)
            sent.append(('/' + topic.lstrip('/'), data, log, log - 500 + i))
    return sent


@pytest.mark.parametrize('compression', COMPRESSIONS)
def test_round_trip_content_and_timestamps(tmp_path, compression):
    bag = tmp_path / 'bag'
    sent = write_sample(bag, compression)
    reader = BagReader(str(bag))
    assert reader.complete
    got = [(m.topic, m.data, m.log_time, m.publish_time) for m in reader.messages()]
    assert got == sent
    assert reader.problems == []
    # decoded content through the independent deserializer
    first_js = next(m for m in reader.messages() if m.topic == '/joint_states')
    js = TS.deserialize_cdr(first_js.data, 'sensor_msgs/msg/JointState')
    assert list(js.name) == ['shoulder_joint', 'elbow_joint']
    assert [m.type for m in reader.messages()][:2] == ['sensor_msgs/msg/JointState',
                                                       'std_msgs/msg/String']
    # chunked, indexed, compressed as asked
    scan = reader.scans[0]
    assert len(scan.summary.chunk_indexes) > 5
    assert {c.compression for c in scan.summary.chunk_indexes} == \
        {'' if compression == 'none' else compression}
    assert all(c.message_index_length > 0 for c in scan.summary.chunk_indexes)


@pytest.mark.parametrize('compression', COMPRESSIONS)
def test_layout_follows_rosbag2(tmp_path, compression):
    bag = tmp_path / 'run1'
    write_sample(bag, compression, n=30)
    assert sorted(os.listdir(bag)) == ['metadata.yaml', 'run1_0.mcap']
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['version'] == 9 and meta['storage_identifier'] == 'mcap'
    assert meta['relative_file_paths'] == ['run1_0.mcap']
    assert meta['message_count'] == 30
    assert meta['starting_time']['nanoseconds_since_epoch'] == 1_700_000_000_000_000_000
    assert meta['duration']['nanoseconds'] == 29 * 1_000_000
    reader = BagReader(str(bag))
    scan = reader.scans[0]
    from mcap.reader import make_reader
    with open(bag / 'run1_0.mcap', 'rb') as fh:
        assert make_reader(fh).get_header().profile == 'ros2'
    by_topic = {c.topic: c for c in scan.channels.values()}
    for entry in meta['topics_with_message_count']:
        tm = entry['topic_metadata']
        ch = by_topic[tm['name']]
        schema = scan.schemas[ch.schema_id]
        assert ch.message_encoding == 'cdr' and tm['serialization_format'] == 'cdr'
        assert schema.encoding == 'ros2msg' and schema.name == tm['type']
        # one value: the channel string and the YAML list are the same profiles
        assert yaml.safe_load(ch.metadata['offered_qos_profiles']) == tm['offered_qos_profiles']
        assert ch.metadata['topic_type_hash'] == tm['type_description_hash']
        assert tm['type_description_hash'].startswith('RIHS01_')
    js = scan.schemas[by_topic['/joint_states'].schema_id].data.decode()
    assert f'{SEPARATOR}\nMSG: std_msgs/Header\n' in js
    assert f'{SEPARATOR}\nMSG: builtin_interfaces/Time\n' in js
    assert js == lookup('sensor_msgs/msg/JointState').text
    names = [m.name for m in _metadata_records(bag / 'run1_0.mcap')]
    assert names == ['rosbag2']
    rec = _metadata_records(bag / 'run1_0.mcap')[0].metadata['serialized_metadata']
    assert yaml.safe_load(rec)['message_count'] == 30


def _metadata_records(path):
    from mcap.reader import make_reader
    with open(path, 'rb') as fh:
        return list(make_reader(fh).iter_metadata())


@pytest.mark.parametrize('compression', COMPRESSIONS)
def test_rosbags_reads_exact_counts(tmp_path, compression):
    bag = tmp_path / 'bag'
    sent = write_sample(bag, compression, n=1000)
    want = {}
    for topic, *_ in sent:
        want[topic] = want.get(topic, 0) + 1
    with RosbagsReader(bag) as r:
        assert {c.topic: c.msgcount for c in r.connections} == want
        got = {}
        times = []
        for conn, t, raw in r.messages():
            got[conn.topic] = got.get(conn.topic, 0) + 1
            times.append(t)
            if conn.topic == '/chatter':
                assert TS.deserialize_cdr(raw, conn.msgtype).data.startswith('hello ')
        assert got == want
        assert sorted(times) == sorted(s[2] for s in sent)


def test_split_by_size_and_duration(tmp_path):
    sent = write_sample(tmp_path / 'size', 'zstd', n=2000, max_file_size=20_000)
    r = BagReader(str(tmp_path / 'size'))
    assert len(r.files) > 2
    assert [(m.topic, m.data, m.log_time) for m in r.messages()] == [s[:3] for s in sent]
    with RosbagsReader(tmp_path / 'size') as rb:
        assert sum(1 for _ in rb.messages()) == 2000
    write_sample(tmp_path / 'dur', 'none', n=1000, max_duration=0.25)   # 1 s of log time
    r = BagReader(str(tmp_path / 'dur'))
    assert [os.path.basename(f) for f in r.files] == [f'dur_{i}.mcap' for i in range(4)]
    meta = r.metadata
    assert sum(f['message_count'] for f in meta['files']) == 1000
    for f in meta['files']:
        assert f['duration']['nanoseconds'] < 250_000_000


def test_start_stop_and_topic_filter(tmp_path):
    sent = write_sample(tmp_path / 'b', 'none', n=100)
    r = BagReader(str(tmp_path / 'b'))
    start = sent[10][2]
    stop = sent[20][2]
    got = [m.log_time for m in r.messages(topics={'/chatter'}, start=start, stop=stop)]
    assert got == [s[2] for s in sent[10:20] if s[0] == '/chatter']
