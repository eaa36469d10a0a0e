"""Every command that reads a bag, given one that is not ours: one line naming the problem and
exit 2 (never a traceback), or, where the bag is a valid bag of other topics and the command
can honestly work on it (recover, info), success."""
import subprocess
import sys

import pytest

from arm_selforg.bag import BagWriter, qos_profile
from arm_selforg.bag.msgdefs import lookup
from arm_selforg.cli import main

from bag_helpers import TS, cdr

READERS = {
    'analyze': [],
    'animate': ['--out', 'OUT/x.gif'],
    'play': [],
    'recover': [],
    'info': [],
}


def string_bag(path, topics):
    """A valid rosbag2 bag whose ``topics`` all carry std_msgs/String."""
    data = cdr('std_msgs/msg/String', TS.types['std_msgs/msg/String'](data='not ours'))
    with BagWriter(str(path)) as w:
        for t in topics:
            w.add_topic(t, 'std_msgs/msg/String', [qos_profile()])
        for i in range(20):
            for t in topics:
                w.write(t, data, 10**18 + i * 10**8)
    return path


def foreign(kind, tmp_path):
    if kind == 'not_mcap':
        p = tmp_path / 'notes.mcap'
        p.write_text('hello, I am not a bag\n')
    elif kind == 'empty_file':
        p = tmp_path / 'empty.mcap'
        p.write_bytes(b'')
    elif kind == 'dir_without_metadata':
        p = tmp_path / 'photos'
        p.mkdir()
        (p / 'cat.jpg').write_bytes(b'\xff\xd8\xff\xe0 not a bag')
    elif kind == 'dir_of_non_mcap_files':
        p = tmp_path / 'fake'
        p.mkdir()
        (p / 'fake_0.mcap').write_text('no magic here')
    elif kind == 'other_topics':
        p = string_bag(tmp_path / 'chatter', ['/chatter', '/rosout_agg'])
    else:   # our topic names, other types
        p = string_bag(tmp_path / 'impostor',
                       ['/joint_states', '/targets', '/controller/internals'])
    return p


BROKEN = ['not_mcap', 'empty_file', 'dir_without_metadata', 'dir_of_non_mcap_files']
VALID = ['other_topics', 'our_names_other_types']
WORDS = {'not_mcap': 'not an MCAP file', 'empty_file': 'empty file',
         'dir_without_metadata': 'not a bag directory', 'dir_of_non_mcap_files': 'fake_0.mcap'}


def run_cli(capsys, args):
    status = main(args)          # a traceback would fail the test here
    out = capsys.readouterr()
    return status, out.out, out.err


# play plays a valid bag of installed types as it is, whatever its topics (as ros2 bag does)
CASES = [(c, k) for c in sorted(READERS) for k in BROKEN + VALID
         if not (c == 'play' and k in VALID)]


@pytest.mark.parametrize('command,kind', CASES)
def test_foreign_bag(command, kind, tmp_path, capsys):
    bag = foreign(kind, tmp_path)
    extra = [a.replace('OUT', str(tmp_path)) for a in READERS[command]]
    status, out, err = run_cli(capsys, [command, str(bag), *extra])
    lines = [ln for ln in err.splitlines() if ln.strip()]
    if kind in VALID and command in ('recover', 'info'):
        assert status == 0, err
        if command == 'recover':
            assert 'intact, 40 messages' in out or 'intact, 60 messages' in out, out
        else:
            assert '[std_msgs/msg/String]: 20' in out, out
        return
    assert status == 2, (out, err)
    assert len(lines) == 1, err
    if kind in BROKEN:
        assert WORDS[kind] in lines[0], lines[0]
    elif kind == 'other_topics':
        assert 'controller/internals' in lines[0] or 'joint_states' in lines[0], lines[0]
    else:
        assert 'std_msgs/msg/String' in lines[0] and 'expected' in lines[0], lines[0]


def test_foreign_bag_leaves_nothing_behind(tmp_path, capsys):
    """recover on a directory of non-MCAP files writes no metadata.yaml into it."""
    bag = foreign('dir_of_non_mcap_files', tmp_path)
    assert main(['recover', str(bag)]) == 2
    assert sorted(p.name for p in bag.iterdir()) == ['fake_0.mcap']


def test_foreign_bag_through_the_console(tmp_path):
    """The same through a real process: exit 2, one line, no traceback."""
    bag = foreign('our_names_other_types', tmp_path)
    res = subprocess.run([sys.executable, '-m', 'arm_selforg', 'animate', str(bag), '--out',
                          str(tmp_path / 'a.gif')], capture_output=True, text=True, timeout=120)
    assert res.returncode == 2 and 'Traceback' not in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1
    assert lookup('std_msgs/msg/String').name in res.stderr
