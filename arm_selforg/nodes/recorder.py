"""``recorder`` node: records topics from raw subscriptions into a rosbag2-compatible bag.

Exact CDR bytes (``raw=True``); log_time = the middleware's receive time, publish_time = the
publisher's source timestamp. Counts per topic: received (callbacks), written (in the bag),
lost upstream (gaps in each publisher's sequence numbers), published before the
subscription matched (a publisher's first sequence number - 1); printed at the end and stored in
the bag's ``custom_data['arm_selforg.recorder']``. SIGINT/SIGTERM finalise the bag. When a
topic is first seen is stored with its channel (bag.metadata.FIRST_SEEN_KEY), so a late
discovery shows after SIGKILL too. A write error (disk full): the recorder stops, prints the
summary and the error, and exits 1; the bag is left as a crash leaves it (``recover`` fixes it).

Parameters: output, topics, all, include, exclude, compression, chunk_size, chunk_interval,
max_bag_size, max_bag_duration, duration, qos_depth (0, the default: keep all, so a lockstep
run waits for the recorder instead of losing rows; N: keep the last N), discovery_period,
params_file, progress_file (the messages received per topic, JSON, every 0.5 s).
"""
from __future__ import annotations

import json
import os
import re
import sys
import time


from .entry import run
from .suite_node import QuietNode
from .bag_ros import message_class, profile_from_rclpy, request_for_offers
from ..bag import BagWriter, UnknownMessageType
from ..bag.metadata import first_seen_lines
from ..bag.writer import BagWriteError
from ..graph import topics as T

SUITE_TOPICS = [T.TOPIC_TARGETS, T.TOPIC_TARGET_MARKERS, T.TOPIC_JOINT_STATES, T.TOPIC_HAND,
                T.TOPIC_INTERNALS, T.TOPIC_COMMANDS, T.TOPIC_CLOCK, T.TOPIC_P_CLOSE,
                T.TOPIC_P_NEW, T.TOPIC_PHASE, T.TOPIC_TARGET, T.TOPIC_EPISODES, T.TOPIC_RUNAWAY]
"""What the recorder records by default: every topic the suite publishes."""
INTERNAL_TOPICS = ('/rosout', '/parameter_events')


def default_output() -> str:
    return time.strftime('rosbag2_%Y_%m_%d-%H_%M_%S')


class Selection:
    """Which topics to record: explicit names, include regex, everything, minus exclude."""

    def __init__(self, names=(), include: str = '', exclude: str = '', everything=False,
                 namespace: str = '/'):
        self.names = {T.absolute(n, namespace) for n in names if n}   # relative: in namespace
        try:
            self.include = re.compile(include) if include else None
            self.exclude = re.compile(exclude) if exclude else None
        except re.error as exc:
            raise ValueError(f'bad topic regex: {exc}') from None
        self.everything = everything

    def __call__(self, name: str) -> bool:
        if self.exclude is not None and self.exclude.fullmatch(name):
            return False
        if name in self.names:
            return True
        if self.include is not None and self.include.fullmatch(name):
            return True
        return self.everything and name not in INTERNAL_TOPICS


class Recorder(QuietNode):
    def __init__(self, **overrides):
        from rclpy.parameter import Parameter
        super().__init__('recorder', parameter_overrides=[
            Parameter(k, value=v) for k, v in overrides.items()])
        p = {
            'output': self.declare_parameter('output', '').value or default_output(),
            'topics': list(self.declare_parameter('topics', SUITE_TOPICS).value or []),
            'all': self.declare_parameter('all', False).value,
            'include': self.declare_parameter('include', '').value,
            'exclude': self.declare_parameter('exclude', '').value,
            'compression': self.declare_parameter('compression', 'none').value,
            'chunk_size': self.declare_parameter('chunk_size', 768 * 1024).value,
            'chunk_interval': self.declare_parameter('chunk_interval', 1.0).value,
            'max_bag_size': self.declare_parameter('max_bag_size', 0).value,
            'max_bag_duration': self.declare_parameter('max_bag_duration', 0.0).value,
            'duration': self.declare_parameter('duration', 0.0).value,
            'qos_depth': self.declare_parameter('qos_depth', 0).value,
            'discovery_period': self.declare_parameter('discovery_period', 0.1).value,
            'params_file': self.declare_parameter('params_file', '').value,
            'progress_file': self.declare_parameter('progress_file', '').value,
        }
        self.cfg = p
        self.select = Selection(p['topics'], p['include'], p['exclude'], p['all'],
                                self.get_namespace())
        custom = {}
        if p['params_file']:
            with open(p['params_file'], encoding='utf-8') as fh:
                custom['arm_selforg.params'] = fh.read()
        self.bag = BagWriter(p['output'], compression=p['compression'],
                             chunk_size=int(p['chunk_size']),
                             chunk_interval=float(p['chunk_interval']),
                             max_file_size=int(p['max_bag_size']),
                             max_duration=float(p['max_bag_duration']), custom_data=custom)
        self.stats: dict[str, dict] = {}
        self._subs = {}
        self._last_seq: dict = {}
        self._skipped: set = set()
        self._done = False
        self.failed = ''              # the write error that stopped the recording
        self.failed_while = ''        # ... and what was being written
        self._t_end = time.monotonic() + p['duration'] if p['duration'] > 0 else None
        self.get_logger().info(f'recording into {self.bag.path}')
        self._discover()
        from rclpy.clock import Clock, ClockType
        # steady: discovery must not wait for a /clock that starts only once we subscribed
        self.create_timer(float(p['discovery_period']), self._tick,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))

    # -- discovery ----------------------------------------------------------------
    def _discover(self) -> None:
        for name, types in self.get_topic_names_and_types():
            if name in self._subs or name in self._skipped or not self.select(name):
                continue
            offers = [i.qos_profile for i in self.get_publishers_info_by_topic(name)]
            if not offers or not types:
                continue       # no publisher yet: its QoS is unknown, try again later
            msg_type = types[0]
            try:
                cls = message_class(msg_type)
                self.bag.add_topic(name, msg_type, [profile_from_rclpy(q) for q in offers],
                                   first_seen_ns=time.time_ns())
            except (LookupError, UnknownMessageType) as exc:
                self._skipped.add(name)
                self.get_logger().error(f'not recording {name}: {exc}')
                continue
            except BagWriteError as exc:
                self._fail(exc, f'adding {name}')
                return
            self.stats[name] = {'received': 0, 'written': 0, 'lost_upstream': 0,
                                'before_subscribed': 0, 'write_errors': 0}
            qos = request_for_offers(offers, int(self.cfg['qos_depth']))
            self._subs[name] = self.create_subscription(
                cls, name, self._callback_for(name), qos, raw=True)
            self.get_logger().info(f'recording {name} [{msg_type}]')

    def _tick(self) -> None:
        if self._done:
            return
        self._discover()
        self._write_progress()
        try:
            self.bag.flush_if_due()
        except BagWriteError as exc:
            self._fail(exc, 'writing the chunk due by chunk_interval')
            return
        if self._t_end is not None and time.monotonic() >= self._t_end:
            self._done = True
            self.get_logger().info('duration reached: stopping')
            self.context.try_shutdown()

    def _write_progress(self, every_s: float = 0.5) -> None:
        """With ``progress_file``: the messages received per topic, as JSON, every ``every_s``
        (``arm_selforg up`` waits on it for the last rows before it stops the recorder)."""
        path = self.cfg['progress_file']
        now = time.monotonic()
        if not path or now - getattr(self, '_progress_at', -1e9) < every_s:
            return
        self._progress_at = now
        tmp = path + '.tmp'
        with open(tmp, 'w', encoding='utf-8') as fh:
            json.dump({k: s['received'] for k, s in self.stats.items()}, fh)
        os.replace(tmp, path)

    def _callback_for(self, name: str):
        stats = self.stats[name]
        write = self.bag.write
        last = self._last_seq

        def callback(data, info):
            stats['received'] += 1
            if self._done:
                return
            log_time = info.get('received_timestamp') or time.time_ns()
            seq = info.get('publication_sequence_number') or 0
            gid = info.get('publisher_gid')
            if seq and gid is not None:
                key = (name, bytes(gid.get('data', b'')))
                prev = last.get(key)
                if prev is None:
                    stats['before_subscribed'] += seq - 1
                elif seq > prev + 1:
                    stats['lost_upstream'] += seq - prev - 1
                last[key] = seq
            try:
                write(name, data, log_time, info.get('source_timestamp') or log_time, seq)
                stats['written'] += 1
            except BagWriteError as exc:   # disk full: stop, counted and reported
                stats['write_errors'] += 1
                self._fail(exc, f'writing a message of {name}')
            except Exception as exc:   # counted and reported, never silent
                stats['write_errors'] += 1
                if stats['write_errors'] == 1:
                    self.get_logger().error(f'{name}: write failed: {exc}')
        return callback

    def _fail(self, exc: Exception, while_: str) -> None:
        """A write error while ``while_``: stop recording (the summary, printed at shutdown,
        says which write failed)."""
        if not self.failed:
            self.failed = str(exc)
            self.failed_while = while_
            self._done = True
            self.context.try_shutdown()

    # -- end --------------------------------------------------------------------
    def summary_lines(self) -> list[str]:
        out = [f'bag {self.bag.path}: {self.bag.message_count} messages']
        for name in sorted(self.stats):
            s = self.stats[name]
            out.append(f'  {name}: received {s["received"]}, written {s["written"]}, '
                       f'lost upstream {s["lost_upstream"]}, write errors '
                       f'{s["write_errors"]} (published before the recorder subscribed: '
                       f'{s["before_subscribed"]})')
        missing = sorted(n for n in self.select.names if n not in self.stats)
        if missing:
            out.append('  never published (not recorded): ' + ', '.join(missing))
        out.extend('  ' + line for line in first_seen_lines(self.bag.topics.values()))
        if self.failed:
            out.append(f'  stopped by a write error while {self.failed_while}: {self.failed}')
            out.append('  (written = handed to the bag; the chunk open when the write failed '
                       f'is not on disk: arm_selforg recover {self.bag.path} counts what is)')
        return out

    def on_shutdown(self) -> None:
        self._done = True
        for sub in list(self._subs.values()):
            self.destroy_subscription(sub)
        self.bag.info.custom_data['arm_selforg.recorder'] = json.dumps(self.stats)
        try:
            self.bag.close()
        except BagWriteError as exc:       # the disk filled up while finishing
            if not self.failed:
                self.failed, self.failed_while = str(exc), 'closing the bag'
        print('\n'.join(self.summary_lines()), flush=True)
        if self.failed:
            print(f'recorder: error: {self.failed}', file=sys.stderr, flush=True)


def main(args: list[str] | None = None, **overrides) -> int:
    """Console script ``recorder`` (ROS parameters) and ``arm_selforg record`` (overrides).

    Spins a SingleThreadedExecutor: the EventsExecutor of the rclpy wheels here delivers
    nothing to subscriptions created after add_node, which is how topics are discovered."""
    made = []

    def factory():
        made.append(Recorder(**overrides))
        return made[-1]
    status = run('recorder', factory, args, executor_kind='single',
                 user_errors=(BagWriteError, ValueError, OSError))
    return status or (1 if made and made[-1].failed else 0)


if __name__ == '__main__':
    sys.exit(main())
