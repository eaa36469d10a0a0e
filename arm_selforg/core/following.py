"""Following phases of Eq. (9): P_close, P_new and the list of episodes (compiled, no ROS).

Definitions (docs/CHOICES.md):

* A step is *following* when the criterion holds at the start of the step
  (:func:`.equations.criterion_holds`): Eq. (9) by default (``criterion`` eq9); with
  ``criterion`` hysteresis its thresholds are widened by (1 + criterion_band) while it held
  at the step before.
* An *episode* is a maximal run of consecutive following steps: [start, end) in steps; with
  ``criterion`` gap, runs separated by fewer than G = :func:`gap_steps` (tau_gap / dt) steps
  that do not follow are one episode (the gap's steps count as following), and an episode
  ends, G steps late, at the first step of a gap of G steps (eq9: G = 0, no merging).
* P_close = following steps / all steps.
* *The target of an episode* is the object that was nearest to the hand (Euclidean R_i) in
  the largest number of the episode's following steps (a merged gap's steps do not vote);
  ties go to the lower index.
* P_new = (consecutive episode pairs whose targets differ) / (episodes - 1); undefined (NaN)
  with fewer than two episodes.
* An episode still open when a run ends is closed after its last following step
  (``finish``; a gap still open then is not merged).

The tracker state of arm ``k`` is row ``k`` of three integer arrays (``stats``, ``counts``,
``episodes``); :func:`tracker_step` is the rule on its scalars, run in the ensemble kernels
(which hold the scalars in rows of a block while they advance it, :mod:`.layout`, every lane in
one loop) and, one step at a time, in :class:`FollowingTracker` (the metrics node and the bag
analyser).
"""
from __future__ import annotations

import numpy as np

from .equations import criterion_holds
from .jit import entry, equation, helper

# layout of an arm's ``stats`` row: the tracker's, then the runaway record (.stability), then
# the steps that started in a limit's zone (an arm kind's ``contact``, core/arms)
N_STEPS, N_CLOSE, N_EPISODES, N_SWITCH, IN_EPISODE, EPISODE_START, LAST_TARGET, \
    OVERFLOW, RUNAWAY_AT, RUNAWAY_STEPS, GAP, LIMIT_STEPS = range(12)
N_STATS = 12
"""GAP: steps of the open episode's current gap (steps since it last followed)."""


@equation
def gap_steps(tau_gap, dt):
    """G = tau_gap / dt rounded to the nearest step: the shortest gap (steps) that ends an
    episode (0 or 1: every gap does, Eq. (9) as it stands)."""
    return int(tau_gap / dt + 0.5)


@equation
def held_before(in_episode, gap):
    """Whether the criterion held at the step before, from the tracker's scalars."""
    return in_episode == 1 and gap == 0


@equation
def tracker_step(n_steps, n_close, in_episode, gap, following, G):
    """One step of the tracker on its scalars (the rule of this module's docstring): returns
    (n_steps, n_close, in_episode, gap, change, at): change = 1 when an episode starts at
    step ``at``, -1 when the open one ends (``at``: its end, exclusive), else 0. The loops
    store the scalars back and call :func:`episode_event` on a change; scalars in and out
    because numba's inlining of a branching function with array arguments costs ~25 ns of
    reference counting per call."""
    change, at = 0, n_steps
    if following:
        n_close += 1 + gap           # a gap shorter than G is merged into the episode
        gap = 0
        if in_episode == 0:
            in_episode, change = 1, 1
    elif in_episode == 1:
        gap += 1
        if gap >= G:
            in_episode, change, at, gap = 0, -1, n_steps + 1 - gap, 0
    return n_steps + 1, n_close, in_episode, gap, change, at


@helper
def episode_event(stats, counts, episodes, k, step, change):
    """Arm k's episode starts (change = 1) or ends (-1) at ``step`` (rare: called)."""
    if change == 1:
        stats[k, EPISODE_START] = step
        for i in range(counts.shape[1]):
            counts[k, i] = 0
        return
    close_episode(stats, counts, episodes, k, step)


@helper
def close_episode(stats, counts, episodes, k, end):
    """Close arm k's open episode at step ``end`` (exclusive); returns its target."""
    target = 0
    for i in range(counts.shape[1]):
        if counts[k, i] > counts[k, target]:
            target = i
    e = stats[k, N_EPISODES]
    if e < episodes.shape[1]:
        episodes[k, e, 0] = stats[k, EPISODE_START]
        episodes[k, e, 1] = end
        episodes[k, e, 2] = target
    else:
        stats[k, OVERFLOW] = 1
    if e > 0 and stats[k, LAST_TARGET] != target:
        stats[k, N_SWITCH] += 1
    stats[k, LAST_TARGET] = target
    stats[k, N_EPISODES] = e + 1
    stats[k, IN_EPISODE] = 0
    return target


@helper
def track(stats, counts, episodes, k, following, nearest, G):
    """One step of arm k (the criterion holds: ``following``; the object nearest to the hand:
    ``nearest``; G: :func:`gap_steps`); returns 1 when an episode started, -1 when one ended,
    else 0. The kernels' loops do the same inline, with :func:`tracker_step` and
    :func:`episode_event`."""
    stats[k, N_STEPS], stats[k, N_CLOSE], stats[k, IN_EPISODE], stats[k, GAP], change, at = \
        tracker_step(stats[k, N_STEPS], stats[k, N_CLOSE], stats[k, IN_EPISODE],
                     stats[k, GAP], following, G)
    if change != 0:
        episode_event(stats, counts, episodes, k, at, change)
    counts[k, nearest] += 1 if following else 0
    return change


@entry
def track_one(stats, counts, episodes, following, nearest, G):
    """:func:`track` for row 0 (one tracker, from Python)."""
    return track(stats, counts, episodes, 0, following, nearest, G)


@entry
def observe_one(stats, counts, episodes, U, f, v_arm, nearest, E_t, v_tar_max, band, G):
    """The criterion (:func:`.equations.criterion_holds`) at one step's observables, then
    :func:`track` for row 0; returns (change, whether it held)."""
    held = criterion_holds(U, f, v_arm, E_t, v_tar_max, band,
                           held_before(stats[0, IN_EPISODE], stats[0, GAP]))
    return track(stats, counts, episodes, 0, held, nearest, G), held


@entry
def track_series(stats, counts, episodes, following, nearest, G):
    """:func:`track` for row 0 over a whole series of steps (arrays of equal length)."""
    for j in range(following.shape[0]):
        track(stats, counts, episodes, 0, following[j], nearest[j], G)


@entry
def finish(stats, counts, episodes, k):
    """Close arm k's episode still open at the end of a run, after its last following step
    (an open gap is not merged)."""
    if stats[k, IN_EPISODE] == 1:
        close_episode(stats, counts, episodes, k, stats[k, N_STEPS] - stats[k, GAP])
        stats[k, GAP] = 0


def p_close(stats) -> float:
    """Fraction of steps in the following phase (one stats row)."""
    return float(stats[N_CLOSE]) / stats[N_STEPS] if stats[N_STEPS] else float('nan')


def p_new(stats) -> float:
    """Probability that two consecutive episodes follow different objects (one stats row)."""
    n = int(stats[N_EPISODES])
    return float(stats[N_SWITCH]) / (n - 1) if n > 1 else float('nan')


def criterion_of(params) -> tuple[float, int]:
    """(band, G) of a parameter set: the hysteresis band and :func:`gap_steps` of its
    ``criterion_band``, ``tau_gap`` and ``dt`` (both 0 for eq9)."""
    return float(params.criterion_band), gap_steps(float(params.tau_gap), float(params.dt))


class FollowingTracker:
    """The following bookkeeping one step at a time (metrics node, bag analysis).

    ``capacity`` is how many episodes are kept in :attr:`episodes`; counts stay exact beyond.
    ``band``, ``G``: the criterion (:func:`criterion_of`; 0, 0: Eq. (9)).
    """

    def __init__(self, n_targets: int, capacity: int = 100_000, band: float = 0.0,
                 G: int = 0):
        self._stats = np.zeros((1, N_STATS), dtype=np.int64)
        self._counts = np.zeros((1, n_targets), dtype=np.int64)
        self._episodes = np.zeros((1, capacity, 3), dtype=np.int64)
        self.band, self.G = float(band), int(G)

    @property
    def stats(self) -> np.ndarray:
        return self._stats[0]

    def update(self, following: bool, nearest: int) -> int:
        """One step whose criterion value is given (``following``); returns 1 (episode
        started), -1 (episode ended) or 0. Gaps are merged as set by G; ``band`` is not used
        (see :meth:`observe`)."""
        return int(track_one(self._stats, self._counts, self._episodes, bool(following),
                             int(nearest), self.G))

    def observe(self, U: float, f: float, v_arm: float, nearest: int, E_t: float,
                v_tar_max: float) -> tuple[int, bool]:
        """One step from its observables (J, 1/s, m/s; thresholds J, m/s): the criterion,
        then :meth:`update`. Returns (change, whether the criterion held)."""
        change, held = observe_one(self._stats, self._counts, self._episodes, float(U),
                                   float(f), float(v_arm), int(nearest), float(E_t),
                                   float(v_tar_max), self.band, self.G)
        return int(change), bool(held)

    def update_series(self, following: np.ndarray, nearest: np.ndarray) -> None:
        """:meth:`update` for each element of two equally long arrays (a recorded series)."""
        following = np.ascontiguousarray(following, dtype=np.bool_)
        nearest = np.ascontiguousarray(nearest, dtype=np.int64)
        if following.shape != nearest.shape or following.ndim != 1:
            raise ValueError(f'following {following.shape} and nearest {nearest.shape}: '
                             'expected two 1-d arrays of one length')
        track_series(self._stats, self._counts, self._episodes, following, nearest, self.G)

    def finish(self) -> None:
        finish(self._stats, self._counts, self._episodes, 0)

    @property
    def following(self) -> bool:
        return bool(self.stats[IN_EPISODE])

    @property
    def current_target(self) -> int:
        """Object most often nearest so far in the open episode (-1 when exploring)."""
        return int(np.argmax(self._counts[0])) if self.following else -1

    @property
    def last_target(self) -> int:
        return int(self.stats[LAST_TARGET]) if self.stats[N_EPISODES] else -1

    @property
    def episodes(self) -> np.ndarray:
        """Closed episodes as rows (start step, end step exclusive, target)."""
        k = min(int(self.stats[N_EPISODES]), self._episodes.shape[1])
        return self._episodes[0, :k].copy()

    @property
    def p_close(self) -> float:
        return p_close(self.stats)

    @property
    def p_new(self) -> float:
        return p_new(self.stats)

    @property
    def n_episodes(self) -> int:
        return int(self.stats[N_EPISODES])
