"""Rebuild a damaged bag: summary and index of every .mcap file, and metadata.yaml.

Each file is read record by record (:mod:`arm_selforg.bag.scan`: CRCs checked, a damaged
record skipped by resynchronising on the next valid one), so a corrupt byte costs at most the
chunk it is in; the message index records are checked against their chunks and the summary
against its CRC and the data. A file that passes every check is left as it is; any other is
rewritten through the ``mcap`` writer (same compression) and the original kept beside it as
``<file>.orig`` unless ``backup=False``. The report says what was lost: which byte ranges,
and how many messages per topic where the summary's statistics or the message index tell.
Channels whose definition was lost with a corrupt chunk are restored from the provisional
metadata.yaml the writer keeps (its topic order is the channel id order).

All rewritten files and metadata.yaml are written beside the originals first; only when every
write succeeded do they replace them, so a full disk leaves the bag as it was (and no
``*.recovering`` file) and raises one :class:`BagError`.
"""
from __future__ import annotations

import contextlib
import glob
import json
import os
from dataclasses import dataclass, field

from . import msgdefs
from .metadata import (BagInfo, FileInfo, TopicInfo, dump_qos, first_seen_lines,
                       read_metadata_yaml, write_metadata_yaml)
from .reader import BagError, McapScan, check_magic, file_index
from .scan import Damage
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
    damage: list[Damage] = field(default_factory=list)
    why: list[str] = field(default_factory=list)          # why the file had to be rebuilt
    lost: dict[str, int] = field(default_factory=dict)    # topic -> messages lost (known)
    lost_exact: bool = False        # from the summary's statistics: every loss counted
    channel_topics: dict[int, str] = field(default_factory=dict)
    tmp: str = ''                   # the rebuilt file, until it replaces the original
    start_ns: int = 0               # first kept log time (times in the report are from it)
    damaged: bool = False           # needs rebuilding (rewritten says whether it was)

    def lines(self) -> list[str]:
        if self.dropped:
            return [f'{self.path}: no readable data, left out of the bag']
        state = ('rebuilt' if self.rewritten else
                 'damaged (arm_selforg recover rebuilds it)' if self.damaged else 'intact')
        bad = f', {self.chunks_bad} corrupt chunks dropped' if self.chunks_bad else ''
        cut = ', cut by a crash' if self.truncated else ''
        out = [f'{self.path}: {state}, {self.messages} messages in {self.chunks_ok} chunks'
               f'{bad}{cut}']
        for reason in self.why:
            out.append(f'  {reason}')
        for d in self.damage:
            if d.repaired:
                out.append(f'  repaired (no message lost): {d.what}')
                continue
            where = f'bytes {d.start}-{d.end}'
            if d.times and self.start_ns:
                a, b = ((t - self.start_ns) * 1e-9 for t in d.times)
                where += f' (log time {a:.2f}-{b:.2f} s)'
            if d.cut:
                out.append(f'  {where}: {d.what}: the recording ends there (cut by a crash)')
                continue
            if d.lost is None:
                what = 'messages lost there: not known (no index)'
            elif d.lost:
                what = 'lost ' + ', '.join(f'{self.channel_topics.get(c, f"channel {c}")} {n}'
                                           for c, n in sorted(d.lost.items()))
            else:
                what = 'no message index follows it (messages in it, if any, not counted here)'
            out.append(f'  {where}: {d.what}: {what}')
        if self.lost:
            total = sum(self.lost.values())
            how = ' (the summary\'s statistics)' if self.lost_exact else \
                ' (from the message index after each damaged chunk)'
            out.append(f'  lost {total} messages{how}: ' +
                       ', '.join(f'{t} {n}' for t, n in sorted(self.lost.items())))
        elif self.rewritten and self.lost_exact:
            out.append('  no message lost (checked against the summary\'s statistics)')
        return out


@dataclass
class RecoverReport:
    path: str
    metadata_path: str = ''
    files: list[FileReport] = field(default_factory=list)
    topics: dict[str, int] = field(default_factory=dict)
    first_seen: list[str] = field(default_factory=list)

    @property
    def messages(self) -> int:
        return sum(f.messages for f in self.files)

    def lines(self) -> list[str]:
        out = []
        for f in self.files:
            out.extend(f.lines())
        if self.metadata_path:          # not after a check that wrote nothing
            for name, n in sorted(self.topics.items()):
                out.append(f'  {name}: {n}')
        out.extend(self.first_seen)
        if self.metadata_path:
            out.append(f'wrote {self.metadata_path} ({self.messages} messages)')
        return out


def _provisional(directory: str) -> tuple[list[dict], dict]:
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


def _fallback_topic(tm: dict, custom: dict) -> tuple[TopicInfo, msgdefs.MessageDefinition]:
    d = msgdefs.lookup(tm['type'])
    t = TopicInfo(tm['name'], d.name, dump_qos(tm.get('offered_qos_profiles') or []),
                  tm.get('type_description_hash', '') or d.type_hash)
    try:
        seen = json.loads(custom.get('arm_selforg.first_seen', '{}')).get(t.name) or {}
        t.first_seen_ns = int(seen.get('first_seen_ns', 0))
        t.recording_start_ns = int(seen.get('recording_start_ns', 0))
    except (ValueError, TypeError, AttributeError):
        pass
    return t, d


def _recover_file(path: str, fallback: list[dict], custom: dict, info: BagInfo,
                  topics: dict, write: bool = True) -> FileReport:
    """Scan and check one file; a damaged one is rebuilt into ``rep.tmp`` (not yet in
    place). OSError from writing propagates (the caller cleans up)."""
    rep = FileReport(path)
    try:
        check_magic(path)
    except BagError as exc:
        rep.dropped = True
        rep.problems.append(str(exc))
        return rep
    scan = McapScan(path)
    # channel id -> (TopicInfo, definition, encoding): from the file, else the provisional list
    resolved: dict[int, tuple] = {}

    def resolve(cid: int):
        if cid in resolved:
            return resolved[cid]
        ch = scan.channels.get(cid)
        try:
            if ch is not None:
                d = _definition(scan, ch)
                t = TopicInfo.from_channel(ch.topic, d.name, ch.metadata)
                enc = ch.message_encoding
            elif 0 < cid <= len(fallback):
                t, d = _fallback_topic(fallback[cid - 1], custom)
                enc = 'cdr'
            else:
                return None
        except (msgdefs.UnknownMessageType, KeyError, TypeError):
            return None
        resolved[cid] = (t, d, enc)
        return resolved[cid]

    messages = []
    no_definition = 0
    for m in scan.messages(linear=True):
        if resolve(m.channel_id) is None:
            no_definition += 1
            continue
        messages.append(m)
    scan.check_indexes()
    rep.chunks_ok, rep.chunks_bad, rep.truncated = scan.chunks_ok, scan.chunks_bad, scan.truncated
    rep.problems.extend(scan.problems)
    rep.damage = list(scan.damage)
    for cid in set(scan.channels) | {c for d in rep.damage for c in (d.lost or {})}:
        ch = scan.channels.get(cid)
        if ch is not None:
            rep.channel_topics[cid] = ch.topic
        elif resolve(cid) is not None:
            rep.channel_topics[cid] = resolved[cid][0].name
    if no_definition:
        rep.why.append(f'{no_definition} messages on channels with no definition dropped')
    if scan.summary_problem:
        rep.why.append(f'{scan.summary_problem}: summary rebuilt from the data')
    elif not scan.complete:
        rep.why.append('no summary (the file was not closed): summary and index rebuilt')
    rep.why.extend(f'{t}: summary rebuilt' for t in scan.channel_mismatch)
    kept: dict[int, int] = {}
    for m in messages:
        kept[m.channel_id] = kept.get(m.channel_id, 0) + 1
    stats = scan.summary.statistics if scan.summary is not None else None
    lossy = [d for d in rep.damage if not d.repaired] or no_definition
    if stats is not None and sum(stats.channel_message_counts.values()) != \
            stats.message_count:
        rep.why.append('the summary\'s statistics do not add up: summary rebuilt')
        stats = None
    elif stats is not None and not lossy and stats.channel_message_counts != kept:
        rep.why.append(f'the summary\'s statistics count {stats.message_count} messages, the '
                       f'data holds {len(messages)}: summary rebuilt')
        stats = None
    if scan.summary is not None:
        indexed = {ci.chunk_start_offset for ci in scan.summary.chunk_indexes}
        found = {c.start for c in scan.chunks}
        if not lossy and indexed != found:
            rep.why.append('the summary\'s chunk index does not match the chunks in the data: '
                           'summary rebuilt')
    if stats is not None:
        rep.lost_exact = True
        for cid, n in stats.channel_message_counts.items():
            if n > kept.get(cid, 0):
                name = rep.channel_topics.get(cid, f'channel {cid}')
                rep.lost[name] = rep.lost.get(name, 0) + n - kept.get(cid, 0)
    else:
        for d in rep.damage:
            for cid, n in (d.lost or {}).items():
                name = rep.channel_topics.get(cid, f'channel {cid}')
                rep.lost[name] = rep.lost.get(name, 0) + n
    fi = FileInfo(os.path.basename(path))
    for m in messages:
        t = resolved[m.channel_id][0]
        known = topics.setdefault(t.name, TopicInfo(t.name, t.type, t.qos, t.type_hash, 0,
                                                    t.first_seen_ns, t.recording_start_ns))
        known.message_count += 1
        if fi.message_count == 0:
            fi.start_ns = fi.end_ns = m.log_time
        fi.start_ns, fi.end_ns = min(fi.start_ns, m.log_time), max(fi.end_ns, m.log_time)
        fi.message_count += 1
    rep.messages = fi.message_count
    rep.start_ns = fi.start_ns
    info.files.append(fi)
    rep.damaged = bool(rep.why or rep.damage or rep.lost)
    if not rep.damaged or not write:
        return rep
    rep.tmp = path + '.recovering'
    if os.path.exists(rep.tmp):
        os.unlink(rep.tmp)
    out = None
    try:
        out = McapFile(rep.tmp, scan.compression or 'none', fsync=True)
        for cid in sorted({m.channel_id for m in messages}):
            t, d, enc = resolved[cid]
            out.add_channel(t, d, enc)
        for rec in scan.metadata:
            if rec.name != 'rosbag2':
                out.add_metadata(rec.name, rec.metadata)
        for m in messages:
            out.write(resolved[m.channel_id][0].name, m.data, m.log_time, m.publish_time,
                      m.sequence)
        info.topics = list(topics.values())
        out.close(info.serialized())
    except BaseException:
        if out is not None:
            out.abandon()
        with contextlib.suppress(OSError):
            os.unlink(rep.tmp)
        raise
    rep.rewritten = True
    return rep


def _discard(reports: list[FileReport]) -> None:
    for rep in reports:
        if rep.tmp:
            with contextlib.suppress(OSError):
                os.unlink(rep.tmp)
            rep.tmp = ''


def _commit(reports: list[FileReport], backup: bool) -> None:
    for rep in reports:
        if rep.tmp:
            if backup:
                os.replace(rep.path, rep.path + '.orig')
            os.replace(rep.tmp, rep.path)
            rep.tmp = ''


def recover(path: str, backup: bool = True, check_only: bool = False) -> RecoverReport:
    """Repair the bag at ``path`` (directory, or a single .mcap file) in place; with
    ``check_only`` only report what is damaged, writing nothing."""
    if not os.path.exists(path):
        raise BagError(f'{path}: no such file or directory')
    report = RecoverReport(os.path.abspath(path))
    info = BagInfo()
    topics: dict[str, TopicInfo] = {}
    single = os.path.isfile(path)
    if single:
        files, fallback, custom = [path], [], {}
    else:
        fallback, custom = _provisional(path)
        files = sorted(glob.glob(os.path.join(glob.escape(path), '*.mcap')), key=file_index)
        if not files:
            raise BagError(f'{path}: not a bag directory (no .mcap file to recover)')
    info.custom_data = custom
    try:
        for f in files:
            report.files.append(_recover_file(f, fallback, custom, info, topics,
                                              write=not check_only))
        if all(r.dropped for r in report.files):
            raise BagError(report.files[0].problems[0] if single else
                           f'{path}: no .mcap file here is readable '
                           f'({report.files[0].problems[0]})')
        info.topics = list(topics.values())
        if single:
            report.metadata_path = '(single file: no metadata.yaml)'
        elif check_only:
            report.metadata_path = ''
        else:
            report.metadata_path = write_metadata_yaml(path, info)
    except OSError as exc:
        _discard(report.files)
        where = exc.filename or path
        raise BagError(f'{where}: cannot write the repaired bag: {exc.strerror or exc}; '
                       f'nothing was changed') from None
    except BaseException:
        _discard(report.files)
        raise
    _commit(report.files, backup)
    report.topics = {t.name: t.message_count for t in topics.values()}
    report.first_seen = first_seen_lines(topics.values())
    return report
