"""Rebuild a bag cut by a crash: summary and index of every .mcap file, and metadata.yaml.

Each file is scanned record by record (CRC-checked); complete chunks are kept, a corrupt chunk
is dropped (reported), the scan stops at the first incomplete record (the crash point). A
file that needs no repair is left as it is; a damaged one is rewritten through the ``mcap``
writer (same compression) and the original kept beside it as ``<file>.orig`` unless
``backup=False``. Channels whose definition was lost with a corrupt chunk are restored from
the provisional metadata.yaml the writer keeps (its topic order is the channel id order).
"""
from __future__ import annotations

import glob
import os
from dataclasses import dataclass, field

from . import msgdefs
from .metadata import (BagInfo, FileInfo, TopicInfo, dump_qos, read_metadata_yaml,
                       write_metadata_yaml)
from .reader import BagError, McapScan, check_magic, file_index
from .writer import McapFile


@dataclass
class FileReport:
    path: str
    messages: int = 0
    chunks_ok: int = 0
    chunks_bad: int = 0
    truncated: bool = False
    rewritten: bool = False
    dropped: bool = False
    problems: list[str] = field(default_factory=list)


@dataclass
class RecoverReport:
    path: str
    metadata_path: str = ''
    files: list[FileReport] = field(default_factory=list)
    topics: dict[str, int] = field(default_factory=dict)

    @property
    def messages(self) -> int:
        return sum(f.messages for f in self.files)

    def lines(self) -> list[str]:
        out = []
        for f in self.files:
            if f.dropped:
                out.append(f'{f.path}: no readable data, left out of the bag')
                continue
            state = 'rebuilt' if f.rewritten else 'intact'
            cut = ', cut by a crash' if f.truncated else ''
            bad = f', {f.chunks_bad} corrupt chunks dropped' if f.chunks_bad else ''
            out.append(f'{f.path}: {state}, {f.messages} messages in {f.chunks_ok} chunks'
                       f'{bad}{cut}')
        for name, n in sorted(self.topics.items()):
            out.append(f'  {name}: {n}')
        out.append(f'wrote {self.metadata_path} ({self.messages} messages)')
        return out


def _provisional_topics(directory: str) -> tuple[list[dict], dict]:
    path = os.path.join(directory, 'metadata.yaml')
    try:
        body = read_metadata_yaml(path)
    except (OSError, ValueError):
        return [], {}
    topics = [e.get('topic_metadata', {}) for e in body.get('topics_with_message_count') or []]
    return topics, dict(body.get('custom_data') or {})


def _definition(scan: McapScan, channel) -> msgdefs.MessageDefinition:
    schema = scan.schemas.get(channel.schema_id)
    if schema is None:
        raise msgdefs.UnknownMessageType(f'schema {channel.schema_id} lost')
    return msgdefs.MessageDefinition(schema.name, schema.encoding,
                                     schema.data.decode('utf-8', 'replace'),
                                     channel.metadata.get('topic_type_hash', ''))


def _recover_file(path: str, fallback: list[dict], info: BagInfo, topics: dict,
                  backup: bool) -> FileReport:
    rep = FileReport(path)
    try:
        check_magic(path)
    except BagError as exc:
        rep.dropped = True
        rep.problems.append(str(exc))
        return rep
    scan = McapScan(path)
    # channel id -> (TopicInfo, definition): from the file, else from the provisional list
    resolved: dict[int, tuple[TopicInfo, msgdefs.MessageDefinition]] = {}

    def resolve(cid: int):
        if cid in resolved:
            return resolved[cid]
        ch = scan.channels.get(cid)
        try:
            if ch is not None:
                d = _definition(scan, ch)
                t = TopicInfo(ch.topic, d.name, ch.metadata.get('offered_qos_profiles', ''),
                              ch.metadata.get('topic_type_hash', ''))
            elif 0 < cid <= len(fallback):
                tm = fallback[cid - 1]
                d = msgdefs.lookup(tm['type'])
                t = TopicInfo(tm['name'], d.name, dump_qos(tm.get('offered_qos_profiles') or []),
                              tm.get('type_description_hash', '') or d.type_hash)
            else:
                return None
        except (msgdefs.UnknownMessageType, KeyError, TypeError):
            return None
        resolved[cid] = (t, d)
        return resolved[cid]

    messages = []
    lost = 0
    for m in scan.messages(linear=True):
        if resolve(m.channel_id) is None:
            lost += 1
            continue
        messages.append(m)
    rep.chunks_ok, rep.chunks_bad, rep.truncated = scan.chunks_ok, scan.chunks_bad, scan.truncated
    rep.problems.extend(scan.problems)
    if lost:
        rep.problems.append(f'{path}: {lost} messages on channels with no definition dropped')
    fi = FileInfo(os.path.basename(path))
    for m in messages:
        t = resolved[m.channel_id][0]
        topics.setdefault(t.name, TopicInfo(t.name, t.type, t.qos, t.type_hash))
        topics[t.name].message_count += 1
        if fi.message_count == 0:
            fi.start_ns = fi.end_ns = m.log_time
        fi.start_ns, fi.end_ns = min(fi.start_ns, m.log_time), max(fi.end_ns, m.log_time)
        fi.message_count += 1
    rep.messages = fi.message_count
    info.files.append(fi)
    damaged = not scan.complete or scan.chunks_bad or lost or scan.truncated
    if damaged:
        tmp = path + '.recovering'
        if os.path.exists(tmp):
            os.unlink(tmp)
        out = McapFile(tmp, scan.compression or 'none', fsync=True)
        for cid in sorted({m.channel_id for m in messages}):
            t, d = resolved[cid]
            out.add_channel(t, d)
        for m in messages:
            out.write(resolved[m.channel_id][0].name, m.data, m.log_time, m.publish_time,
                      m.sequence)
        info.topics = list(topics.values())
        out.close(info.serialized())
        if backup:
            os.replace(path, path + '.orig')
        os.replace(tmp, path)
        rep.rewritten = True
    return rep


def recover(path: str, backup: bool = True) -> RecoverReport:
    """Repair the bag at ``path`` (directory, or a single .mcap file) in place."""
    if not os.path.exists(path):
        raise BagError(f'{path}: no such file or directory')
    report = RecoverReport(os.path.abspath(path))
    info = BagInfo()
    topics: dict[str, TopicInfo] = {}
    if os.path.isfile(path):
        report.files.append(_recover_file(path, [], info, topics, backup))
        if report.files[0].dropped:
            raise BagError(report.files[0].problems[0])
        report.topics = {t.name: t.message_count for t in topics.values()}
        report.metadata_path = '(single file: no metadata.yaml)'
        return report
    fallback, custom = _provisional_topics(path)
    files = sorted((f for f in glob.glob(os.path.join(glob.escape(path), '*.mcap'))),
                   key=file_index)
    if not files:
        raise BagError(f'{path}: no .mcap files to recover')
    info.custom_data = custom
    for f in files:
        rep = _recover_file(f, fallback, info, topics, backup)
        report.files.append(rep)
    info.topics = list(topics.values())
    report.topics = {t.name: t.message_count for t in topics.values()}
    report.metadata_path = write_metadata_yaml(path, info)
    return report
