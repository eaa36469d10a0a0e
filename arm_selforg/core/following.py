"""Following phases, Eq. (9): P_close, P_new and the list of episodes (compiled, no ROS).

Definitions (docs/CHOICES.md):

* A step is *following* when Eq. (9) holds at the start of the step:
  U < E_t, f < 0 and |v_arm| < v_tar_max.
* P_close = following steps / all steps.
* An *episode* is a maximal run of consecutive following steps: [start, end) in steps.
* *The target of an episode* is the object that was nearest to the hand (Euclidean R_i) in
  the largest number of the episode's steps; ties go to the lower index.
* P_new = (consecutive episode pairs whose targets differ) / (episodes - 1); undefined (NaN)
  with fewer than two episodes.
* An episode still open when a run ends is closed at the run's last step (``finish``).

The tracker state lives in small integer arrays so the same code runs inside the ensemble
kernel and, one step at a time, in the metrics node and the bag analyser.
"""
from __future__ import annotations

import numpy as np
from numba import njit

# layout of the tracker's ``stats`` vector
N_STEPS, N_CLOSE, N_EPISODES, N_SWITCH, IN_EPISODE, EPISODE_START, LAST_TARGET, \
    OVERFLOW = range(8)
N_STATS = 8


@njit(cache=True)
def close_episode(stats, counts, episodes, end):
    """Close the open episode at step ``end`` (exclusive); returns its target."""
    target = 0
    for i in range(counts.shape[0]):
        if counts[i] > counts[target]:
            target = i
    k = stats[N_EPISODES]
    if k < episodes.shape[0]:
        episodes[k, 0] = stats[EPISODE_START]
        episodes[k, 1] = end
        episodes[k, 2] = target
    else:
        stats[OVERFLOW] = 1
    if k > 0 and stats[LAST_TARGET] != target:
        stats[N_SWITCH] += 1
    stats[LAST_TARGET] = target
    stats[N_EPISODES] = k + 1
    stats[IN_EPISODE] = 0
    return target


@njit(cache=True)
def track(stats, counts, episodes, following, nearest):
    """Account for one step; returns 1 when an episode started, -1 when one ended, else 0."""
    step = stats[N_STEPS]
    stats[N_STEPS] = step + 1
    if following:
        stats[N_CLOSE] += 1
        started = 0
        if stats[IN_EPISODE] == 0:
            stats[IN_EPISODE] = 1
            stats[EPISODE_START] = step
            counts[:] = 0
            started = 1
        counts[nearest] += 1
        return started
    if stats[IN_EPISODE] == 1:
        close_episode(stats, counts, episodes, step)
        return -1
    return 0


@njit(cache=True)
def finish(stats, counts, episodes):
    """Close an episode still open at the end of a run."""
    if stats[IN_EPISODE] == 1:
        close_episode(stats, counts, episodes, stats[N_STEPS])


def p_close(stats) -> float:
    """Fraction of steps in the following phase."""
    return float(stats[N_CLOSE]) / stats[N_STEPS] if stats[N_STEPS] else float('nan')


def p_new(stats) -> float:
    """Probability that two consecutive episodes follow different objects."""
    n = int(stats[N_EPISODES])
    return float(stats[N_SWITCH]) / (n - 1) if n > 1 else float('nan')


class FollowingTracker:
    """Eq. (9) bookkeeping one step at a time (metrics node, bag analysis).

    ``capacity`` is how many episodes are kept in :attr:`episodes`; counts stay exact beyond.
    """

    def __init__(self, n_targets: int, capacity: int = 100_000):
        self.stats = np.zeros(N_STATS, dtype=np.int64)
        self.counts = np.zeros(n_targets, dtype=np.int64)
        self._episodes = np.zeros((capacity, 3), dtype=np.int64)

    def update(self, following: bool, nearest: int) -> int:
        """One step; returns 1 (episode started), -1 (episode ended) or 0."""
        return int(track(self.stats, self.counts, self._episodes, bool(following), int(nearest)))

    def finish(self) -> None:
        finish(self.stats, self.counts, self._episodes)

    @property
    def following(self) -> bool:
        return bool(self.stats[IN_EPISODE])

    @property
    def current_target(self) -> int:
        """Object most often nearest so far in the open episode (-1 when exploring)."""
        return int(np.argmax(self.counts)) if self.following else -1

    @property
    def last_target(self) -> int:
        return int(self.stats[LAST_TARGET]) if self.stats[N_EPISODES] else -1

    @property
    def episodes(self) -> np.ndarray:
        """Closed episodes as rows (start step, end step exclusive, target)."""
        k = min(int(self.stats[N_EPISODES]), self._episodes.shape[0])
        return self._episodes[:k].copy()

    @property
    def p_close(self) -> float:
        return p_close(self.stats)

    @property
    def p_new(self) -> float:
        return p_new(self.stats)

    @property
    def n_episodes(self) -> int:
        return int(self.stats[N_EPISODES])
