"""The tests' ROS domains (conftest.py): a domain with someone else's graph on it is never
taken, a free one is held for the session."""
import socket

import pytest

import conftest


def unlocked_outside_the_range(count: int) -> list[int]:
    """``count`` domains outside every test session's range (ARM_SELFORG_TEST_DOMAINS) whose
    lock no session holds now (another session may run this test at the same time)."""
    ours = conftest.tests_domains()
    out = []
    for domain in range(101, 0, -1):
        if domain in ours or domain in conftest._held or domain in conftest._refused:
            continue
        with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
            try:
                s.bind(('127.0.0.1', conftest.LOCK_PORT + domain))
            except OSError:
                continue
        out.append(domain)
        if len(out) == count:
            return out
    pytest.fail(f'fewer than {count} ROS domains outside the tests\' range '
                f'({ours.start}..{ours.stop - 1}) are free of other sessions\' locks')


@pytest.mark.ros
def test_a_domain_with_a_foreign_graph_is_refused_and_a_free_one_held():
    import rclpy
    from rclpy.context import Context
    from rclpy.signals import SignalHandlerOptions
    busy, free = unlocked_outside_the_range(2)
    ctx = Context()
    rclpy.init(context=ctx, domain_id=busy, signal_handler_options=SignalHandlerOptions.NO)
    robot = rclpy.create_node('someones_robot', context=ctx)
    try:
        conftest._take([busy, free])
    finally:
        robot.destroy_node()
        ctx.try_shutdown()
    try:
        assert busy in conftest._refused and busy not in conftest._held
        assert free in conftest._held and free not in conftest._refused
    finally:
        conftest._refused.discard(busy)
        lock = conftest._held.pop(free, None)
        if lock is not None:
            lock.close()
