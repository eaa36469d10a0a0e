"""Eq. (9) online, from the ``controller/internals`` rows one at a time (no ROS).

The metrics node and the bag analyser feed the rows' ``data`` and label in arrival order into
:class:`FollowingMonitor`. The criterion is the core's :func:`~arm_selforg.core.equations.
criterion_holds` with the thresholds the row carries (E_t, v_tar_max: the controller's values at
that step) and the metrics' own criterion (``criterion``, ``criterion_band``, ``tau_gap``:
:func:`~arm_selforg.core.following.criterion_of`), the bookkeeping the core's
:class:`~arm_selforg.core.following.FollowingTracker`, so a lockstep run through the graph gives
exactly the numbers of the engine for the same steps and criterion.

The runaway check (:mod:`arm_selforg.core.stability`) uses the row's f_limit: the first
accepted row with f < f_limit marks the run runaway (``runaway_step``, ``runaway_t``; the rows
below the limit are counted in ``runaway_rows``).

Rows are accepted in step order: a repeated or older step is ignored (``out_of_order``), a jump
forward is counted in ``missed_steps``; an unreadable row is ``rejected`` with its reason. A row
whose step goes back, or jumps more than :data:`MAX_JUMP` ahead, is held (:mod:`.sequence`):
dropped (``out_of_order``, or ``stray_rows`` for a jump ahead) unless the next row of another
step continues from it and not from the stream before (the held row repeated is
``out_of_order`` and proves nothing), which starts a new segment (a restarted controller:
``segments``; the open episode is closed at the boundary).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

from ..core.following import N_CLOSE, N_STEPS, FollowingTracker
from ..core.stability import runaway_step
from .internals import Decoder, InternalsError, encode, labels
from .sequence import HELD, SEGMENT, SequenceGuard

MAX_JUMP = 10_000
"""Steps (100 s at dt = 0.01) a row may jump from the last without being held."""
WALL_STAMPS_S = 1e8
"""Row stamps beyond this (1973 as Unix time) are wall time: the controller publishes no
/clock (a sim-time run would need 10^10 steps to get there)."""


@dataclass(frozen=True)
class StepResult:
    """What one accepted row changed."""

    step: int
    t: float
    following: bool
    target: int            # current target while following, else -1
    event: str             # 'start', 'end' or ''
    episode: tuple | None  # (start step, end step exclusive, target) when event == 'end'
    runaway: bool          # this row's f is below its f_limit


class FollowingMonitor:
    """Online Eq. (9): P_close, P_new, the phase, the current target and episode events."""

    def __init__(self, capacity: int = 100_000, criterion: tuple = (0.0, 0)):
        self.capacity = capacity
        self.criterion = criterion       # (band, G): core.following.criterion_of; Eq. (9)
        self.decoder = Decoder()
        self.tracker: FollowingTracker | None = None
        self.last_step: int | None = None
        self.first_t: float | None = None
        self.first_step: int | None = None
        self.last_t: float | None = None
        self.dt = float('nan')
        self.E_t = self.v_tar_max = float('nan')
        self.missed_steps = 0
        self.out_of_order = 0
        self.rejected = 0
        self.last_reject_reason = ''
        self.runaway_at = 0          # first step past f_limit plus one (0: never)
        self.runaway_rows = 0
        self.runaway_t = math.nan
        self.last_row = None         # the last accepted row (internals.Row)
        self.guard = SequenceGuard(MAX_JUMP, max_back=0)   # a controller never steps back
        self.stray_rows = 0
        self._time_before = 0.0          # stamp time of the segments before the current one
        self._finished = False

    def update(self, data: Sequence[float], label: str | None = None) -> StepResult | None:
        """Account for one internals row; None when it was ignored."""
        try:
            row = self.decoder.decode(data, label)
        except InternalsError as exc:
            self.rejected += 1
            self.last_reject_reason = str(exc)
            return None
        if self.tracker is None:
            self.tracker = FollowingTracker(self.decoder.n, self.capacity, *self.criterion)
        elif self.decoder.n != self.tracker._counts.shape[1]:
            self.rejected += 1
            self.last_reject_reason = (f'internals row with {self.decoder.n} objects, the run '
                                       f'has {self.tracker._counts.shape[1]}')
            return None
        if self.guard.held is not None and row.step == self.guard.held:
            self.out_of_order += 1       # the held row repeated: it confirms no restart
            return None
        strays = self.guard.strays
        verdict = self.guard.check(row.step)
        if self.guard.strays > strays:   # the row held before this one was not confirmed
            if self.last_step is not None and self.guard.last_stray <= self.last_step:
                self.out_of_order += 1
            else:
                self.stray_rows += 1
        if verdict == HELD:
            return None
        if verdict == SEGMENT:           # a restart: no gap, no order across the boundary
            self.tracker.finish()
            dt = self.dt if math.isfinite(self.dt) else 0.0
            self._time_before += self.last_t - self.first_t + dt
            self.first_t, self.last_step = row.t, None
        if self.last_step is not None and row.step <= self.last_step:
            self.out_of_order += 1
            return None
        if self.last_step is not None:
            self.missed_steps += row.step - self.last_step - 1
            if row.step == self.last_step + 1:
                self.dt = row.t - self.last_t
        self.last_step = row.step
        if self.first_t is None:
            self.first_t, self.first_step = row.t, row.step
        self.last_t = row.t
        self.last_row = row
        self.E_t, self.v_tar_max = row.E_t, row.v_tar_max
        before = self.runaway_rows               # f < NaN is false: rows without f_limit
        self.runaway_at, self.runaway_rows = runaway_step(
            self.runaway_at, self.runaway_rows, row.step, row.f, row.f_limit)
        beyond = self.runaway_rows > before
        if beyond and math.isnan(self.runaway_t):
            self.runaway_t = row.t
        change, _ = self.tracker.observe(row.U, row.f, row.v_arm, row.nearest, row.E_t,
                                         row.v_tar_max)
        follow = self.tracker.following        # in an episode (a short gap included)
        episode = None
        if change == -1:
            episode = tuple(int(v) for v in self.tracker.episodes[-1]) if \
                self.tracker.episodes.shape[0] else None
        return StepResult(row.step, row.t, follow, self.tracker.current_target,
                          {1: 'start', -1: 'end'}.get(change, ''), episode, beyond)

    @property
    def runaway(self) -> bool:
        return bool(self.runaway_at)

    def finish(self) -> tuple | None:
        """Close an open episode (end of run); returns it, or None."""
        if self._finished or self.tracker is None:
            return None
        self._finished = True
        was_open = self.tracker.following
        self.tracker.finish()
        if was_open and self.tracker.episodes.shape[0]:
            return tuple(int(v) for v in self.tracker.episodes[-1])
        return None

    @property
    def steps(self) -> int:
        return int(self.tracker.stats[N_STEPS]) if self.tracker else 0

    @property
    def following(self) -> bool:
        return bool(self.tracker and self.tracker.following)

    @property
    def p_close(self) -> float:
        return self.tracker.p_close if self.tracker else math.nan

    @property
    def p_new(self) -> float:
        return self.tracker.p_new if self.tracker else math.nan

    @property
    def episodes(self):
        return self.tracker.episodes if self.tracker else []

    def summary(self) -> dict:
        """The numbers of a run (NaN where undefined: P_new needs two episodes)."""
        tr = self.tracker
        dt = self.dt if math.isfinite(self.dt) else 0.0
        return {
            'steps': self.steps,
            'following_steps': int(tr.stats[N_CLOSE]) if tr else 0,
            'p_close': self.p_close,
            'p_new': self.p_new,
            'episodes': tr.n_episodes if tr else 0,
            'first_step': -1 if self.first_step is None else self.first_step,
            'last_step': -1 if self.last_step is None else self.last_step,
            'sim_time': 0.0 if self.first_t is None else
            self._time_before + self.last_t - self.first_t + dt,
            'time_base': 'wall' if (self.first_t or 0.0) > WALL_STAMPS_S else 'sim',
            'missed_steps': self.missed_steps,
            'out_of_order': self.out_of_order,
            'rejected': self.rejected,
            'E_t': self.E_t,
            'v_tar_max': self.v_tar_max,
            'criterion_band': self.criterion[0],
            'gap_steps': self.criterion[1],
            'variant_state': list(self.decoder.state_names),
            'segments': 1 + self.guard.segments,
            'stray_rows': self.stray_rows,
            'runaway': self.runaway,
            'runaway_step': self.runaway_at - 1,
            'runaway_t': self.runaway_t,
            'runaway_rows': self.runaway_rows,
        }


def warm_up() -> None:
    """Compile (or load) the monitor's numba code now: a node must not spend its first
    message's time compiling while the rows queue up."""
    mon = FollowingMonitor(capacity=1)
    mon.update(encode(0.0, 0, 1.0, -1.0, 0.0, 2.0, 1.0, 0, (), (0.0,), f_limit=-2.0,
                      hand=(0.0, 0.0, 0.0)),
               ','.join(labels((), 1)))
    mon.finish()


def monitor_rows(rows) -> dict:
    """Summary of a whole stream of ``(data, label)`` pairs (e.g. read from a bag)."""
    mon = FollowingMonitor()
    for data, label in rows:
        mon.update(data, label)
    mon.finish()
    return mon.summary()


def format_summary(s: dict) -> str:
    """The summary as the line the metrics node and ``arm_selforg up`` print."""
    def num(v):
        return 'undefined' if v is None or (isinstance(v, float) and math.isnan(v)) \
            else f'{v:.4f}'
    who = f'metrics ({s["variant"]})' if s.get('variant') else 'metrics'
    base = s.get('time_base', 'sim')     # the stamps' clock: /clock, or wall time without it
    return (f'{who}: steps {s["steps"]} ({base} time {s["sim_time"]:.2f} s), '
            f'P_close {num(s["p_close"])}, P_new {num(s["p_new"])}, '
            f'episodes {s["episodes"]}, missed steps {s["missed_steps"]}, '
            f'rejected messages {s["rejected"] + s["out_of_order"]}' +
            (f', segments {s["segments"]} (the controller restarted)'
             if s.get('segments', 1) > 1 else '') +
            (f', stray rows {s["stray_rows"]}' if s.get('stray_rows') else '') +
            (f', RUNAWAY from t = {s["runaway_t"]:.2f} s (f below the scheme\'s stability '
             'limit, docs/CHOICES.md)' if s.get('runaway') else ''))
