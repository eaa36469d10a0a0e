"""Write rosbag2-compatible MCAP bags: a directory with metadata.yaml and <name>_<i>.mcap.

Layout (docs/CHOICES.md, "Bags"; ../shared/ROSBAG2-MCAP.md): header profile ``ros2``; one
``ros2msg`` schema per type with the full definition text; one ``cdr`` channel per topic with
``offered_qos_profiles`` and ``topic_type_hash``; chunked and indexed (the ``mcap`` library's
writer), chunks optionally zstd/lz4 compressed; a ``rosbag2`` metadata record with
``serialized_metadata`` in every file; split by size or duration.

Crash safety: a chunk is closed (and the file flushed and fsync'ed) at least every
``chunk_interval`` seconds, so after SIGKILL or power loss everything up to the last complete
chunk is on disk; ``metadata.yaml`` is written at the start and whenever a topic or a file is
added (message counts 0 until the bag is closed), so :func:`arm_selforg.bag.recover.recover` knows
the files and topics. Each topic's channel record carries when it was first seen and when the
recording started (``metadata.FIRST_SEEN_KEY``), so a late discovery shows after a crash too.

Disk full (or any write error): the call raises :class:`BagWriteError` with one line, the bag
stops taking messages and is left like a bag cut by a crash (complete chunks readable,
``recover`` rebuilds it); :meth:`BagWriter.close` then finishes what it can without raising.
"""
from __future__ import annotations

import contextlib
import json
import os
import threading
import time

from mcap.writer import CompressionType, Writer

from . import msgdefs
from .metadata import BagInfo, FileInfo, TopicInfo, dump_qos, write_metadata_yaml

COMPRESSIONS = {'none': CompressionType.NONE, 'zstd': CompressionType.ZSTD,
                'lz4': CompressionType.LZ4}
DEFAULT_CHUNK_SIZE = 768 * 1024      # bytes, mcap's C++ writer default (used by rosbag2)
DEFAULT_CHUNK_INTERVAL = 1.0         # s: the most a crash can lose
LIBRARY = 'arm_selforg.bag'


class BagWriteError(RuntimeError):
    """The bag cannot be created or written (path exists, disk full, ...)."""


class McapFile:
    """One ``.mcap`` file of a bag: schemas, channels, messages, per-file statistics."""

    def __init__(self, path: str, compression: str = 'none',
                 chunk_size: int = DEFAULT_CHUNK_SIZE, fsync: bool = True):
        if compression not in COMPRESSIONS:
            raise ValueError(f'compression {compression!r}: allowed {", ".join(COMPRESSIONS)}')
        self.path = path
        self.fsync = fsync
        self._fh = open(path, 'xb')
        self._writer = Writer(self._fh, chunk_size=chunk_size,
                              compression=COMPRESSIONS[compression])
        self._writer.start(profile='ros2', library=LIBRARY)
        self._fh.flush()
        self._schemas: dict[str, int] = {}
        self.channels: dict[str, int] = {}
        self.info = FileInfo(os.path.basename(path))
        self.pending = 0                     # bytes in the open chunk
        self.last_flush = time.monotonic()
        self.closed = False

    def add_channel(self, topic: TopicInfo, definition: msgdefs.MessageDefinition,
                    message_encoding: str = 'cdr') -> None:
        if topic.name in self.channels:
            return
        sid = self._schemas.get(definition.name)
        if sid is None:
            sid = self._writer.register_schema(definition.name, definition.encoding,
                                               definition.text.encode('utf-8'))
            self._schemas[definition.name] = sid
        self.channels[topic.name] = self._writer.register_channel(
            topic.name, message_encoding, sid, topic.channel_metadata())

    def add_metadata(self, name: str, data: dict) -> None:
        """An MCAP metadata record (written at once, outside the chunks)."""
        self._writer.add_metadata(name, data)

    def write(self, topic: str, data: bytes, log_time: int, publish_time: int,
              sequence: int = 0) -> None:
        self._writer.add_message(self.channels[topic], log_time, data, publish_time, sequence)
        info = self.info
        if info.message_count == 0:
            info.start_ns = info.end_ns = log_time
        else:
            info.start_ns = min(info.start_ns, log_time)
            info.end_ns = max(info.end_ns, log_time)
        info.message_count += 1
        self.pending += len(data) + 31

    def size(self) -> int:
        return self._fh.tell() + self.pending

    def flush(self) -> None:
        """Close the open chunk and push it to disk."""
        self._writer.flush()
        if self.fsync:
            os.fsync(self._fh.fileno())
        self.pending = 0
        self.last_flush = time.monotonic()

    def abandon(self) -> None:
        """Close the file without a summary (after a write error: the writer's state is not
        to be trusted); it reads like a file cut by a crash."""
        if not self.closed:
            self.closed = True
            try:
                self._fh.close()
            except OSError:
                pass

    def close(self, serialized_metadata: str) -> None:
        if self.closed:
            return
        self._writer.add_metadata('rosbag2', {'serialized_metadata': serialized_metadata})
        self._writer.finish()
        self._fh.flush()
        if self.fsync:
            os.fsync(self._fh.fileno())
        self._fh.close()
        self.closed = True


class BagWriter:
    """A bag directory being written. Thread-safe; use as a context manager or call close().

    ``max_file_size`` (bytes) and ``max_duration`` (s, of log time) split into ``_1``, ``_2``
    ... files (0: never). ``custom_data`` (str -> str) goes into metadata.yaml.
    """

    def __init__(self, path: str, *, compression: str = 'none',
                 chunk_size: int = DEFAULT_CHUNK_SIZE,
                 chunk_interval: float = DEFAULT_CHUNK_INTERVAL, max_file_size: int = 0,
                 max_duration: float = 0.0, custom_data: dict | None = None, fsync: bool = True):
        if compression not in COMPRESSIONS:
            raise BagWriteError(f'compression {compression!r}: allowed '
                                f'{", ".join(COMPRESSIONS)}')
        path = os.path.abspath(path)
        if os.path.exists(path) and (not os.path.isdir(path) or os.listdir(path)):
            raise BagWriteError(f'{path} already exists: choose a new bag directory')
        try:
            os.makedirs(path, exist_ok=True)
        except OSError as exc:
            raise BagWriteError(f'cannot create bag directory {path}: {exc.strerror}') from None
        self.path = path
        self.name = os.path.basename(path.rstrip(os.sep)) or 'bag'
        self.compression = compression
        self.chunk_size = int(chunk_size)
        self.chunk_interval = float(chunk_interval)
        self.max_file_size = int(max_file_size)
        self.max_duration_ns = int(max_duration * 1e9)
        self.fsync = fsync
        self.started_ns = time.time_ns()
        self.failed = ''                  # the write error that stopped the bag
        self.info = BagInfo(custom_data=dict(custom_data or {}))
        self.topics: dict[str, TopicInfo] = {}
        self._definitions: dict[str, msgdefs.MessageDefinition] = {}
        self._lock = threading.RLock()
        self._file: McapFile | None = None
        self.closed = False
        with self._guard():
            self._open_file()

    @contextlib.contextmanager
    def _guard(self):
        """Turn a write error (ENOSPC, EFBIG, EIO ...) into one BagWriteError; the bag stops."""
        if self.failed:
            raise BagWriteError(self.failed)
        try:
            yield
        except OSError as exc:
            self.failed = (f'{self.path}: cannot write: {exc.strerror or exc}: the bag stopped '
                           f'taking messages (complete chunks are kept; arm_selforg recover '
                           f'{self.path} rebuilds its index)')
            if self._file is not None:
                self._file.abandon()
            raise BagWriteError(self.failed) from None

    # -- files ---------------------------------------------------------------------------
    def _open_file(self) -> None:
        index = len(self.info.files)
        f = McapFile(os.path.join(self.path, f'{self.name}_{index}.mcap'), self.compression,
                     self.chunk_size, self.fsync)
        for name, topic in self.topics.items():
            f.add_channel(topic, self._definitions[name])
        self._file = f
        self.info.files.append(f.info)
        write_metadata_yaml(self.path, self.info)

    def _split_due(self, log_time: int) -> bool:
        f = self._file
        if f.info.message_count == 0:
            return False
        if self.max_file_size and f.size() >= self.max_file_size:
            return True
        return bool(self.max_duration_ns and log_time - f.info.start_ns >= self.max_duration_ns)

    def _close_file(self) -> None:
        self._file.close(self.info.serialized())

    # -- API -----------------------------------------------------------------------------
    def add_topic(self, name: str, msg_type: str, qos_profiles: list[dict] | None = None, *,
                  definition: msgdefs.MessageDefinition | None = None,
                  qos: str | None = None, first_seen_ns: int | None = None) -> TopicInfo:
        """Declare a topic; its schema is looked up unless ``definition`` is given;
        ``first_seen_ns`` (ns since the epoch) when the topic was discovered, stored with it.

        Raises :class:`msgdefs.UnknownMessageType` when the type is not installed.
        """
        if not name.startswith('/'):
            name = '/' + name        # bags hold fully qualified names, as rosbag2's do
        with self._lock:
            if name in self.topics:
                return self.topics[name]
            if definition is None:
                definition = msgdefs.lookup(msg_type)
            topic = TopicInfo(name, msgdefs.canonical(msg_type),
                              qos if qos is not None else dump_qos(qos_profiles or []),
                              definition.type_hash)
            if first_seen_ns:
                topic.first_seen_ns, topic.recording_start_ns = first_seen_ns, self.started_ns
                seen = json.loads(self.info.custom_data.get('arm_selforg.first_seen', '{}'))
                seen[name] = {'first_seen_ns': first_seen_ns,
                              'recording_start_ns': self.started_ns}
                self.info.custom_data['arm_selforg.first_seen'] = json.dumps(seen)
            with self._guard():
                self.topics[name] = topic
                self._definitions[name] = definition
                self.info.topics.append(topic)
                self._file.add_channel(topic, definition)
                write_metadata_yaml(self.path, self.info)
            return topic

    def write(self, topic: str, data: bytes, log_time: int, publish_time: int | None = None,
              sequence: int = 0) -> None:
        """Append one serialized (CDR) message; times in ns since the epoch."""
        with self._lock:
            if self.closed:
                raise BagWriteError(f'{self.path}: bag already closed')
            info = self.topics.get(topic)
            if info is None and not topic.startswith('/'):
                topic = '/' + topic
                info = self.topics.get(topic)
            if info is None:
                raise BagWriteError(f'topic {topic!r} was not added to {self.path}')
            with self._guard():
                if self._split_due(log_time):
                    self.split()
                self._file.write(topic, bytes(data), int(log_time),
                                 int(log_time if publish_time is None else publish_time),
                                 int(sequence) & 0xFFFFFFFF)
                info.message_count += 1
                if time.monotonic() - self._file.last_flush >= self.chunk_interval:
                    self._file.flush()

    def flush(self) -> None:
        """Close the open chunk (call periodically so quiet bags reach the disk too)."""
        with self._lock:
            if not self.closed and self._file.pending:
                with self._guard():
                    self._file.flush()

    def flush_if_due(self) -> None:
        with self._lock:
            if (not self.closed and self._file.pending
                    and time.monotonic() - self._file.last_flush >= self.chunk_interval):
                with self._guard():
                    self._file.flush()

    def split(self) -> None:
        """Finish the current file and continue in the next one."""
        with self._lock, self._guard():
            self._close_file()
            self._open_file()

    @property
    def message_count(self) -> int:
        return sum(f.message_count for f in self.info.files)

    def close(self) -> str:
        """Finish the last file and write the final metadata.yaml; returns its path. After a
        write error: no summary is written (the file stays as a crash leaves it), the
        metadata.yaml only if there is room, and nothing is raised again (``failed`` says
        why)."""
        with self._lock:
            path = os.path.join(self.path, 'metadata.yaml')
            if self.closed:
                return path
            self.closed = True
            if not self.failed:
                with self._guard():          # a write error here raises, once
                    self._close_file()
                    return write_metadata_yaml(self.path, self.info)
            self._file.abandon()
            with contextlib.suppress(OSError):
                write_metadata_yaml(self.path, self.info)
            return path

    def __enter__(self) -> 'BagWriter':
        return self

    def __exit__(self, *exc) -> None:
        self.close()
