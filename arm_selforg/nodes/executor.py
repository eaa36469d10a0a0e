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


def realtime_scheduling(node, priority: int) -> None:
    """SCHED_FIFO at ``priority`` for every thread of the process (the executor's threads,
    created later, inherit it); a warning when not permitted (needs CAP_SYS_NICE)."""
    try:
        for tid in os.listdir('/proc/self/task'):
            os.sched_setscheduler(int(tid), os.SCHED_FIFO, os.sched_param(priority))
        node.get_logger().info(f'SCHED_FIFO priority {priority}')
    except (OSError, AttributeError) as exc:
        node.get_logger().warning(f'sched_priority {priority} not applied: {exc}')
