"""The tests' ROS domains (conftest.py): a domain with someone else's graph on it is never
taken, a free one is held for the session."""
import pytest

import conftest


@pytest.mark.ros
def test_a_domain_with_a_foreign_graph_is_refused_and_a_free_one_held():
    import rclpy
    from rclpy.context import Context
    from rclpy.signals import SignalHandlerOptions
    busy, free = 99, 100                      # outside the tests' range (50:40 by default)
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
