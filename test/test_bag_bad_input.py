"""Bad input: one clear error (what and where), non-zero exit, readable data stays readable."""
import os
import subprocess
import sys

import pytest

from arm_selforg.bag import BagError, BagReader, BagWriter, UnknownMessageType, qos_profile
from arm_selforg.cli import main

from bag_helpers import synthetic_internals, write_internals_bag


def cli(*args):
    return subprocess.run([sys.executable, '-m', 'arm_selforg', *args], capture_output=True,
                          text=True, timeout=120)


def one_line_error(res, *words):
    assert res.returncode == 2, res.stderr
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, res.stderr
    assert 'Traceback' not in res.stderr
    for w in words:
        assert w in lines[0], lines[0]


@pytest.fixture
def good_bag(tmp_path):
    path = tmp_path / 'good'
    write_internals_bag(str(path), synthetic_internals(3000), compression='zstd',
                        chunk_size=8192)
    return path


def test_nonexistent_path(tmp_path):
    with pytest.raises(BagError, match='no such file'):
        BagReader(str(tmp_path / 'nope'))
    one_line_error(cli('analyze', str(tmp_path / 'nope')), 'nope', 'no such file')
    one_line_error(cli('recover', str(tmp_path / 'nope')), 'no such file')


def test_not_a_bag_file(tmp_path):
    f = tmp_path / 'notes.mcap'
    f.write_text('hello, I am not a bag\n')
    with pytest.raises(BagError, match='not an MCAP file'):
        BagReader(str(f))
    one_line_error(cli('analyze', str(f)), 'notes.mcap', 'not an MCAP file')
    d = tmp_path / 'empty_dir'
    d.mkdir()
    one_line_error(cli('analyze', str(d)), 'not a bag directory')


def test_missing_metadata_yaml(good_bag):
    os.unlink(good_bag / 'metadata.yaml')
    res = cli('analyze', str(good_bag))
    one_line_error(res, 'metadata.yaml', 'missing', 'arm_selforg recover')
    res = cli('recover', str(good_bag))
    assert res.returncode == 0, res.stderr
    assert 'intact' in res.stdout            # the .mcap was complete: only the yaml rebuilt
    assert BagReader(str(good_bag)).metadata['message_count'] == 6000


def test_corrupt_metadata_yaml(good_bag):
    (good_bag / 'metadata.yaml').write_text('rosbag2_bagfile_information: [1, 2\n')
    one_line_error(cli('analyze', str(good_bag)), 'metadata.yaml', 'not a rosbag2 metadata')


def test_truncated_bag_reads_up_to_last_chunk(good_bag):
    f = good_bag / 'good_0.mcap'
    size = os.path.getsize(f)
    with open(f, 'r+b') as fh:
        fh.truncate(size * 2 // 3)
    r = BagReader(str(good_bag))
    assert not r.complete
    n = sum(1 for _ in r.messages())
    assert 0 < n < 6000
    assert any('incomplete record' in p and 'good_0.mcap' in p for p in r.problems)
    res = cli('analyze', str(good_bag))
    assert res.returncode == 0                      # analysable, with a warning
    assert 'warning:' in res.stderr and 'good_0.mcap' in res.stderr


def test_corrupt_chunk_does_not_hide_the_others(good_bag):
    r = BagReader(str(good_bag))
    chunks = sorted(r.scans[0].summary.chunk_indexes, key=lambda c: c.chunk_start_offset)
    assert len(chunks) > 4
    victim = chunks[len(chunks) // 2]
    with open(good_bag / 'good_0.mcap', 'r+b') as fh:
        fh.seek(victim.chunk_start_offset + victim.chunk_length - 100)
        fh.write(b'\xde\xad\xbe\xef' * 8)
    r = BagReader(str(good_bag))
    n = sum(1 for _ in r.messages())
    assert n < 6000
    assert n >= 6000 - 2 * 6000 // len(chunks) - 50       # only that chunk's messages lost
    assert len(r.problems) == 1 and 'corrupt chunk at byte' in r.problems[0]
    # recover drops the bad chunk and rebuilds a clean bag
    res = cli('recover', str(good_bag))
    assert res.returncode == 0, res.stderr
    assert '1 corrupt chunks dropped' in res.stdout
    r2 = BagReader(str(good_bag))
    assert sum(1 for _ in r2.messages()) == n and r2.problems == []
    assert os.path.exists(good_bag / 'good_0.mcap.orig')


def test_unknown_message_type(tmp_path, ros_env):
    w = BagWriter(str(tmp_path / 'b'))
    with pytest.raises(UnknownMessageType, match='foo_msgs/msg/Bar'):
        w.add_topic('/x', 'foo_msgs/msg/Bar', [qos_profile()])
    with pytest.raises(UnknownMessageType, match='not a message type'):
        w.add_topic('/y', 'garbage', [qos_profile()])
    w.close()
    # a bag (written elsewhere) with a type not installed here
    from arm_selforg.bag.msgdefs import MessageDefinition
    bag = tmp_path / 'foreign'
    with BagWriter(str(bag)) as w:
        w.add_topic('/controller/internals', 'foo_msgs/msg/Bar', [qos_profile()],
                    definition=MessageDefinition('foo_msgs/msg/Bar', 'ros2msg', 'int32 a\n', ''))
        w.write('/controller/internals', b'\x00\x01\x00\x00\x01\x00\x00\x00', 1, 1)
    one_line_error(cli('analyze', str(bag)), '/controller/internals', 'foo_msgs/msg/Bar')
    res = subprocess.run([sys.executable, '-m', 'arm_selforg', 'play', str(bag)],
                         capture_output=True, text=True, timeout=60, env=ros_env)
    assert res.returncode == 2
    assert 'foo_msgs/msg/Bar' in res.stderr and 'not installed' in res.stderr


def test_existing_output_refused(tmp_path):
    d = tmp_path / 'busy'
    d.mkdir()
    (d / 'x').write_text('x')
    assert main(['record', '--output', str(d)]) == 2


def test_unwritable_outputs_are_one_line(good_bag, tmp_path):
    f = tmp_path / 'a_file'
    f.write_text('x')
    one_line_error(cli('analyze', str(good_bag), '--plots', str(f)), 'a_file')
    one_line_error(cli('analyze', str(good_bag), '--json', str(tmp_path)), str(tmp_path))
