"""rosbag2 metadata: QoS profile lists and ``metadata.yaml`` (version 9), no ROS import.

A topic's offered QoS profiles are held as ONE value, the YAML string rosbag2 stores in the
MCAP channel's ``offered_qos_profiles``; ``metadata.yaml`` gets the same profiles parsed back from
that string (version 9 stores them as a YAML list), so the two can never disagree.
"""
from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass, field

import yaml

VERSION = 9
STORAGE_ID = 'mcap'
ROS_DISTRO = 'kilted'
INFINITE = {'sec': 9223372036, 'nsec': 854775807}   # RMW_DURATION_INFINITE
QOS_KEYS = ('history', 'depth', 'reliability', 'durability', 'deadline', 'lifespan',
            'liveliness', 'liveliness_lease_duration', 'avoid_ros_namespace_conventions')


def qos_profile(*, history: str = 'keep_last', depth: int = 10, reliability: str = 'reliable',
                durability: str = 'volatile', deadline_ns: int | None = None,
                lifespan_ns: int | None = None, liveliness: str = 'automatic',
                lease_ns: int | None = None, avoid_ros_namespace_conventions: bool = False
                ) -> dict:
    """One profile in rosbag2's version-9 spelling (policy names, durations as sec/nsec)."""
    def dur(ns):
        if ns is None or ns >= 2**63 - 1:
            return dict(INFINITE)
        return {'sec': int(ns // 1_000_000_000), 'nsec': int(ns % 1_000_000_000)}
    return {'history': history, 'depth': int(depth), 'reliability': reliability,
            'durability': durability, 'deadline': dur(deadline_ns), 'lifespan': dur(lifespan_ns),
            'liveliness': liveliness, 'liveliness_lease_duration': dur(lease_ns),
            'avoid_ros_namespace_conventions': bool(avoid_ros_namespace_conventions)}


def dump_qos(profiles: list[dict]) -> str:
    """The channel string of a profile list ('' for none), block YAML like rosbag2's."""
    if not profiles:
        return ''
    ordered = [{k: p[k] for k in QOS_KEYS if k in p} for p in profiles]
    return yaml.safe_dump(ordered, sort_keys=False, default_flow_style=False)


def load_qos(text: str) -> list[dict]:
    """Profiles from a channel string (accepts '' and the older integer-enum spelling)."""
    if not text:
        return []
    value = yaml.safe_load(text)
    if not isinstance(value, list):
        raise ValueError(f'offered_qos_profiles is not a list: {text[:60]!r}')
    return value


FIRST_SEEN_KEY = 'arm_selforg.first_seen_ns'
START_KEY = 'arm_selforg.recording_start_ns'
"""Channel metadata keys (besides rosbag2's two): when the recorder first saw the topic and
when the recording started (ns since the epoch). In the channel record, so they reach the disk
with the topic's first chunk and survive a crash; readers ignore keys they do not know."""


@dataclass
class TopicInfo:
    """What a bag says about one topic; ``qos`` is the channel's offered_qos_profiles string;
    ``first_seen_ns`` / ``recording_start_ns`` (0: not recorded) tell a late discovery."""

    name: str
    type: str
    qos: str = ''
    type_hash: str = ''
    message_count: int = 0
    first_seen_ns: int = 0
    recording_start_ns: int = 0

    def channel_metadata(self) -> dict:
        """The MCAP channel record's metadata (rosbag2's keys, then ours when known)."""
        out = {'offered_qos_profiles': self.qos, 'topic_type_hash': self.type_hash}
        if self.first_seen_ns:
            out[FIRST_SEEN_KEY] = str(int(self.first_seen_ns))
            out[START_KEY] = str(int(self.recording_start_ns))
        return out

    @classmethod
    def from_channel(cls, topic: str, msg_type: str, metadata: dict) -> 'TopicInfo':
        def ns(key):
            try:
                return max(0, int(metadata.get(key, 0)))
            except (TypeError, ValueError):
                return 0
        return cls(topic, msg_type, metadata.get('offered_qos_profiles', ''),
                   metadata.get('topic_type_hash', ''), 0, ns(FIRST_SEEN_KEY), ns(START_KEY))

    @property
    def seen_after_s(self) -> float | None:
        """Seconds from the start of the recording to the topic's discovery (None: unknown)."""
        if not self.first_seen_ns or not self.recording_start_ns:
            return None
        return (self.first_seen_ns - self.recording_start_ns) * 1e-9

    def entry(self) -> dict:
        return {'topic_metadata': {'name': self.name, 'type': self.type,
                                   'serialization_format': 'cdr',
                                   'offered_qos_profiles': load_qos(self.qos),
                                   'type_description_hash': self.type_hash},
                'message_count': int(self.message_count)}


@dataclass
class FileInfo:
    path: str                       # relative to the bag directory
    start_ns: int = 0
    end_ns: int = 0
    message_count: int = 0

    def entry(self) -> dict:
        return {'path': self.path,
                'starting_time': {'nanoseconds_since_epoch': int(self.start_ns)},
                'duration': {'nanoseconds': int(max(0, self.end_ns - self.start_ns))},
                'message_count': int(self.message_count)}


@dataclass
class BagInfo:
    files: list[FileInfo] = field(default_factory=list)
    topics: list[TopicInfo] = field(default_factory=list)
    custom_data: dict = field(default_factory=dict)

    def body(self) -> dict:
        """The ``rosbag2_bagfile_information`` mapping (also the MCAP ``rosbag2`` record)."""
        counted = [f for f in self.files if f.message_count]
        start = min((f.start_ns for f in counted), default=0)
        end = max((f.end_ns for f in counted), default=0)
        return {
            'version': VERSION,
            'storage_identifier': STORAGE_ID,
            'duration': {'nanoseconds': int(max(0, end - start))},
            'starting_time': {'nanoseconds_since_epoch': int(start)},
            'message_count': int(sum(f.message_count for f in self.files)),
            'topics_with_message_count': [t.entry() for t in self.topics],
            'compression_format': '',
            'compression_mode': '',
            'relative_file_paths': [f.path for f in self.files],
            'files': [f.entry() for f in self.files],
            'custom_data': {str(k): str(v) for k, v in self.custom_data.items()},
            'ros_distro': ROS_DISTRO,
        }

    def serialized(self) -> str:
        return yaml.safe_dump(self.body(), sort_keys=False)


def first_seen_lines(topics) -> list[str]:
    """'first seen after the recording started: /a 0.01 s, /b 2.90 s' for the topics (of
    :class:`TopicInfo`) that say so; [] if none does."""
    seen = sorted((t.seen_after_s, t.name) for t in topics if t.seen_after_s is not None)
    if not seen:
        return []
    return ['first seen after the recording started: ' +
            ', '.join(f'{name} {s:.2f} s' for s, name in seen)]


def write_metadata_yaml(directory: str, info: BagInfo) -> str:
    """Write ``directory/metadata.yaml`` atomically (temp file + rename); returns its path."""
    path = os.path.join(directory, 'metadata.yaml')
    text = yaml.safe_dump({'rosbag2_bagfile_information': info.body()}, sort_keys=False)
    fd, tmp = tempfile.mkstemp(prefix='.metadata.', suffix='.yaml', dir=directory)
    try:
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        with os.fdopen(fd, 'w', encoding='utf-8') as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def read_metadata_yaml(path: str) -> dict:
    """The ``rosbag2_bagfile_information`` mapping of a metadata.yaml; ValueError if invalid."""
    with open(path, encoding='utf-8') as fh:
        try:
            doc = yaml.safe_load(fh)
        except yaml.YAMLError as exc:
            raise ValueError(f'not valid YAML: {str(exc).splitlines()[0]}') from None
    if not isinstance(doc, dict) or not isinstance(doc.get('rosbag2_bagfile_information'), dict):
        raise ValueError('no rosbag2_bagfile_information mapping')
    body = doc['rosbag2_bagfile_information']
    for key in ('version', 'storage_identifier', 'relative_file_paths',
                'topics_with_message_count'):
        if key not in body:
            raise ValueError(f'key {key!r} missing')
    return body
