"""One ``.mcap`` file read record by record, checked, and resynchronised after damage.

Two ways through a file. Indexed (the file's summary is present and its CRC matches): chunks
are read where the summary's chunk index says. Linear (a file cut by a crash, or a summary
that fails its CRC): every record from the start; a record that does not parse is skipped by
scanning forward for the next record that does (a chunk whose CRC and inner lengths hold, a
message index, a metadata record, the data end), so a corrupt byte costs at most the chunk it
is in. Each skipped byte range is a :class:`Damage` saying what was there and, where the
message index records after it or the summary's statistics tell, how many messages per channel
it held. The ``mcap`` library parses every record and checks every CRC; this module only finds
where records start.
"""
from __future__ import annotations

import io
import mmap
import os
import struct
import zlib
from dataclasses import dataclass, field
from typing import Iterator

from mcap.exceptions import McapError
from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.reader import SeekingReader
from mcap.records import (Channel, Chunk, DataEnd, Footer, Message, MessageIndex, Metadata,
                          Schema)
from mcap.stream_reader import StreamReader, get_chunk_data_stream

MAGIC = b'\x89MCAP0\r\n'
KNOWN_OPCODES = frozenset(int(o) for o in Opcode)
COMPRESSIONS = ('', 'zstd', 'lz4')
FOOTER_LENGTH = 20                    # summary_start, summary_offset_start (u64), crc (u32)
MAX_RECORD = 4 * 2**30                # the mcap reader's own record size limit
ERRORS = (McapError, EOFError, struct.error, ValueError, OSError, MemoryError,
          UnicodeDecodeError, KeyError, IndexError, OverflowError)


class BagError(ValueError):
    """A path that is not a readable bag: the message says what is wrong and where."""


class BadRecord(Exception):
    """No valid record at this offset (the reason in the message)."""


def check_magic(path: str) -> None:
    try:
        with open(path, 'rb') as fh:
            head = fh.read(8)
    except OSError as exc:
        raise BagError(f'{path}: cannot read: {exc.strerror}') from None
    if head != MAGIC:
        what = 'empty file' if not head else 'not an MCAP file (bad magic bytes)'
        raise BagError(f'{path}: {what}')


@dataclass
class Damage:
    """Bytes [start, end) of a file that could not be used, or a record that was rebuilt."""

    start: int
    end: int
    what: str
    lost: dict[int, int] | None = None     # channel id -> messages lost; None: not known
    cut: bool = False                      # the file ends here: cut by a crash
    repaired: bool = False                 # nothing lost (an index, summary or length field)
    times: tuple[int, int] | None = None   # log times (ns) of the lost chunk, if its header says


@dataclass
class ChunkSeen:
    """A chunk read in a linear scan: where it is and (offset, log_time) of its messages."""

    start: int
    end: int
    messages: dict[int, set] = field(default_factory=dict)
    indexes: dict[int, set] = field(default_factory=dict)   # from its message index records
    index_bytes: tuple[int, int] = (0, 0)


def _record(mm, pos: int):
    """The record at ``pos`` (not a chunk) and where the next one starts; BadRecord if none."""
    size = len(mm)
    if pos + 9 > size:
        raise BadRecord('file ends inside a record header')
    opcode, length = struct.unpack_from('<BQ', mm, pos)
    if opcode not in KNOWN_OPCODES and opcode < 0x80:
        raise BadRecord(f'unknown record type 0x{opcode:02x}')
    if length > MAX_RECORD or pos + 9 + length > size:
        raise BadRecord(f'record length {length} runs past the end of the file')
    if opcode >= 0x80:
        return opcode, pos + 9 + length        # a private record type (MCAP spec)
    buf = io.BytesIO(mm[pos:pos + 9 + length])
    try:
        rec = next(StreamReader(buf, skip_magic=True, emit_chunks=True,
                                record_size_limit=None).records)
    except (StopIteration, *ERRORS) as exc:
        raise BadRecord(f'{Opcode(opcode).name.lower()} record does not parse '
                        f'({type(exc).__name__})') from None
    if _size(rec) != 9 + length:        # the reader would take the rest as padding
        raise BadRecord(f'{Opcode(opcode).name.lower()} record does not match its length '
                        f'field')
    return rec, pos + 9 + length


def _size(rec) -> int:
    """Bytes the record takes when written (the ``mcap`` writer's own serialisation)."""
    builder = RecordBuilder()
    rec.write(builder)
    return builder.count


def _chunk_at(mm, pos: int) -> list[tuple[Chunk, int, str]]:
    """Ways to read a chunk at ``pos``: (chunk, end, which length field is wrong: '' none,
    'record' or 'data'), by the chunk's own data length and by the record's length field;
    [] if neither fits the file."""
    size = len(mm)
    if pos + 9 + 40 > size or mm[pos] != Opcode.CHUNK:
        return []
    length, = struct.unpack_from('<Q', mm, pos + 1)
    body = pos + 9
    start_t, end_t, usize, _crc, clen = struct.unpack_from('<QQQII', mm, body)
    if clen > 8 or usize > MAX_RECORD or start_t > end_t:
        return []
    try:
        compression = bytes(mm[body + 32:body + 32 + clen]).decode('ascii')
    except UnicodeDecodeError:
        return []
    if compression not in COMPRESSIONS:
        return []
    head = 32 + clen + 8
    data_len, = struct.unpack_from('<Q', mm, body + 32 + clen)
    ends = []
    inner_end = body + head + data_len
    outer_end = body + length
    if inner_end <= size:
        ends.append((inner_end, '' if inner_end == outer_end else 'record'))
    if length >= head and outer_end <= size and outer_end != inner_end:
        ends.append((outer_end, 'data'))
    out = []
    for end, wrong in ends:
        chunk = Chunk(compression=compression, data=bytes(mm[body + head:end]),
                      message_start_time=start_t, message_end_time=end_t,
                      uncompressed_crc=_crc, uncompressed_size=usize)
        out.append((chunk, end, wrong))
    return out


def _chunk_times(mm, pos: int) -> tuple[int, int] | None:
    """(message_start_time, message_end_time) of a chunk header at pos, if there is one."""
    if pos + 9 + 16 > len(mm) or mm[pos] != Opcode.CHUNK:
        return None
    start_t, end_t = struct.unpack_from('<QQ', mm, pos + 9)
    return (start_t, end_t) if 0 < start_t <= end_t else None


def chunk_contents(chunk: Chunk) -> list[tuple[int, object]]:
    """(offset in the uncompressed records, record) of a chunk; raises if it is corrupt (CRC,
    compression, a record that overruns). ``breakup_chunk`` without losing the offsets, which
    the message index refers to."""
    stream, total = get_chunk_data_stream(chunk, validate_crc=True)
    if chunk.uncompressed_size and total != chunk.uncompressed_size:
        raise ValueError(f'{total} bytes uncompressed, the chunk says {chunk.uncompressed_size}')
    out = []
    while stream.count < total:
        offset = stream.count
        opcode = stream.read1()
        length = stream.read8()
        if offset + 9 + length > total:
            raise ValueError(f'record at {offset} overruns the chunk')
        if opcode == Opcode.CHANNEL:
            out.append((offset, Channel.read(stream)))
        elif opcode == Opcode.SCHEMA:
            out.append((offset, Schema.read(stream)))
        elif opcode == Opcode.MESSAGE:
            out.append((offset, Message.read(stream, length)))
        else:
            stream.read(length)
        if stream.count != offset + 9 + length:
            raise ValueError(f'record at {offset} does not match its length')
    return out


def _bad_chunk_reason(exc: Exception) -> str:
    name = type(exc).__name__
    if name == 'CRCValidationError':
        return 'CRC mismatch'
    return f'{name}: {str(exc)[:60]}' if str(exc) else name


class McapScan:
    """Schemas, channels, messages and damage of one .mcap file."""

    def __init__(self, path: str):
        check_magic(path)
        self.path = path
        self.size = os.path.getsize(path)
        self.problems: list[str] = []
        self.schemas: dict[int, Schema] = {}
        self.channels: dict[int, Channel] = {}
        self.metadata: list[Metadata] = []
        self.summary = None
        self.summary_problem = ''      # why a summary that is there is not used
        self.complete = False          # footer and a summary that passes its checks
        self.compression = ''
        self.chunks_ok = 0
        self.chunks_bad = 0
        self.truncated = False
        self.damage: list[Damage] = []
        self.chunks: list[ChunkSeen] = []
        self.channel_mismatch: list[str] = []
        self._counts: dict[int, int] | None = None
        self._load_summary()

    # -- summary -------------------------------------------------------------------------
    def _load_summary(self) -> None:
        with open(self.path, 'rb') as fh:
            fh.seek(max(8, self.size - 8))
            if fh.read(8) != MAGIC:
                return              # not closed (cut by a crash): no summary to check
        try:
            with open(self.path, 'rb') as fh:
                summary = SeekingReader(fh, validate_crcs=False).get_summary()
                footer = self._footer(fh)
        except (StopIteration, *ERRORS) as exc:
            self.summary_problem = f'footer or summary unreadable ({type(exc).__name__})'
            return
        if summary is None or summary.chunk_indexes is None:
            return
        why = self._check_summary(summary, footer)
        if why:
            self.summary_problem = why
            return
        self.summary = summary
        self.schemas.update(summary.schemas)
        self.channels.update(summary.channels)
        self.complete = True

    def _footer(self, fh) -> Footer:
        pos = self.size - 8 - 9 - FOOTER_LENGTH
        fh.seek(pos)
        raw = fh.read(9 + FOOTER_LENGTH)
        rec, _ = _record(raw, 0)
        if not isinstance(rec, Footer):
            raise ValueError('no footer')
        return rec

    def _check_summary(self, summary, footer: Footer) -> str:
        """'' if the summary can be trusted, else why not (CRC, offsets, references)."""
        if footer.summary_crc:
            with open(self.path, 'rb') as fh:
                fh.seek(footer.summary_start)
                data = fh.read(self.size - 8 - 4 - footer.summary_start)
            if zlib.crc32(data) != footer.summary_crc:
                return 'summary CRC mismatch'
        for ci in summary.chunk_indexes:
            if ci.chunk_start_offset + ci.chunk_length > footer.summary_start:
                return f'chunk index points past the data (byte {ci.chunk_start_offset})'
        for cid, ch in summary.channels.items():
            if cid != ch.id or (ch.schema_id and ch.schema_id not in summary.schemas):
                return f'channel {cid} refers to a schema that is not there'
        return self._cross_check(summary)

    def _cross_check(self, summary) -> str:
        """Compare the summary's channels and schemas with their records in the data: each
        is in the chunk that holds its channel's first message (at most one chunk read per
        channel). '' if they agree (or the data has none to compare)."""
        first: dict[int, object] = {}
        for ci in sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset):
            for cid in ci.message_index_offsets:
                first.setdefault(cid, ci)
        wanted = {ci.chunk_start_offset: ci for ci in first.values()}
        with open(self.path, 'rb') as fh, mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ) \
                as mm:
            for off in sorted(wanted):
                for chunk, _, _ in _chunk_at(mm, off):
                    try:
                        contents = chunk_contents(chunk)
                    except Exception:    # zstd, lz4 and mcap raise their own types
                        continue
                    for _, rec in contents:
                        if isinstance(rec, Channel):
                            known = summary.channels.get(rec.id)
                            if known is None or (known.topic, known.schema_id,
                                                 known.metadata) != (rec.topic, rec.schema_id,
                                                                     rec.metadata):
                                said = known.topic if known is not None else 'nothing'
                                return (f'the summary\'s channel {rec.id} ({said!r}) differs '
                                        f'from its record in the data ({rec.topic!r})')
                        elif isinstance(rec, Schema):
                            known = summary.schemas.get(rec.id)
                            if known is None or (known.name, known.data) != (rec.name,
                                                                             rec.data):
                                return (f'the summary\'s schema {rec.id} differs from its '
                                        f'record in the data ({rec.name!r})')
                    break
        return ''

    def _problem(self, text: str) -> None:
        self.problems.append(f'{self.path}: {text}')

    def _chunk_messages(self, chunk, contents):
        """A good chunk's records: count it, note its schemas and channels, yield its
        (offset, Message) pairs."""
        self.chunks_ok += 1
        self.compression = chunk.compression or self.compression
        for offset, rec in contents:
            if isinstance(rec, Schema):
                self._note_schema(rec)
            elif isinstance(rec, Channel):
                self._note_channel(rec)
            elif isinstance(rec, Message):
                yield offset, rec

    def _note_channel(self, ch: Channel) -> None:
        """A channel record from the data section; it overrides a summary that disagrees."""
        known = self.channels.get(ch.id)
        if known is not None and (known.topic, known.schema_id, known.metadata) != \
                (ch.topic, ch.schema_id, ch.metadata):
            self._mismatch(f'the summary says channel {ch.id} is {known.topic!r}, its record '
                           f'in the data says {ch.topic!r}: the data is used')
        self.channels[ch.id] = ch

    def _note_schema(self, s: Schema) -> None:
        known = self.schemas.get(s.id)
        if known is not None and (known.name, known.data) != (s.name, s.data):
            self._mismatch(f'the summary says schema {s.id} is {known.name!r}, its record in '
                           f'the data says {s.name!r}: the data is used')
        self.schemas[s.id] = s

    def _mismatch(self, text: str) -> None:
        """A summary record the data contradicts: noted once (``channel_mismatch``)."""
        if text not in self.channel_mismatch:
            self.channel_mismatch.append(text)
            self._problem(text)

    # -- indexed -------------------------------------------------------------------------
    def _indexed(self) -> Iterator[Message]:
        with open(self.path, 'rb') as fh, mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ) \
                as mm:
            for index in sorted(self.summary.chunk_indexes, key=lambda c: c.chunk_start_offset):
                off = index.chunk_start_offset
                ways = _chunk_at(mm, off)
                if not ways:
                    self.chunks_bad += 1
                    self._problem(f'corrupt chunk at byte {off} (not a chunk record); its '
                                  f'messages are skipped')
                    continue
                contents = None
                for chunk, _, _ in ways:
                    try:
                        contents = chunk_contents(chunk)
                        break
                    except Exception as exc:    # zstd, lz4 and mcap raise their own types
                        why = _bad_chunk_reason(exc)
                if contents is None:
                    self.chunks_bad += 1
                    self._problem(f'corrupt chunk at byte {off} ({why}); its messages are '
                                  f'skipped')
                    continue
                for _, rec in self._chunk_messages(chunk, contents):
                    yield rec
            for mi in (self.summary.metadata_indexes or []):
                try:
                    rec, _ = _record(mm, mi.offset)
                except BadRecord:
                    rec = None
                if isinstance(rec, Metadata):
                    self.metadata.append(rec)
                else:
                    self._problem(f'unreadable metadata record at byte {mi.offset}')

    # -- linear --------------------------------------------------------------------------
    def _candidates(self, mm, start: int) -> Iterator[int]:
        """Offsets >= start where a record might begin, in increasing order."""
        patterns = [bytes([Opcode.CHUNK]), bytes([Opcode.MESSAGE_INDEX]),
                    bytes([Opcode.METADATA]), struct.pack('<BQ', Opcode.DATA_END, 4),
                    struct.pack('<BQ', Opcode.FOOTER, FOOTER_LENGTH)]
        nxt = [mm.find(p, start) for p in patterns]
        while True:
            live = [p for p in nxt if p >= 0]
            if not live:
                return
            q = min(live)
            yield q
            nxt = [mm.find(p, q + 1) if n == q else n for p, n in zip(patterns, nxt)]

    def _valid_at(self, mm, q: int) -> bool:
        """A record that parses starts at q and is followed by another record start (or the
        end of the file after a footer)."""
        if mm[q] == Opcode.CHUNK:
            for chunk, _, _ in _chunk_at(mm, q):
                try:
                    chunk_contents(chunk)
                    return True
                except Exception:    # zstd, lz4 and mcap raise their own types
                    continue
            return False
        if mm[q] == Opcode.MESSAGE_INDEX:       # cheap shape check before parsing
            if q + 15 > len(mm):
                return False
            length, = struct.unpack_from('<Q', mm, q + 1)
            entries, = struct.unpack_from('<I', mm, q + 11)
            if length < 6 or entries != length - 6 or entries % 16:
                return False
        try:
            rec, end = _record(mm, q)
        except BadRecord:
            return False
        if isinstance(rec, Footer):
            return end == len(mm) - 8
        if isinstance(rec, MessageIndex) and (rec.channel_id == 0 and not rec.records):
            return False
        return end + 9 <= len(mm) and mm[end] in KNOWN_OPCODES

    def _resync(self, mm, start: int) -> int | None:
        for q in self._candidates(mm, start):
            if self._valid_at(mm, q):
                return q
        return None

    def _linear(self) -> Iterator[Message]:
        with open(self.path, 'rb') as fh, mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ) \
                as mm:
            size = len(mm)
            pos = 8
            last: ChunkSeen | Damage | None = None      # what message indexes belong to
            while pos < size:
                if mm[pos] == Opcode.CHUNK:
                    got = yield from self._linear_chunk(mm, pos)
                    if got is not None:
                        last, pos = got
                        continue
                    # not even a chunk's shape: fall through to resynchronise
                    rec, reason = None, 'chunk record does not parse'
                else:
                    try:
                        rec, end = _record(mm, pos)
                        reason = ''
                    except BadRecord as exc:
                        rec, reason = None, str(exc)
                if reason:
                    q = self._resync(mm, pos + 1)
                    if q is None:
                        self.truncated = True
                        self._problem(f'file ends in an incomplete record at byte {pos} '
                                      f'({reason}): the recording was cut there; read '
                                      f'{self.chunks_ok} complete chunks before it')
                        last = Damage(pos, size, f'incomplete record ({reason})', lost=None,
                                      cut=True, times=_chunk_times(mm, pos))
                        self.damage.append(last)
                        return
                    last = Damage(pos, q, f'unreadable bytes ({reason})', lost={},
                                  times=_chunk_times(mm, pos))
                    self.damage.append(last)
                    self._problem(f'bytes {pos}-{q} unreadable ({reason}); reading on at the '
                                  f'next record')
                    pos = q
                    continue
                if isinstance(rec, int):     # private type, or a damaged type byte
                    last = Damage(pos, end, f'record of unknown type 0x{rec:02x} skipped',
                                  lost={})
                    self.damage.append(last)
                    self._problem(f'bytes {pos}-{end}: {last.what}')
                    pos = end
                    continue
                pos = end
                if isinstance(rec, MessageIndex):
                    self._note_index(last, rec, pos)
                    continue
                if isinstance(rec, Schema):
                    self._note_schema(rec)
                elif isinstance(rec, Channel):
                    self._note_channel(rec)
                elif isinstance(rec, Message):
                    yield rec
                elif isinstance(rec, Metadata):
                    self.metadata.append(rec)
                elif isinstance(rec, (DataEnd, Footer)):
                    return                      # the summary section follows
                last = None

    def _linear_chunk(self, mm, pos: int):
        """Read the chunk at pos: (ChunkSeen or Damage, next offset), or None if no chunk."""
        ways = _chunk_at(mm, pos)
        if not ways:
            return None
        why = ''
        for chunk, end, wrong in ways:
            try:
                contents = chunk_contents(chunk)
            except Exception as exc:    # zstd, lz4 and mcap raise their own types
                why = why or _bad_chunk_reason(exc)
                continue
            if wrong:
                other = 'its data length' if wrong == 'record' else "the record's length"
                d = Damage(pos, pos + 9, f'{wrong} length field of the chunk at byte {pos} '
                           f'wrong; the chunk was read by {other} (its CRC holds)',
                           repaired=True)
                self.damage.append(d)
                self._problem(d.what)
            seen = ChunkSeen(pos, end)
            for offset, rec in self._chunk_messages(chunk, contents):
                seen.messages.setdefault(rec.channel_id, set()).add((rec.log_time, offset))
                yield rec
            self.chunks.append(seen)
            return seen, end
        # every reading fails: the chunk is lost; go on after it if a record starts there
        self.chunks_bad += 1
        ends = [end for _, end, _ in ways if end == len(mm) or self._valid_at(mm, end)]
        if ends:
            end = ends[0]
        else:
            end = self._resync(mm, pos + 1)
            if end is None:
                end = len(mm)
        d = Damage(pos, end, f'corrupt chunk ({why})', lost={}, times=_chunk_times(mm, pos))
        self.damage.append(d)
        self._problem(f'corrupt chunk at byte {pos} ({why}); its messages are skipped')
        if end == len(mm):
            d.cut = True
            self.truncated = True
        return d, end

    def _note_index(self, last, rec: MessageIndex, end: int) -> None:
        if isinstance(last, Damage):
            if last.lost is not None:
                last.lost[rec.channel_id] = last.lost.get(rec.channel_id, 0) + len(rec.records)
        elif isinstance(last, ChunkSeen):
            last.indexes[rec.channel_id] = set(rec.records)
            a = last.index_bytes[0] or last.end
            last.index_bytes = (a, end)

    def check_indexes(self) -> None:
        """Message index records that do not match their chunk become repaired damage."""
        for c in self.chunks:
            if not c.indexes:
                continue            # a writer that writes no message index: nothing to check
            if c.indexes != c.messages:
                a, b = c.index_bytes
                d = Damage(a, b, f'message index of the chunk at byte {c.start} does not '
                           f'match the chunk', repaired=True)
                self.damage.append(d)
                self._problem(d.what)

    def messages(self, linear: bool = False) -> Iterator[Message]:
        """Raw MCAP messages in file order (indexed when the summary is there and passes its
        checks, unless ``linear``: then every record is scanned from the start)."""
        self.problems.clear()
        self.metadata.clear()
        self.damage.clear()
        self.chunks.clear()
        self.channel_mismatch.clear()
        self.chunks_ok = self.chunks_bad = 0
        self.truncated = False
        if self.summary_problem:
            self._problem(f'{self.summary_problem}: the summary is ignored, every record is '
                          f'read instead')
        if self.complete and not linear:
            yield from self._indexed()
        else:
            yield from self._linear()

    def channel_counts(self) -> dict[int, int]:
        """Messages per channel id: the summary's statistics, else counted in one linear pass
        (cached; it also finds the channels of a file without a usable summary)."""
        if self.summary is not None and self.summary.statistics is not None:
            return dict(self.summary.statistics.channel_message_counts)
        if self._counts is None:
            counts: dict[int, int] = {}
            problems = list(self.problems)
            for m in self.messages():
                counts[m.channel_id] = counts.get(m.channel_id, 0) + 1
            self.problems = problems
            self._counts = counts
        return dict(self._counts)

    def topic_of(self, channel_id: int) -> tuple[str, str] | None:
        ch = self.channels.get(channel_id)
        if ch is None:
            return None
        schema = self.schemas.get(ch.schema_id)
        return ch.topic, (schema.name if schema else '')


__all__ = ['BagError', 'Damage', 'McapScan', 'check_magic']
