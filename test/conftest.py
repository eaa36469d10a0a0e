"""Shared test fixtures: a private ROS 2 environment per test (own domain, loopback only)."""
import itertools
import os
import signal
import socket
import time

import pytest

# A session started with SIGINT ignored (a background job of a shell without job control, e.g.
# `(bash scripts/test.sh &)`) hands that to every node it starts, which then rightly ignores
# Ctrl-C, and the tests of Ctrl-C fail (4 of them, seen 2026-12-21). A terminal's Ctrl-C is
# what they test: the session takes Python's default handler, and so its children (exec resets
# a handled signal to its default) start as from a terminal.
if signal.getsignal(signal.SIGINT) == signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)

_next = itertools.count(0)
_held: dict[int, socket.socket] = {}
LOCK_PORT = 22119
"""Domain d is held by binding TCP 127.0.0.1:(LOCK_PORT + d) for the session, the scheme of
ROS 2's own domain_coordinator, so that parallel test sessions never share a domain."""


def pytest_configure(config):
    config.addinivalue_line('markers', 'ros: needs rclpy and spawns ROS 2 processes')
    config.addinivalue_line('markers', 'slow: takes more than ~20 s')
    config.addinivalue_line('markers', 'linter: style checks')


def _domain_range() -> range:
    """ARM_SELFORG_TEST_DOMAINS=first:count (default 50:40: inside the 0..101 that is safe on
    Linux, clear of the default 0 and of scripts/env.sh's 42); under pytest-xdist, this
    worker's share of it (a worker holds each domain it used to the end: in turn over the
    whole range, the first would hold them all and starve the second)."""
    first, _, count = os.environ.get('ARM_SELFORG_TEST_DOMAINS', '50:40').partition(':')
    domains = range(int(first), int(first) + int(count or 1))
    workers = int(os.environ.get('PYTEST_XDIST_WORKER_COUNT', '1'))
    worker = int(os.environ.get('PYTEST_XDIST_WORKER', 'gw0')[2:])
    share = len(domains) // workers
    if share < 1:
        pytest.fail(f'ARM_SELFORG_TEST_DOMAINS={first}:{count} has fewer domains than the '
                    f'{workers} test workers')
    return domains[worker * share:(worker + 1) * share]


def _graph_on(domain: int, seconds: float = 1.5) -> list[str]:
    """The ROS nodes a loopback participant on ``domain`` discovers within ``seconds``."""
    import rclpy
    from rclpy.context import Context
    from rclpy.signals import SignalHandlerOptions
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    os.environ.pop('ROS_LOCALHOST_ONLY', None)
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain, signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node('arm_selforg_domain_check', context=ctx)
    try:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            others = [n for n, _ in node.get_node_names_and_namespaces()
                      if n != 'arm_selforg_domain_check']
            if others:
                return others
            time.sleep(0.1)
        return []
    finally:
        node.destroy_node()
        ctx.try_shutdown()


def _take(domain: int) -> bool:
    """Hold ``domain`` for this session if no other session holds it and no ROS graph of
    anyone else runs on it (a user's robot, RViz, another test run)."""
    if domain in _held:
        return True
    lock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    try:
        lock.bind(('127.0.0.1', LOCK_PORT + domain))
    except OSError:
        lock.close()
        return False
    if _graph_on(domain):
        lock.close()
        return False
    _held[domain] = lock
    return True


def free_domain() -> int:
    """The next domain of the range this session holds (taken on first use, in turn)."""
    domains = _domain_range()
    for _ in range(2 * len(domains)):
        d = domains[next(_next) % len(domains)]
        if _take(d):
            return d
    pytest.fail(f'no free ROS_DOMAIN_ID in {domains.start}..{domains.stop - 1}: every one is '
                'held by another test session or has a ROS graph on it (set '
                'ARM_SELFORG_TEST_DOMAINS=first:count)')


@pytest.fixture
def ros_env(tmp_path):
    """Environment for child ROS processes: LOCALHOST discovery, a ROS_DOMAIN_ID that no one
    else uses (:func:`free_domain`; distinct per test, in turn), ROS_HOME in tmp."""
    env = dict(os.environ)
    env.update({
        'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST',
        'ROS_DOMAIN_ID': str(free_domain()),
        'ROS_HOME': str(tmp_path / 'ros'),
        'ROS_LOG_DIR': str(tmp_path / 'ros' / 'log'),
        'PYTHONUNBUFFERED': '1',
    })
    env.pop('ROS_LOCALHOST_ONLY', None)
    os.makedirs(env['ROS_LOG_DIR'], exist_ok=True)
    return env
