"""The QoS profiles of the suite's topics, and how deep a keep-last history is."""
from __future__ import annotations

import math

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

STALL_S = 10.0
"""Seconds of a real-time stream a keep-last publisher keeps (:func:`history_depth`).

A reliable keep-last writer drops the oldest sample when a new one comes, acknowledged or not,
so a reader that gets no CPU for longer than depth / rate, or lost a message in transport and
asks for it again only after Fast DDS's next heartbeat (every 3 s by default), loses messages
(measured: benchmarks/bench_loss.py --stall). 10 s covers both with room; the reader's own
keep-all queue (about 5000 samples) then holds what its executor has not taken yet."""
MAX_DEPTH = 10_000
"""History cap (memory: ~0.5 kB a sample): faster than 1 kHz, a stream keeps less than STALL_S."""


def history_depth(rate_hz: float) -> int:
    """Keep-last depth for a topic published at ``rate_hz`` (wall time): STALL_S seconds of
    it, at least 10, at most MAX_DEPTH."""
    return int(min(max(math.ceil(rate_hz * STALL_S), 10), MAX_DEPTH))


def qos_stream(depth: int = 100) -> QoSProfile:
    """Reliable, volatile, keep last ``depth``: joint_states, internals, /clock, commands."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)


def qos_lossless() -> QoSProfile:
    """Reliable, volatile, keep all: lockstep streams, where the publisher waits for every
    reader (history is not part of QoS matching: keep-last readers still connect)."""
    return QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)


def qos_latched(depth: int = 1) -> QoSProfile:
    """Reliable, transient local: late joiners get the last ``depth`` messages."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)
