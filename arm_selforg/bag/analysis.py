"""Analyse a recorded run without a graph: Eq. (9) metrics and the figures of the paper.

The numbers come from :class:`arm_selforg.metrics_logic.FollowingMonitor` fed with the
``controller/internals`` messages in the order they were recorded, which is exactly what the
live ``metrics`` node does with the same messages and parameters.
"""
from __future__ import annotations

import math
import os

import numpy as np

from .. import topics as T
from ..metrics_logic import FollowingMonitor
from .decode import DecodeError, deserialize
from .reader import BagError, BagReader

INTERNALS_TYPE = 'std_msgs/msg/Float64MultiArray'
JOINT_STATES_TYPE = 'sensor_msgs/msg/JointState'


def _topic(reader: BagReader, name: str) -> str | None:
    topics = reader.topics()
    for cand in ('/' + name.lstrip('/'), name):
        if cand in topics:
            return cand
    return None


def analyze(reader: BagReader, params, *, keep_series: bool = True) -> dict:
    """Summary (keys of the metrics node: p_close, p_new, episodes, steps, ...), the episode
    list and, with ``keep_series``, the arrays the figures need."""
    internals = _topic(reader, T.TOPIC_INTERNALS)
    if internals is None:
        raise BagError(f'{reader.path}: no {absolute(T.TOPIC_INTERNALS)} topic: nothing to '
                       f'analyse (topics: {", ".join(sorted(reader.topics())) or "none"})')
    itype = reader.topics()[internals].type
    if itype != INTERNALS_TYPE:
        raise BagError(f'{reader.path}: topic {internals} has type {itype or "(unknown)"}, '
                       f'expected {INTERNALS_TYPE}')
    joints = _topic(reader, T.TOPIC_JOINT_STATES)
    if joints is not None and reader.topics()[joints].type != JOINT_STATES_TYPE:
        joints = None
    mon = FollowingMonitor(params)
    rows, follow, js = [], [], []
    undecodable = 0
    for m in reader.messages(topics={internals} | ({joints} if joints else set())):
        try:
            if m.topic == internals:
                msg = deserialize(m.data, INTERNALS_TYPE)
                data = np.asarray(msg.data, dtype=float)
                label = msg.layout.dim[0].label if msg.layout.dim else ''
                res = mon.update(data, label or None)
                if keep_series and res is not None:
                    rows.append(data)
                    follow.append(res.following)
            elif keep_series:
                msg = deserialize(m.data, JOINT_STATES_TYPE)
                t = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
                names, vel = list(msg.name), list(msg.velocity)
                if len(vel) >= 2:
                    idx = [names.index(j) if j in names else k
                           for k, j in enumerate(T.JOINT_NAMES)]
                    js.append((t, m.log_time, vel[idx[0]], vel[idx[1]]))
        except DecodeError:
            undecodable += 1
    mon.finish()
    summary = mon.summary()
    summary['episode_list'] = [[int(a), int(b), int(c)] for a, b, c in mon.tracker.episodes]
    summary['undecodable'] = undecodable
    summary['problems'] = list(reader.problems)
    summary['bag'] = reader.path
    if keep_series:
        n = params.n_targets
        width = len(T.INTERNALS_FIELDS) + n
        arr = np.array([r for r in rows if len(r) == width]) if rows else np.zeros((0, width))
        summary['_series'] = {'internals': arr, 'following': np.array(follow[:len(arr)], bool),
                              'joint_states': np.array(js) if js else np.zeros((0, 4))}
    return summary


def absolute(name: str) -> str:
    return name if name.startswith('/') else '/' + name


def json_summary(summary: dict) -> dict:
    """JSON-safe copy (NaN -> null, no arrays)."""
    out = {}
    for k, v in summary.items():
        if k.startswith('_'):
            continue
        out[k] = None if isinstance(v, float) and math.isnan(v) else v
    return out


def _phases(t: np.ndarray, follow: np.ndarray):
    """(start, end) times of the following runs."""
    if not len(t):
        return []
    d = np.diff(np.concatenate([[0], follow.astype(int), [0]]))
    starts, ends = np.flatnonzero(d == 1), np.flatnonzero(d == -1) - 1
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 0.01
    return [(t[a], t[b] + dt) for a, b in zip(starts, ends)]


def plot(summary: dict, outdir: str) -> list[str]:
    """fig3_timeseries.png and fig2_rho_R.png in ``outdir``; returns the paths."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    os.makedirs(outdir, exist_ok=True)
    s = summary['_series']
    arr, follow, js = s['internals'], s['following'], s['joint_states']
    ix = {k: i for i, k in enumerate(T.INTERNALS_FIELDS)}
    nfix = len(T.INTERNALS_FIELDS)
    t = arr[:, ix['t']] if len(arr) else np.zeros(0)
    phases = _phases(t, follow)
    paths = []

    fig, axes = plt.subplots(4, 1, figsize=(10, 9), sharex=True)
    if len(js):
        tj = js[:, 0]
        if len(t) and not (tj.min() <= t.max() and tj.max() >= t.min()):
            tj = t[0] + (js[:, 1] - js[0, 1]) * 1e-9     # stamps on another clock: log time
        # topics.py: shoulder velocity = d alpha/dt, elbow velocity = -d beta/dt
        # these are T(v_alpha), T(v_beta) of Eq. (5), not the unsquashed v of the paper's Fig. 3
        axes[0].plot(tj, js[:, 2], lw=0.8, label=r'$\dot\alpha = T(v_\alpha)$')
        axes[0].plot(tj, -js[:, 3], lw=0.8, label=r'$\dot\beta = T(v_\beta)$')
        axes[0].legend(loc='upper right')
    axes[0].set_ylabel('rad/s')
    axes[0].set_title('joint angular velocities (joint_states)')
    if len(t):
        axes[1].plot(t, arr[:, ix['v_arm']], lw=0.8, color='k')
        ax2 = axes[2]
        ax2.plot(t, arr[:, ix['U']], lw=0.8, color='tab:blue', label='U')
        ax2.set_ylabel('U (J)', color='tab:blue')
        twin = ax2.twinx()
        twin.plot(t, arr[:, ix['f']], lw=0.8, color='tab:red', label='f')
        twin.axhline(0.0, color='tab:red', lw=0.5, ls=':')
        twin.set_ylabel('f (1/s)', color='tab:red')
        for k in range(arr.shape[1] - nfix):
            axes[3].plot(t, arr[:, nfix + k], lw=0.8, label=f'$R_{k}$')
        axes[3].legend(loc='upper right', ncol=min(4, max(1, arr.shape[1] - nfix)))
        for ax in axes:
            for a, b in phases:
                ax.axvspan(a, b, color='0.85', lw=0)
    axes[1].set_ylabel('m/s')
    axes[1].set_title(r'hand speed $|v_{arm}|$')
    axes[2].set_title('potential U and dissipation f (following phases shaded)')
    axes[3].set_ylabel('m')
    axes[3].set_title('distances $R_i$')
    axes[3].set_xlabel('t (s)')
    fig.suptitle(f'{os.path.basename(summary["bag"])}: P_close {summary["p_close"]:.3f}, '
                 f'episodes {summary["episodes"]}')
    fig.tight_layout()
    p = os.path.join(outdir, 'fig3_timeseries.png')
    fig.savefig(p, dpi=110)
    plt.close(fig)
    paths.append(p)

    fig, ax = plt.subplots(figsize=(6, 4))
    if len(arr) and arr.shape[1] > nfix:
        R = arr[:, nfix:]
        bins = np.linspace(0.0, max(float(R.max()), 1e-9), 61)
        for k in range(R.shape[1]):
            ax.hist(R[:, k], bins=bins, density=True, histtype='step', label=f'$R_{k}$')
        ax.hist(R.ravel(), bins=bins, density=True, histtype='step', color='k', lw=1.5,
                label='all')
        ax.legend()
    ax.set_xlabel('R (m)')
    ax.set_ylabel(r'$\rho(R)$')
    ax.set_title('distribution of hand-object distances (Fig. 2)')
    fig.tight_layout()
    p = os.path.join(outdir, 'fig2_rho_R.png')
    fig.savefig(p, dpi=110)
    plt.close(fig)
    paths.append(p)
    return paths
