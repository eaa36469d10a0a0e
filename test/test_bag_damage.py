"""A corrupt byte costs at most the chunk it is in: one test per kind of damage, each counting
what ``recover`` keeps against the undamaged original and checking that the report names the
loss; a full disk for ``recover`` and for the bag writer."""
import errno
import os
import re
import resource
import shutil
import signal
import struct
import subprocess
import sys

import pytest
from rosbags.rosbag2 import Reader as RosbagsReader

from arm_selforg.bag import BagReader, BagWriteError, BagWriter, qos_profile
from arm_selforg.bag.recover import recover
from arm_selforg.bag.scan import McapScan
from arm_selforg.cli import main

from bag_helpers import joint_state_msg, synthetic_internals, write_internals_bag

N_ROWS = 3000            # two topics: 6000 messages in ~130 chunks of 8 KiB


def _original(tmp_path_factory, compression):
    path = tmp_path_factory.mktemp(f'orig_{compression}') / 'run'
    write_internals_bag(str(path), synthetic_internals(N_ROWS), compression=compression,
                        chunk_size=8192)
    scan = BagReader(str(path)).scans[0]
    chunks = sorted(scan.summary.chunk_indexes, key=lambda c: c.chunk_start_offset)
    assert len(chunks) > 50
    return path, chunks


@pytest.fixture(scope='module')
def zstd_bag(tmp_path_factory):
    return _original(tmp_path_factory, 'zstd')


@pytest.fixture(scope='module')
def plain_bag(tmp_path_factory):
    return _original(tmp_path_factory, 'none')


def damaged_copy(original, tmp_path, edit):
    """A copy of the bag whose .mcap went through ``edit(bytearray) -> bytes``."""
    src, _ = original
    bag = tmp_path / 'bag'
    shutil.copytree(src, bag)
    f = bag / 'run_0.mcap'
    f.write_bytes(bytes(edit(bytearray(f.read_bytes()))))
    return bag


def flip(offset, mask=0x10):
    def edit(data):
        data[offset] ^= mask
        return data
    return edit


def index_counts(bag, chunk):
    """topic -> messages of one chunk of the original, from its message index records."""
    scan = BagReader(str(bag)).scans[0]
    counts = {}
    with open(scan.path, 'rb') as fh:
        for cid, off in chunk.message_index_offsets.items():
            fh.seek(off + 9)
            _channel, length = struct.unpack('<HI', fh.read(6))
            counts[scan.channels[cid].topic] = length // 16
    return counts


def recovered(bag):
    """recover's report lines, then the rebuilt bag's message count (checked clean)."""
    report = recover(str(bag))
    text = '\n'.join(report.lines())
    r = BagReader(str(bag))
    assert r.complete, text
    n = sum(1 for _ in r.messages())
    assert r.problems == [], r.problems
    assert n == report.messages == r.metadata['message_count']
    return text, n


def lost_line(text):
    m = re.search(r'lost (\d+) messages', text)
    return int(m.group(1)) if m else 0


def test_chunk_record_length_byte(zstd_bag, tmp_path):
    """The issue's case (recover stopped there and kept 1150 of 5794): the chunk is read by
    its own data length, its CRC holds, nothing is lost."""
    _, chunks = zstd_bag
    victim = chunks[len(chunks) // 3]
    for byte in (2, 6):          # a small and a huge wrong length
        bag = damaged_copy(zstd_bag, tmp_path / str(byte),
                           flip(victim.chunk_start_offset + 1 + byte))
        assert sum(1 for _ in BagReader(str(bag)).messages()) == 2 * N_ROWS   # analyze too
        text, n = recovered(bag)
        assert n == 2 * N_ROWS
        assert f'record length field of the chunk at byte {victim.chunk_start_offset} wrong' \
            in text
        assert 'no message lost' in text


@pytest.mark.parametrize('which', ['zstd', 'none'])
def test_chunk_payload_byte(zstd_bag, plain_bag, tmp_path, which):
    """A byte of compressed data (zstd or the CRC fails) or of plain data (the chunk CRC
    fails): only that chunk, its messages per topic as its message index says."""
    original = zstd_bag if which == 'zstd' else plain_bag
    src, chunks = original
    victim = chunks[len(chunks) // 2]
    want = index_counts(src, victim)
    bag = damaged_copy(original, tmp_path,
                       flip(victim.chunk_start_offset + victim.chunk_length - 40))
    text, n = recovered(bag)
    assert n == 2 * N_ROWS - sum(want.values())
    start = victim.chunk_start_offset
    end = start + victim.chunk_length
    first = chunks[0].message_start_time
    span = (f'{(victim.message_start_time - first) * 1e-9:.2f}-'
            f'{(victim.message_end_time - first) * 1e-9:.2f} s')
    assert f'bytes {start}-{end} (log time {span}): corrupt chunk' in text
    if which == 'none':
        assert 'corrupt chunk (CRC mismatch)' in text
    for topic, k in want.items():
        assert f'{topic} {k}' in text
    assert lost_line(text) == sum(want.values())
    assert '1 corrupt chunks dropped' in text


def test_chunk_type_byte(zstd_bag, tmp_path):
    """A damaged record type: the bytes up to the next record are skipped, counted by the
    message index that follows them."""
    src, chunks = zstd_bag
    victim = chunks[10]
    want = index_counts(src, victim)
    bag = damaged_copy(zstd_bag, tmp_path, flip(victim.chunk_start_offset, 0xff))
    text, n = recovered(bag)
    assert n == 2 * N_ROWS - sum(want.values())
    assert lost_line(text) == sum(want.values())
    assert f'bytes {victim.chunk_start_offset}-' in text


def test_garbage_over_a_chunk_boundary(zstd_bag, tmp_path):
    """200 bytes of garbage across the end of one chunk, its message index and the start of
    the next: those two chunks at most."""
    src, chunks = zstd_bag
    a, b = chunks[20], chunks[21]
    want = sum(index_counts(src, a).values()) + sum(index_counts(src, b).values())

    def edit(data):
        at = b.chunk_start_offset - 100
        data[at:at + 200] = os.urandom(200)
        return data
    bag = damaged_copy(zstd_bag, tmp_path, edit)
    text, n = recovered(bag)
    assert 2 * N_ROWS - want <= n < 2 * N_ROWS
    assert lost_line(text) == 2 * N_ROWS - n


def summary_channel_edit(crc: bool):
    def edit(data):
        at = data.rindex(b'/joint_states')          # the summary's copy of the channel
        data[at + 1] = ord('p')                     # /joint_states -> /point_states
        if not crc:
            data[-12:-8] = b'\0\0\0\0'              # a writer without summary CRC
        return data
    return edit


@pytest.mark.parametrize('crc', [True, False], ids=['summary_crc', 'no_summary_crc'])
def test_summary_channel_record_byte(zstd_bag, tmp_path, crc):
    """The summary renamed a topic: caught by the summary CRC, or without one by comparing the
    summary's channels with their records in the data; nothing is lost."""
    bag = damaged_copy(zstd_bag, tmp_path, summary_channel_edit(crc))
    r = BagReader(str(bag))
    assert set(r.topics()) == {'/joint_states', '/controller/internals'}
    assert not r.complete
    sum(1 for _ in r.messages())
    why = 'summary CRC mismatch' if crc else \
        "the summary's channel 2 ('/point_states') differs from its record in the data"
    assert any(why in p for p in r.problems), r.problems
    text, n = recovered(bag)
    assert n == 2 * N_ROWS
    assert why in text and 'summary rebuilt' in text
    assert set(BagReader(str(bag)).topics()) == {'/joint_states', '/controller/internals'}


def test_message_index_byte(zstd_bag, tmp_path):
    """A message index entry points elsewhere: noticed, rebuilt, nothing lost."""
    _, chunks = zstd_bag
    victim = chunks[5]
    offset = min(victim.message_index_offsets.values()) + 9 + 6 + 16 + 2   # 2nd entry's time
    bag = damaged_copy(zstd_bag, tmp_path, flip(offset))
    check = recover(str(bag), check_only=True)
    assert check.files[0].damaged and not check.files[0].rewritten
    text, n = recovered(bag)
    assert n == 2 * N_ROWS
    assert f'message index of the chunk at byte {victim.chunk_start_offset} does not match' \
        in text
    scan = McapScan(str(bag / 'run_0.mcap'))         # the rebuilt index matches its chunks
    sum(1 for _ in scan.messages(linear=True))
    scan.check_indexes()
    assert scan.damage == [] and scan.chunks and all(c.indexes for c in scan.chunks)


def test_truncated_file(zstd_bag, tmp_path):
    """Cut inside a chunk: every chunk before the cut is kept, the report says where."""
    src, chunks = zstd_bag
    victim = chunks[len(chunks) * 2 // 3]
    cut = victim.chunk_start_offset + victim.chunk_length // 2
    whole = [c for c in chunks if c.chunk_start_offset + c.chunk_length <= cut]
    want = sum(sum(index_counts(src, c).values()) for c in whole)
    bag = damaged_copy(zstd_bag, tmp_path, lambda d: d[:cut])
    text, n = recovered(bag)
    assert n == want
    assert f'bytes {victim.chunk_start_offset}-{cut}' in text and 'cut by a crash' in text
    with RosbagsReader(bag) as rb:                  # an independent reader agrees
        assert sum(1 for _ in rb.messages()) == want


@pytest.mark.parametrize('where', ['summary_start', 'crc', 'magic'])
def test_corrupt_footer(zstd_bag, tmp_path, where):
    """Footer damage makes the summary unusable: every record is read, nothing lost."""
    src, _ = zstd_bag
    size = os.path.getsize(src / 'run_0.mcap')
    at = {'summary_start': size - 8 - 20 + 1, 'crc': size - 8 - 2, 'magic': size - 3}[where]
    bag = damaged_copy(zstd_bag, tmp_path, flip(at))
    assert not BagReader(str(bag)).complete
    assert sum(1 for _ in BagReader(str(bag)).messages()) == 2 * N_ROWS
    text, n = recovered(bag)
    assert n == 2 * N_ROWS
    assert 'summary rebuilt' in text or 'summary and index rebuilt' in text


def test_recover_on_a_full_disk_changes_nothing(zstd_bag, tmp_path):
    """RLIMIT_FSIZE below the file's size: writes fail with EFBIG as on a full disk."""
    bag = damaged_copy(zstd_bag, tmp_path, lambda d: d[:len(d) * 2 // 3])
    before = {p.name: p.read_bytes() for p in bag.iterdir()}
    limit = len(before['run_0.mcap']) // 3

    def small_disk():
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    res = subprocess.run([sys.executable, '-m', 'arm_selforg', 'recover', str(bag)],
                         capture_output=True, text=True, timeout=120, preexec_fn=small_disk)
    assert res.returncode == 2, res.stderr
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and 'Traceback' not in res.stderr, res.stderr
    assert 'cannot write the repaired bag' in lines[0] and 'nothing was changed' in lines[0]
    assert {p.name: p.read_bytes() for p in bag.iterdir()} == before   # no .recovering
    assert main(['recover', str(bag)]) == 0                          # with room: fixed


def test_writer_on_a_full_disk(tmp_path, monkeypatch):
    """A write error stops the bag with one BagWriteError; what reached the disk is kept."""
    bag = tmp_path / 'b'
    w = BagWriter(str(bag), chunk_size=2048, chunk_interval=0.0)
    w.add_topic('/joint_states', 'sensor_msgs/msg/JointState', [qos_profile()])
    for i in range(200):
        w.write('/joint_states', joint_state_msg(i * 0.01, [i, 1.0], [0.0, 0.0]), 10**9 + i)
    fh = w._file._fh

    def full(_data):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
    monkeypatch.setattr(fh, 'write', full)
    with pytest.raises(BagWriteError, match='No space left on device'):
        for i in range(200, 400):
            w.write('/joint_states', joint_state_msg(i * 0.01, [i, 1.0], [0.0, 0.0]),
                    10**9 + i)
    with pytest.raises(BagWriteError, match='stopped taking messages'):
        w.write('/joint_states', joint_state_msg(0.0, [0, 1.0], [0.0, 0.0]), 10**9 + 999)
    monkeypatch.undo()
    w.close()                                    # no second error, no summary written
    r = BagReader(str(bag))
    assert not r.complete
    assert sum(1 for _ in r.messages()) == 200   # every flushed chunk, nothing after
    text = '\n'.join(recover(str(bag)).lines())
    assert 'rebuilt, 200 messages' in text


def test_summary_statistics_without_crc(zstd_bag, tmp_path):
    """Statistics that disagree with the data (a writer without summary CRC): flagged and
    rebuilt, never reported as messages lost."""
    def edit(data):
        data[-12:-8] = b'\0\0\0\0'                           # no summary CRC
        summary_start, = struct.unpack_from('<Q', data, len(data) - 8 - 20)
        total = data.index(struct.pack('<Q', 2 * N_ROWS), summary_start)
        data[total:total + 8] = struct.pack('<Q', 2 * N_ROWS + 1)
        one = data.index(b'\x01\x00' + struct.pack('<Q', N_ROWS), total)
        data[one + 2:one + 10] = struct.pack('<Q', N_ROWS + 1)
        return data
    bag = damaged_copy(zstd_bag, tmp_path, edit)
    text, n = recovered(bag)
    assert n == 2 * N_ROWS
    assert f"statistics count {2 * N_ROWS + 1} messages, the data holds {2 * N_ROWS}" in text
    assert lost_line(text) == 0


def test_first_seen_is_kept_and_shown(tmp_path, capsys):
    """A topic discovered 2.5 s into the recording: analyze and info say so, and recover of
    the crashed file keeps it (the channel record's metadata is rewritten as it was)."""
    from bag_helpers import LABELS, internals_msg
    bag = tmp_path / 'late'
    rows = synthetic_internals(400)
    w = BagWriter(str(bag), chunk_size=4096, chunk_interval=0.0)
    w.add_topic('/controller/internals', 'std_msgs/msg/Float64MultiArray', [qos_profile()],
                first_seen_ns=w.started_ns + 2_500_000_000)
    for k, r in enumerate(rows):
        w.write('/controller/internals', internals_msg(r, LABELS), 10**18 + k * 10**7)
    w.flush()
    w._file.abandon()                            # as after SIGKILL: no summary
    assert main(['recover', str(bag)]) == 0
    out = capsys.readouterr().out
    assert 'first seen after the recording started: /controller/internals 2.50 s' in out
    assert main(['analyze', str(bag)]) == 0
    assert '/controller/internals 2.50 s' in capsys.readouterr().out
    assert main(['info', str(bag)]) == 0
    assert '/controller/internals 2.50 s' in capsys.readouterr().out
    assert BagReader(str(bag)).topics()['/controller/internals'].seen_after_s == \
        pytest.approx(2.5)
