"""Shared test fixtures: a private ROS 2 environment per test (own domain, loopback only)."""
import itertools
import os

import pytest

_domains = itertools.count(0)


def pytest_configure(config):
    config.addinivalue_line('markers', 'ros: needs rclpy and spawns ROS 2 processes')
    config.addinivalue_line('markers', 'slow: takes more than ~20 s')
    config.addinivalue_line('markers', 'linter: style checks')


@pytest.fixture
def ros_env(tmp_path):
    """Environment for child ROS processes: LOCALHOST discovery, a fresh ROS_DOMAIN_ID
    (distinct per test in this session), ROS_HOME in tmp. Domains are taken from
    ARM_SELFORG_TEST_DOMAINS=first:count (default 50:40, inside the 0..101 range that is safe on
    Linux and clear of the default 0 and of scripts/env.sh's 42) so that parallel sessions can
    be kept apart."""
    first, _, count = os.environ.get('ARM_SELFORG_TEST_DOMAINS', '50:40').partition(':')
    domain = int(first) + next(_domains) % int(count or 1)
    env = dict(os.environ)
    env.update({
        'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST',
        'ROS_DOMAIN_ID': str(domain),
        'ROS_HOME': str(tmp_path / 'ros'),
        'ROS_LOG_DIR': str(tmp_path / 'ros' / 'log'),
        'PYTHONUNBUFFERED': '1',
    })
    env.pop('ROS_LOCALHOST_ONLY', None)
    os.makedirs(env['ROS_LOG_DIR'], exist_ok=True)
    return env
