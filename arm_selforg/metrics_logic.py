"""Eq. (9) from the ``controller/internals`` stream, one message at a time (no ROS).

The metrics node and the bag analyser both feed the messages' ``data`` (and the label of
``layout.dim[0]``) in arrival order into :class:`FollowingMonitor`; with the same parameters
(E_t and v_tar_max come from the same YAML) they give the same numbers. The criterion is the
core's :func:`~arm_selforg.core.model.is_following` and the bookkeeping the core's
:class:`~arm_selforg.core.following.FollowingTracker`, so a lockstep run through the graph gives
exactly the numbers of ``arm_selforg.core.engine.run`` for the same steps.

Messages are accepted in step order: a repeated or older step is ignored (counted as
``out_of_order``), a jump forward is counted in ``missed_steps``; a message of the wrong length,
with unknown labels or non-finite values is ignored (``rejected``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

from .core.following import FollowingTracker
from .core.model import is_following, parameter_vector
from .core.params import Params
from .topics import INTERNALS_FIELDS

_NEEDED = ('t', 'step', 'U', 'f', 'v_arm', 'nearest')


@dataclass(frozen=True)
class StepResult:
    """What one accepted internals message changed."""

    step: int
    t: float
    following: bool
    target: int            # current target while following, else -1
    event: str             # 'start', 'end' or ''
    episode: tuple | None  # (start step, end step exclusive, target) when event == 'end'


class FollowingMonitor:
    """Online Eq. (9): P_close, P_new, the phase, the current target and episode events."""

    def __init__(self, params: Params, capacity: int = 100_000):
        self.params = params
        self.n = params.n_targets
        self.p = parameter_vector(params)
        self.tracker = FollowingTracker(self.n, capacity)
        self.last_step: int | None = None
        self.first_t: float | None = None
        self.first_step: int | None = None
        self.last_t: float | None = None
        self.missed_steps = 0
        self.out_of_order = 0
        self.rejected = 0
        self.last_reject_reason = ''
        self._label = None
        self._index = {name: i for i, name in enumerate(INTERNALS_FIELDS)}
        self._fixed = len(INTERNALS_FIELDS)
        self._finished = False

    def _layout(self, label: str | None) -> bool:
        if not label or label == self._label:
            return True
        names = [s.strip() for s in label.split(',')]
        if any(name not in names for name in _NEEDED):
            return False
        index = {name: i for i, name in enumerate(names)}
        fixed = sum(1 for s in names if not s.startswith('R_'))
        self._label, self._index, self._fixed = label, index, fixed
        return True

    def _reject(self, reason: str) -> None:
        self.rejected += 1
        self.last_reject_reason = reason

    def update(self, data: Sequence[float], label: str | None = None) -> StepResult | None:
        """Account for one internals message; None when it was ignored."""
        if not self._layout(label):
            self._reject(f'internals label {label!r} lacks one of {", ".join(_NEEDED)}')
            return None
        if len(data) != self._fixed + self.n:
            self._reject(f'internals has {len(data)} values, expected {self._fixed} fields + '
                         f'{self.n} distances')
            return None
        ix = self._index
        t, step, u, f, speed, nearest = (data[ix[k]] for k in _NEEDED)
        if not (math.isfinite(t) and math.isfinite(step) and math.isfinite(u) and
                math.isfinite(f) and math.isfinite(speed) and math.isfinite(nearest)):
            self._reject('internals holds a non-finite value')
            return None
        step, nearest = int(step), int(nearest)
        if not 0 <= nearest < self.n:
            self._reject(f'nearest object index {nearest} outside 0..{self.n - 1}')
            return None
        if self.last_step is not None and step <= self.last_step:
            self.out_of_order += 1
            return None
        if self.last_step is not None:
            self.missed_steps += step - self.last_step - 1
        self.last_step = step
        if self.first_t is None:
            self.first_t, self.first_step = t, step
        self.last_t = t
        follow = bool(is_following(u, f, speed, self.p))
        change = self.tracker.update(follow, nearest)
        episode = None
        if change == -1:
            episode = tuple(int(v) for v in self.tracker.episodes[-1]) if \
                self.tracker.episodes.shape[0] else None
        return StepResult(step, t, follow, self.tracker.current_target,
                          {1: 'start', -1: 'end'}.get(change, ''), episode)

    def finish(self) -> tuple | None:
        """Close an open episode (end of run); returns it, or None."""
        if self._finished:
            return None
        self._finished = True
        was_open = self.tracker.following
        self.tracker.finish()
        if was_open and self.tracker.episodes.shape[0]:
            return tuple(int(v) for v in self.tracker.episodes[-1])
        return None

    @property
    def following(self) -> bool:
        return self.tracker.following

    @property
    def p_close(self) -> float:
        return self.tracker.p_close

    @property
    def p_new(self) -> float:
        return self.tracker.p_new

    def summary(self) -> dict:
        """The numbers of a run (NaN where undefined: P_new needs two episodes)."""
        tr = self.tracker
        return {
            'steps': int(tr.stats[0]),
            'following_steps': int(tr.stats[1]),
            'p_close': tr.p_close,
            'p_new': tr.p_new,
            'episodes': tr.n_episodes,
            'first_step': -1 if self.first_step is None else self.first_step,
            'last_step': -1 if self.last_step is None else self.last_step,
            'sim_time': 0.0 if self.first_t is None else self.last_t - self.first_t
            + self.params.dt,
            'missed_steps': self.missed_steps,
            'out_of_order': self.out_of_order,
            'rejected': self.rejected,
            'E_t': self.params.E_t,
            'v_tar_max': self.params.v_tar_max,
            'variant': self.params.variant,
        }


def monitor_messages(params: Params, messages) -> dict:
    """Summary of a whole stream of ``(data, label)`` pairs (e.g. read from a bag)."""
    mon = FollowingMonitor(params)
    for data, label in messages:
        mon.update(data, label)
    mon.finish()
    return mon.summary()


def format_summary(s: dict) -> str:
    """The summary as the lines the metrics node and ``arm_selforg up`` print."""
    def num(v):
        return 'undefined' if isinstance(v, float) and math.isnan(v) else f'{v:.4f}'
    return (f'metrics ({s["variant"]}): steps {s["steps"]} (sim time {s["sim_time"]:.2f} s), '
            f'P_close {num(s["p_close"])}, P_new {num(s["p_new"])}, '
            f'episodes {s["episodes"]}, missed steps {s["missed_steps"]}, '
            f'rejected messages {s["rejected"] + s["out_of_order"]}')
