"""Read bags written by :mod:`arm_selforg.bag.writer` (or by rosbag2's MCAP plugin).

Robust by design (:mod:`arm_selforg.bag.scan`): a chunk whose CRC or compression is broken is
reported in :attr:`BagReader.problems` and skipped, the chunks around it are still read; a file
cut by a crash (no summary, truncated tail) or whose summary fails its CRC is scanned record by
record, resynchronising after a damaged record.
Every error that stops reading is a :class:`BagError` whose message says what and where.
"""
from __future__ import annotations

import glob
import os
import re
from dataclasses import dataclass
from typing import Iterator

from .metadata import TopicInfo, read_metadata_yaml
from .scan import BagError, McapScan, check_magic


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
                for f in mcaps:         # a folder of files that only look like a bag
                    check_magic(f)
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
        """Topic name -> TopicInfo with the counts of the summaries (a file without a summary
        it can trust is read through once to count), then the topics only metadata.yaml
        names."""
        out: dict[str, TopicInfo] = {}
        for scan in self.scans:
            counts = scan.channel_counts()
            for cid, ch in scan.channels.items():
                schema = scan.schemas.get(ch.schema_id)
                t = out.setdefault(ch.topic, TopicInfo.from_channel(
                    ch.topic, schema.name if schema else '', ch.metadata))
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


__all__ = ['BagError', 'BagMessage', 'BagReader', 'McapScan', 'check_magic', 'open_bag']
