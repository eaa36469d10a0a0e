"""Clocks and stamps: the steady clock of pacing timers, integer-nanosecond stamps."""
from __future__ import annotations

from builtin_interfaces.msg import Time
from rclpy.clock import Clock, ClockType


def steady_clock() -> Clock:
    """A steady clock for pacing timers: independent of /clock and of clock jumps."""
    return Clock(clock_type=ClockType.STEADY_TIME)


def stamp_ns(ns: int):
    """builtin_interfaces/Time from integer nanoseconds."""
    return Time(sec=int(ns // 1_000_000_000), nanosec=int(ns % 1_000_000_000))


def ns_of(stamp) -> int:
    """Integer nanoseconds of a builtin_interfaces/Time."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def dt_ns(dt: float) -> int:
    """The step in integer nanoseconds: sim time of step k is exactly k * dt_ns(dt)."""
    return int(round(dt * 1e9))
