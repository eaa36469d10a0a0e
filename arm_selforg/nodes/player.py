"""``player`` node: replays a bag with its original timing (exact recorded bytes).

Publishes every selected topic with the QoS recorded in the bag (see
:func:`arm_selforg.nodes.bag_ros.offer_from_bag`), paced by the messages' log (receive) times
divided by ``rate``; ``start_offset`` s into the bag; ``loop`` repeats. ``/clock``: a bag
that recorded one (the suite's controller publishes sim time) replays its own, so that the
messages' stamps and the clock agree for a subscriber on sim time; a bag without one gets a
``/clock`` of the messages' log (receive) times at ``clock_rate`` Hz, and so does any bag
with ``log_clock`` (the recorded ``/clock`` is then not replayed). ``clock`` false: no
``/clock`` of ours (a recorded one is replayed as any topic).
``wait_for_subscribers`` N: start only once every publisher has N subscriptions (bounded by
``wait_timeout``), so that nothing is published into the void.
"""
from __future__ import annotations

import re
import sys
import time


from .entry import answer_help, warn_unused_arguments
from .suite_node import QuietNode
from .bag_ros import message_class, offer_from_bag
from ..bag import BagReader

CLOCK = '/clock'


class PlayError(Exception):
    """A bag that cannot be played here (unknown type, nothing selected)."""


def select_topics(names, include=(), exclude: str = '', regex: str = '') -> list[str]:
    """Topics to play: ``include`` names (all when empty and no ``regex``), minus ``exclude``
    regex (full match)."""
    want = {n if n.startswith('/') else '/' + n for n in include}
    try:
        rx = re.compile(regex) if regex else None
        ex = re.compile(exclude) if exclude else None
    except re.error as exc:
        raise PlayError(f'bad topic regex: {exc}') from None
    out = []
    for n in names:
        if ex is not None and ex.fullmatch(n):
            continue
        if (not want and rx is None) or n in want or (rx is not None and rx.fullmatch(n)):
            out.append(n)
    return out


class Player(QuietNode):
    def __init__(self, **overrides):
        from rclpy.parameter import Parameter
        super().__init__('player', parameter_overrides=[
            Parameter(k, value=v) for k, v in overrides.items()])
        g = {k: self.declare_parameter(k, v).value for k, v in {
            'bag': '', 'rate': 1.0, 'loop': False, 'start_offset': 0.0,
            'topics': [''], 'regex': '', 'exclude': '', 'clock': True, 'log_clock': False,
            'clock_rate': 100.0, 'wait_for_subscribers': 0, 'wait_timeout': 10.0,
            'delay': 0.0}.items()}
        self.cfg = g
        if not g['bag']:
            raise PlayError('parameter bag: the bag to play is not given')
        if not g['rate'] > 0:
            raise PlayError(f'rate {g["rate"]}: must be > 0')
        if g['start_offset'] < 0:
            raise PlayError(f'start_offset {g["start_offset"]}: must be >= 0')
        self.reader = BagReader(g['bag'])
        topics = self.reader.topics()
        selected = select_topics(sorted(topics), [t for t in g['topics'] if t],
                                 g['exclude'], g['regex'])
        chosen = [t for t in selected if t != CLOCK]
        if not chosen:
            raise PlayError(f'{self.reader.path}: no topic selected (bag has: '
                            f'{", ".join(sorted(topics)) or "none"})')
        # the bag's own /clock, when it has one, else one of the log times (log_clock: always)
        self.own_clock = g['clock'] and CLOCK in topics and not g['log_clock']
        synthetic = g['clock'] and not self.own_clock
        if self.own_clock or (not g['clock'] and CLOCK in selected):
            chosen.append(CLOCK)
        self.pubs = {}
        for name in chosen:
            info = topics[name]
            try:
                cls = message_class(info.type)
            except LookupError as exc:
                raise PlayError(f'{self.reader.path}: topic {name}: {exc}; leave it out '
                                f'with --exclude') from None
            self.pubs[name] = self.create_publisher(cls, name, offer_from_bag(info.qos))
        self.clock_pub = None
        if self.own_clock:
            self.get_logger().info(f'{CLOCK}: the recorded one (the stamps\' clock); '
                                   'log_clock:=true for the log times instead')
        if synthetic:
            from rclpy.qos import QoSProfile
            from rosgraph_msgs.msg import Clock
            self._clock_cls = Clock
            self.clock_pub = self.create_publisher(Clock, CLOCK, QoSProfile(depth=10))
        self.played = 0

    def wait_for_subscribers(self) -> bool:
        n = int(self.cfg['wait_for_subscribers'])
        if n <= 0:
            return True
        deadline = time.monotonic() + float(self.cfg['wait_timeout'])
        import rclpy
        while rclpy.ok(context=self.context) and time.monotonic() < deadline:
            if all(p.get_subscription_count() >= n for p in self.pubs.values()):
                return True
            time.sleep(0.02)
        return False

    def _publish_clock(self, bag_ns: int) -> None:
        from builtin_interfaces.msg import Time
        self.clock_pub.publish(self._clock_cls(
            clock=Time(sec=bag_ns // 1_000_000_000, nanosec=bag_ns % 1_000_000_000)))

    def play_once(self) -> bool:
        """One pass; False when interrupted."""
        import rclpy
        start = self.reader.start_time()
        if start is None:
            return True
        first = start + int(self.cfg['start_offset'] * 1e9)
        rate = float(self.cfg['rate'])
        clock_period = 1.0 / self.cfg['clock_rate'] if self.clock_pub else None
        t0 = time.monotonic()
        next_clock = t0

        def bag_now():
            return first + int((time.monotonic() - t0) * rate * 1e9)

        for m in self.reader.messages(topics=set(self.pubs), start=first):
            due = t0 + (m.log_time - first) / rate * 1e-9
            while True:
                if not rclpy.ok(context=self.context):
                    return False
                now = time.monotonic()
                if clock_period is not None and now >= next_clock:
                    self._publish_clock(min(bag_now(), m.log_time))
                    next_clock = now + clock_period
                if now >= due:
                    break
                wake = due if clock_period is None else min(due, next_clock)
                time.sleep(min(max(0.0, wake - now), 0.05))
            self.pubs[m.topic].publish(m.data)
            self.played += 1
        for line in self.reader.problems:
            self.get_logger().warning(line)
        return True

    def play(self) -> int:
        if not self.wait_for_subscribers():
            self.get_logger().warning('not every topic has the requested subscribers: '
                                      'playing anyway')
        if self.cfg['delay'] > 0:     # after the wait: lets the subscribers match us too
            time.sleep(self.cfg['delay'])
        t0 = time.monotonic()
        while True:
            before = self.played
            if not self.play_once() or not self.cfg['loop']:
                break
            if self.played == before:   # nothing at or after start_offset: no busy loop
                self.get_logger().warning('--loop: nothing to play; stopping')
                break
        time.sleep(0.2)          # let reliable publishers hand out the tail
        print(f'played {self.played} messages from {self.reader.path} in '
              f'{time.monotonic() - t0:.2f} s', flush=True)
        return 0


def main(args: list[str] | None = None, **overrides) -> int:
    """Console script ``player`` (ROS parameters) and ``arm_selforg play`` (overrides)."""
    import rclpy
    from rclpy.exceptions import ParameterException

    from ..bag import BagError
    argv = sys.argv if args is None else args
    if not overrides and answer_help('player', __doc__, argv):
        return 0
    warn_unused_arguments('player', argv)
    rclpy.init(args=argv)
    node = None
    status = 0
    try:
        node = Player(**overrides)
        status = node.play()
    except KeyboardInterrupt:
        status = 130
    except (BagError, PlayError, ParameterException) as exc:
        print(f'player: error: {exc}', file=sys.stderr, flush=True)
        status = 2
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return status


if __name__ == '__main__':
    sys.exit(main())
