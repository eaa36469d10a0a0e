"""How a node process spins: the executor, and real-time scheduling of its threads."""
from __future__ import annotations

import os


def ros_executor(kind: str | None = None):
    """EventsExecutor (about 3x the message rate of the SingleThreadedExecutor here) unless
    ``kind`` or ARM_SELFORG_EXECUTOR is 'single'. Each is imported only when chosen (rclpy's
    experimental module is not on every distribution)."""
    if (kind or os.environ.get('ARM_SELFORG_EXECUTOR', 'events')) == 'single':
        from rclpy.executors import SingleThreadedExecutor
        return SingleThreadedExecutor()
    from rclpy.experimental import EventsExecutor
    return EventsExecutor()


def spin_for(executor, timeout_sec: float) -> None:
    """Run callbacks for up to ``timeout_sec`` s. The EventsExecutor runs every event in that
    time in one call (``spin_until_future_complete`` on a future that never completes), not
    one call from Python per callback as ``spin_once`` does (measured: a 100 Hz timer costs a
    third less CPU); the other executors ``spin_once``."""
    from rclpy.executors import Executor
    if isinstance(executor, Executor):
        executor.spin_once(timeout_sec=timeout_sec)
    else:                       # the EventsExecutor (not an rclpy.executors.Executor)
        global _NEVER
        if _NEVER is None:
            from rclpy.task import Future
            _NEVER = Future()
        executor.spin_until_future_complete(_NEVER, timeout_sec=timeout_sec)


_NEVER = None
"""The future :func:`spin_for` waits on: never completed."""


def realtime_scheduling(node, priority: int) -> None:
    """SCHED_FIFO at ``priority`` for every thread of the process (the executor's threads,
    created later, inherit it); a warning when not permitted (needs CAP_SYS_NICE)."""
    try:
        for tid in os.listdir('/proc/self/task'):
            os.sched_setscheduler(int(tid), os.SCHED_FIFO, os.sched_param(priority))
        node.get_logger().info(f'SCHED_FIFO priority {priority}')
    except (OSError, AttributeError) as exc:
        node.get_logger().warning(f'sched_priority {priority} not applied: {exc}')
