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
_refused: set[int] = set()
"""Domains another session holds or a foreign graph uses, as found on first use."""
LOCK_PORT = 22119
"""Domain d is held by binding TCP 127.0.0.1:(LOCK_PORT + d) for the session, the scheme of
ROS 2's own domain_coordinator, so that parallel test sessions never share a domain."""


def pytest_configure(config):
    config.addinivalue_line('markers', 'ros: needs rclpy and spawns ROS 2 processes')
    config.addinivalue_line('markers', 'slow: takes more than ~20 s')
    config.addinivalue_line('markers', 'linter: style checks')


def tests_domains() -> range:
    """ARM_SELFORG_TEST_DOMAINS=first:count (default 50:40: inside the 0..101 that is safe on
    Linux, clear of the default 0 and of scripts/env.sh's 42): every worker's domains."""
    first, _, count = os.environ.get('ARM_SELFORG_TEST_DOMAINS', '50:40').partition(':')
    return range(int(first), int(first) + int(count or 1))


def _domain_range() -> range:
    """Under pytest-xdist, this worker's share of :func:`tests_domains` (a worker holds each
    domain it used to the end: in turn over the whole range, the first would hold them all
    and starve the second)."""
    domains = tests_domains()
    workers = int(os.environ.get('PYTEST_XDIST_WORKER_COUNT', '1'))
    worker = int(os.environ.get('PYTEST_XDIST_WORKER', 'gw0')[2:])
    share = len(domains) // workers
    if share < 1:
        pytest.fail(f'ARM_SELFORG_TEST_DOMAINS={domains.start}:{len(domains)} has fewer '
                    f'domains than the {workers} test workers')
    return domains[worker * share:(worker + 1) * share]


def _graphs_on(domains, seconds: float = 1.5) -> dict[int, list[str]]:
    """The ROS nodes a loopback participant on each of ``domains`` discovers within
    ``seconds``, watched all at once (domain -> node names; a domain with none is left out)."""
    import rclpy
    from rclpy.context import Context
    from rclpy.signals import SignalHandlerOptions
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    os.environ.pop('ROS_LOCALHOST_ONLY', None)
    checks = []
    found = {}
    try:
        for domain in domains:
            ctx = Context()
            rclpy.init(context=ctx, domain_id=domain,
                       signal_handler_options=SignalHandlerOptions.NO)
            checks.append((domain, ctx, rclpy.create_node('arm_selforg_domain_check',
                                                          context=ctx)))
        end = time.monotonic() + seconds
        while time.monotonic() < end and len(found) < len(checks):
            for domain, _, node in checks:
                others = [n for n, _ in node.get_node_names_and_namespaces()
                          if n != 'arm_selforg_domain_check']
                if others:
                    found[domain] = others
            time.sleep(0.1)
        return found
    finally:
        for _, ctx, node in checks:
            node.destroy_node()
            ctx.try_shutdown()


def _take(domains) -> None:
    """Hold for this session each of ``domains`` that no other session holds and on which no
    ROS graph of anyone else runs (a user's robot, RViz, another test run); checked together
    on first use, 1.5 s for all of them."""
    locks = {}
    for domain in domains:
        if domain in _held or domain in _refused:
            continue
        lock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        try:
            lock.bind(('127.0.0.1', LOCK_PORT + domain))
        except OSError:
            lock.close()
            _refused.add(domain)
            continue
        locks[domain] = lock
    busy = _graphs_on(list(locks)) if locks else {}
    for domain, lock in locks.items():
        if domain in busy:
            lock.close()
            _refused.add(domain)
        else:
            _held[domain] = lock


def free_domain() -> int:
    """The next domain of the range this session holds (taken on first use, in turn)."""
    domains = _domain_range()
    _take(domains)
    mine = [d for d in domains if d in _held]
    if not mine:
        pytest.fail(f'no free ROS_DOMAIN_ID in {domains.start}..{domains.stop - 1}: every one '
                    'is held by another test session or has a ROS graph on it (set '
                    'ARM_SELFORG_TEST_DOMAINS=first:count)')
    return mine[next(_next) % len(mine)]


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
