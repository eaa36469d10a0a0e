"""Read bags written by :mod:`arm_selforg.bag.writer` (or by rosbag2's MCAP plugin).

Robust by design: a chunk whose CRC or compression is broken is reported in
:attr:`BagReader.problems` and skipped, the chunks around it are still read; a file cut by a
crash (no summary, truncated tail) is scanned record by record up to its last complete chunk.
Every error that stops reading is a :class:`BagError` whose message says what and where.
"""
from __future__ import annotations

import glob
import os
import re
import struct
from dataclasses import dataclass
from typing import Iterator

from mcap.exceptions import McapError
from mcap.reader import SeekingReader
from mcap.records import Channel, Chunk, Footer, Message, Metadata, Schema
from mcap.stream_reader import StreamReader, breakup_chunk

from .metadata import TopicInfo, read_metadata_yaml

MAGIC = b'\x89MCAP0\r\n'
_STREAM_ERRORS = (McapError, EOFError, struct.error, ValueError, OSError, MemoryError,
                  UnicodeDecodeError, KeyError, IndexError)


class BagError(ValueError):
    """A path that is not a readable bag: the message says what is wrong and where."""


@dataclass(frozen=True)
class BagMessage:
    topic: str
    type: str
    data: bytes
    log_time: int        # ns, receive time
    publish_time: int    # ns, send time
    sequence: int = 0


def file_index(path: str) -> int:
    m = re.search(r'_(\d+)\.mcap$', path)
    return int(m.group(1)) if m else 0


def check_magic(path: str) -> None:
    try:
        with open(path, 'rb') as fh:
            head = fh.read(8)
    except OSError as exc:
        raise BagError(f'{path}: cannot read: {exc.strerror}') from None
    if head != MAGIC:
        what = 'empty' if not head else 'not an MCAP file (bad magic bytes)'
        raise BagError(f'{path}: {what}')


class McapScan:
    """Schemas, channels and chunk-by-chunk messages of one .mcap file."""

    def __init__(self, path: str):
        check_magic(path)
        self.path = path
        self.problems: list[str] = []
        self.schemas: dict[int, Schema] = {}
        self.channels: dict[int, Channel] = {}
        self.metadata: list[Metadata] = []
        self.summary = None
        self.complete = False         # footer and summary present
        self.compression = ''
        self.chunks_ok = 0
        self.chunks_bad = 0
        self.truncated = False
        try:
            with open(path, 'rb') as fh:
                summary = SeekingReader(fh, validate_crcs=False).get_summary()
            if summary is not None and summary.chunk_indexes is not None:
                self.summary = summary
                self.schemas.update(summary.schemas)
                self.channels.update(summary.channels)
                self.complete = True
        except _STREAM_ERRORS:
            self.summary = None

    def _problem(self, text: str) -> None:
        self.problems.append(f'{self.path}: {text}')

    def _chunk_records(self, chunk: Chunk, offset: int) -> list:
        try:
            records = breakup_chunk(chunk, validate_crc=True)
        except _STREAM_ERRORS + (Exception,) as exc:   # zstd/lz4 raise their own types
            self.chunks_bad += 1
            self._problem(f'corrupt chunk at byte {offset} ({type(exc).__name__}: '
                          f'{str(exc)[:80]}); its messages are skipped')
            return []
        self.chunks_ok += 1
        self.compression = chunk.compression or self.compression
        return records

    def _indexed(self) -> Iterator[Message]:
        size = os.path.getsize(self.path)
        with open(self.path, 'rb') as fh:
            for index in sorted(self.summary.chunk_indexes, key=lambda c: c.chunk_start_offset):
                off = index.chunk_start_offset
                if off + index.chunk_length > size:
                    self.chunks_bad += 1
                    self._problem(f'chunk at byte {off} lies beyond the end of the file')
                    continue
                fh.seek(off)
                try:
                    record = next(StreamReader(fh, skip_magic=True, emit_chunks=True).records)
                except _STREAM_ERRORS as exc:
                    self.chunks_bad += 1
                    self._problem(f'unreadable chunk at byte {off} ({type(exc).__name__})')
                    continue
                if not isinstance(record, Chunk):
                    self.chunks_bad += 1
                    self._problem(f'expected a chunk at byte {off}, found '
                                  f'{type(record).__name__}')
                    continue
                for rec in self._chunk_records(record, off):
                    if isinstance(rec, Message):
                        yield rec
            # metadata records live outside chunks
            for mi in (self.summary.metadata_indexes or []):
                fh.seek(mi.offset)
                try:
                    rec = next(StreamReader(fh, skip_magic=True).records)
                except _STREAM_ERRORS:
                    self._problem(f'unreadable metadata record at byte {mi.offset}')
                    continue
                if isinstance(rec, Metadata):
                    self.metadata.append(rec)

    def _linear(self) -> Iterator[Message]:
        with open(self.path, 'rb') as fh:
            reader = StreamReader(fh, emit_chunks=True)
            records = reader.records
            while True:
                offset = fh.tell()
                try:
                    record = next(records)
                except StopIteration:
                    return
                except _STREAM_ERRORS as exc:
                    self.truncated = True
                    self._problem(f'file ends in an incomplete record at byte {offset} '
                                  f'({type(exc).__name__}): the recording was cut there; read '
                                  f'{self.chunks_ok} complete chunks before it')
                    return
                if isinstance(record, Chunk):
                    for rec in self._chunk_records(record, offset):
                        if isinstance(rec, Schema):
                            self.schemas[rec.id] = rec
                        elif isinstance(rec, Channel):
                            self.channels[rec.id] = rec
                        elif isinstance(rec, Message):
                            yield rec
                elif isinstance(record, Schema):
                    self.schemas[record.id] = record
                elif isinstance(record, Channel):
                    self.channels[record.id] = record
                elif isinstance(record, Message):
                    yield record
                elif isinstance(record, Metadata):
                    self.metadata.append(record)
                elif isinstance(record, Footer):
                    return

    def messages(self, linear: bool = False) -> Iterator[Message]:
        """Raw MCAP messages in file order (indexed when the summary is there, unless
        ``linear``: then every record is scanned from the start, as after a crash)."""
        self.problems.clear()
        self.metadata.clear()
        self.chunks_ok = self.chunks_bad = 0
        self.truncated = False
        if self.complete and not linear:
            yield from self._indexed()
        else:
            yield from self._linear()

    def topic_of(self, channel_id: int) -> tuple[str, str] | None:
        ch = self.channels.get(channel_id)
        if ch is None:
            return None
        schema = self.schemas.get(ch.schema_id)
        return ch.topic, (schema.name if schema else '')


class BagReader:
    """A bag directory (metadata.yaml + .mcap files) or a single .mcap file.

    ``strict_metadata`` False accepts a directory without metadata.yaml (used by recover).
    """

    def __init__(self, path: str, *, strict_metadata: bool = True):
        self.path = os.path.abspath(path)
        self.problems: list[str] = []
        self.metadata: dict | None = None
        if not os.path.exists(path):
            raise BagError(f'{path}: no such file or directory')
        if os.path.isdir(path):
            meta = os.path.join(path, 'metadata.yaml')
            mcaps = sorted(glob.glob(os.path.join(glob.escape(path), '*.mcap')), key=file_index)
            if not os.path.isfile(meta):
                if not mcaps:
                    raise BagError(f'{path}: not a bag directory (no metadata.yaml and no '
                                   f'.mcap file)')
                if strict_metadata:
                    raise BagError(f'{meta}: missing (the recording was not finalised?); '
                                   f'run: arm_selforg recover {path}')
                self.files = mcaps
            else:
                try:
                    self.metadata = read_metadata_yaml(meta)
                except (OSError, ValueError) as exc:
                    raise BagError(f'{meta}: not a rosbag2 metadata file: {exc}') from None
                version = self.metadata.get('version')
                if not isinstance(version, int) or version > 9:
                    raise BagError(f'{meta}: metadata version {version!r} not supported '
                                   f'(1..9)')
                storage = self.metadata.get('storage_identifier')
                if storage != 'mcap':
                    raise BagError(f'{meta}: storage {storage!r} not supported (only mcap)')
                rel = self.metadata.get('relative_file_paths') or []
                self.files = [os.path.join(path, os.path.basename(str(r))) for r in rel]
                missing = [f for f in self.files if not os.path.isfile(f)]
                if missing:
                    raise BagError(f'{meta}: lists {", ".join(missing)} which does not exist')
        else:
            self.files = [path]
        self.scans = [McapScan(f) for f in self.files]

    @property
    def complete(self) -> bool:
        """Every file has its summary (the bag was closed properly)."""
        return all(s.complete for s in self.scans)

    def topics(self) -> dict[str, TopicInfo]:
        """Topic name -> TopicInfo with the counts of the summaries/metadata (not a scan)."""
        out: dict[str, TopicInfo] = {}
        for scan in self.scans:
            counts = {}
            if scan.summary is not None and scan.summary.statistics is not None:
                counts = scan.summary.statistics.channel_message_counts
            for cid, ch in scan.channels.items():
                schema = scan.schemas.get(ch.schema_id)
                t = out.setdefault(ch.topic, TopicInfo(
                    ch.topic, schema.name if schema else '',
                    ch.metadata.get('offered_qos_profiles', ''),
                    ch.metadata.get('topic_type_hash', '')))
                t.message_count += int(counts.get(cid, 0))
        if self.metadata:
            for entry in self.metadata.get('topics_with_message_count') or []:
                tm = entry.get('topic_metadata', {})
                name = tm.get('name')
                if name and name not in out:
                    out[name] = TopicInfo(name, tm.get('type', ''), '',
                                          tm.get('type_description_hash', ''),
                                          int(entry.get('message_count', 0)))
        return out

    def schema_text(self, msg_type: str) -> str:
        for scan in self.scans:
            for schema in scan.schemas.values():
                if schema.name == msg_type:
                    return schema.data.decode('utf-8', 'replace')
        return ''

    def custom_data(self) -> dict:
        return dict((self.metadata or {}).get('custom_data') or {})

    def messages(self, topics=None, start: int | None = None,
                 stop: int | None = None) -> Iterator[BagMessage]:
        """Messages in file order; ``topics`` a collection of names (None: all); ``start`` /
        ``stop`` log-time bounds in ns ([start, stop)). Skipped data lands in ``problems``."""
        self.problems.clear()
        wanted = None if topics is None else set(topics)
        for scan in self.scans:
            unknown = 0
            for m in scan.messages():
                t = scan.topic_of(m.channel_id)
                if t is None:
                    unknown += 1
                    continue
                if wanted is not None and t[0] not in wanted:
                    continue
                if (start is not None and m.log_time < start) or (
                        stop is not None and m.log_time >= stop):
                    continue
                yield BagMessage(t[0], t[1], m.data, m.log_time, m.publish_time, m.sequence)
            if unknown:
                scan.problems.append(f'{scan.path}: {unknown} messages on channels whose '
                                     f'definition was lost are skipped')
            self.problems.extend(scan.problems)

    def start_time(self) -> int | None:
        """First log time (ns) from the metadata or the summaries."""
        if self.metadata and self.metadata.get('message_count'):
            return int(self.metadata['starting_time']['nanoseconds_since_epoch'])
        if self.complete:
            starts = [s.summary.statistics.message_start_time for s in self.scans
                      if s.summary.statistics is not None and s.summary.statistics.message_count]
            return min(starts) if starts else None
        problems = list(self.problems)            # not finalised: scan for the earliest
        start = min((m.log_time for m in self.messages()), default=None)
        self.problems = problems
        return start


def open_bag(path: str) -> BagReader:
    """Open for reading; raises BagError with a one-line reason."""
    return BagReader(path)


__all__ = ['BagError', 'BagMessage', 'BagReader', 'McapScan', 'open_bag']
