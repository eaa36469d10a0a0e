"""Time for the nodes without ROS: real-time pacing and the lockstep queue of targets.

Real time: each node paces itself on the steady clock (sim time must not pace the node that
produces it): the steps due are those with step * dt <= wall time * real_time_factor since an
anchor. After a stall (more steps due than ``max_burst`` timer periods hold) a node takes one
step and re-anchors, counting the steps it skipped, instead of bursting through stale inputs.
Lockstep: the controller takes step k as soon as the targets stamped k * dt are in (and, for
an external arm in lockstep, the joint_states stamped k * dt: :class:`LockstepArm`).
"""
from __future__ import annotations

import math

import numpy as np

from .sequence import HELD, SequenceGuard


class RealtimePacer:
    """Steps due at a steady-clock time, from an anchor (ns, step).

    ``period``: the timer period (s); a tick may take the steps of ``max_burst`` periods
    (at least ``max_burst`` steps), more only after a stall, which is skipped and counted."""

    def __init__(self, dt: float, real_time_factor: float, period: float, max_burst: int = 10):
        self.dt, self.rtf = dt, real_time_factor
        self.max_burst = max(max_burst, math.ceil(max_burst * period * real_time_factor / dt))
        self.anchor = None
        self.skipped = 0

    def reanchor(self, now_ns: int, step: int) -> None:
        self.anchor = (now_ns, step)

    def due(self, now_ns: int, step: int) -> int:
        """How many steps to take now (0 .. max_burst); skipped steps are counted."""
        if self.anchor is None:
            self.reanchor(now_ns, step)
        t0, k0 = self.anchor
        target = k0 + int((now_ns - t0) * 1e-9 * self.rtf / self.dt)
        behind = target - step
        if behind > self.max_burst:
            self.skipped += behind - 1
            self.reanchor(now_ns, step + 1)
            return 1
        return max(behind, 0)

    def may_step(self, now_ns: int, step: int) -> bool:
        """Paced by measurements (an external arm: one step per joint_states message at
        most): whether the arm at ``step`` may take the next step at ``now_ns``, i.e. it is
        less than one step ahead of real time. A lag of more than ``max_burst`` steps (a
        driver slower than 1 / dt, or a stall) is re-anchored and counted in ``skipped``."""
        if self.anchor is None:
            self.reanchor(now_ns, step)
        t0, k0 = self.anchor
        ahead = (step - k0) - (now_ns - t0) * 1e-9 * self.rtf / self.dt
        if ahead >= 1.0:
            return False
        if ahead < -self.max_burst:
            self.skipped += int(-ahead)
            self.reanchor(now_ns, step)
        return True


MAX_AHEAD = 20_000
"""Lockstep: inputs stamped more steps than this ahead of the arm are dropped (twice the
largest lockstep_window), so a stray far-future stamp can neither wait in memory for ever nor,
repeated, grow it without bound."""


def lockstep_verdict(step: int, current: int) -> str:
    """'ok' for an input of ``step`` the arm at ``current`` will take; 'late' once taken;
    'ahead' beyond :data:`MAX_AHEAD`."""
    if step < current:
        return 'late'
    return 'ahead' if step > current + MAX_AHEAD else 'ok'


class StepBuffer:
    """Lockstep inputs by step: one value per step, from messages stamped step * dt, held
    until the controller takes that step."""

    def __init__(self):
        self.buf: dict[int, tuple] = {}

    def put(self, step: int, value, current: int) -> str:
        """Keep ``value`` for ``step`` unless taken already or too far ahead (the verdict)."""
        verdict = lockstep_verdict(step, current)
        if verdict == 'ok':
            self.buf[step] = value
        return verdict

    def ready(self, step: int) -> bool:
        return step in self.buf

    def take(self, step: int) -> tuple:
        return self.buf.pop(step)


class LockstepQueue(StepBuffer):
    """Targets (tx, ty) by step; the object velocity for RK4 from the positions of step
    k - 1."""

    def __init__(self, dt: float):
        super().__init__()
        self.dt = dt
        self.prev = None          # (step, tx, ty) of the last step taken

    def put(self, step: int, tx, ty, current: int) -> str:
        """Keep the objects' disc positions (tx, ty) (m) for ``step`` (the verdict)."""
        return super().put(step, (tx, ty), current)

    def take(self, step: int):
        """(tx, ty, vx, vy) for ``step``."""
        tx, ty = super().take(step)
        if self.prev is not None and self.prev[0] == step - 1:
            vx, vy = (tx - self.prev[1]) / self.dt, (ty - self.prev[2]) / self.dt
        else:
            vx, vy = np.zeros_like(tx), np.zeros_like(ty)
        self.prev = (step, tx, ty)
        return tx, ty, vx, vy


class LockstepArm(StepBuffer):
    """External arm in lockstep: the model's coordinates of the measured joints (a tuple, rad)
    by step, from joint_states stamped step * dt (a lockstep driver publishes them after each
    command)."""


class LatestTargets:
    """Real time: the latest targets and the object velocity estimated from the last two
    (m/s; RK4 uses it); a stamp older than the latest resets the estimate. Computed once per
    message (``get`` is called for each step: 500-1000 times a second with an external arm)."""

    def __init__(self, n: int):
        self.n = n
        self.objects = None         # (tx, ty, vx, vy)
        self.stamp_ns = 0           # of the latest message

    def put(self, tx, ty, stamp_ns: int) -> bool:
        """Take a message; False when its stamp jumped back (the estimate is reset)."""
        last = self.objects
        back = last is not None and stamp_ns < self.stamp_ns
        if last is not None and stamp_ns > self.stamp_ns:
            span = (stamp_ns - self.stamp_ns) * 1e-9
            self.objects = tx, ty, (tx - last[0]) / span, (ty - last[1]) / span
        else:
            self.objects = tx, ty, np.zeros(self.n), np.zeros(self.n)
        self.stamp_ns = stamp_ns
        return not back

    def get(self):
        """(tx, ty, vx, vy) or None before the first message."""
        return self.objects


class MeasuredArm:
    """External arm: the model's coordinates of the last good joint positions (rad) from the
    driver (``q``) and when they came (steady ns, ``at``); stale after ``timeout`` s,
    forgotten on a malformed message. A stamp that goes back or jumps more than
    ``max_jump_s`` ahead is held (:mod:`.sequence`): ignored as a stray unless the next one
    continues from it (a driver with a new time base)."""

    def __init__(self, max_jump_s: float = 1.0):
        self.q = None               # the model's coordinates (rad)
        self.at = 0                 # steady ns of q
        self.guard = SequenceGuard(int(max_jump_s * 1e9), max_back=0)

    def put(self, q, stamp_ns: int, now_ns: int) -> str:
        """Take a measurement; returns the guard's verdict ('ok', 'held', 'segment')."""
        verdict = self.guard.check(stamp_ns)
        if verdict == HELD:
            return verdict
        self.q, self.at = tuple(q), now_ns
        return verdict

    def forget(self) -> None:
        self.q = None

    def why_not(self, now_ns: int, timeout: float) -> str:
        """'' when fresh, else why the arm must stand still."""
        if self.q is None:
            return 'no valid joint_states'
        if now_ns - self.at > timeout * 1e9:
            return f'joint_states stale (> {timeout} s)'
        return ''
