"""Shared test fixtures: a private ROS 2 environment per test (own domain, loopback only)."""
import itertools
import os

import pytest

_domains = itertools.count(0)


def pytest_configure(config):
    config.addinivalue_line('markers', 'ros: needs rclpy and spawns ROS 2 processes')
    config.addinivalue_line('markers', 'slow: takes more than ~20 s')


@pytest.fixture
def ros_env(tmp_path):
    """Environment for child ROS processes: LOCALHOST discovery, a fresh ROS_DOMAIN_ID
    (distinct per test in this session; offset by the pytest-xdist worker), ROS_HOME in tmp."""
    worker = os.environ.get('PYTEST_XDIST_WORKER', 'gw0')
    offset = int(worker[2:] or 0) * 50 if worker.startswith('gw') else 0
    domain = 101 + offset + next(_domains) % 50   # 101..200 -- clear of defaults 0 and 42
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
