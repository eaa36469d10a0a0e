"""What one task computes: a small ensemble (one parameter set, a few seeds) through the engine.

A task is a plain dict (picklable, hashable as JSON) so that it can travel to a local worker
process or a Dask worker unchanged:

``{'params': {...complete public parameter dict...}, 'steps': int, 'seeds': [int, ...],
'options': {...}}``

Options (all optional):

* ``hist_bins``: accumulate rho(R_i) over that many bins (returned summed per seed).
* ``trace_every`` / ``trace_rows``: keep the engine trace (returned as an array; only for
  tasks meant to be plotted, traces are large).
* ``geometric``: also score the run with the bias-free geometric criterion (below), from a
  trace taken every ``geo_every`` steps that is dropped afterwards.
* ``batches``: keep each run's stats at the end of that many equal batches (``batch_stats``),
  for batch-means error bars (:mod:`arm_selforg.stats`).
* ``plant``: the fields of :class:`arm_selforg.plant.mujoco_arm.PlantConfig`: each seed runs
  on the physical arm through the seam's loop (:func:`arm_selforg.plant.loop.run_plant`)
  instead of the engine (P_close, P_new, episodes, the runaway record, the plant's failure).
* ``lyapunov``: ``{'renorm_s', 'transient_s', 'd0'}``: each seed's largest Lyapunov exponent
  by two-trajectory renormalisation (:func:`arm_selforg.core.lyapunov.largest_exponent`): the
  exponent (1/s), the growth ln(d / d0) per interval, the interval (s); ``steps`` after the
  transient.
* ``section``: ``{'column', 'level', 'from_t', 'every'}``: a Poincare section of the trace
  (taken every ``every`` steps, then dropped) where ``column`` crosses ``level`` upwards after
  ``from_t`` s: the crossing times and the state there (:func:`poincare`).

The result is a dict with one entry per seed under ``runs`` (P_close, P_new, episodes, episode
durations, time share per object, final state, the runaway record) plus ``arm_steps``,
``wall_s`` (a packed task's share of its pack's wall time) and ``code``: the compiled code
that ran it (:func:`arm_selforg.core.kernels.code_name`, the variant's name and key), which
the runner checks against the task's variant.

Geometric criterion (``geometric``): a sample is *close* when the Euclidean distance to the
nearest object is below r_c = s_R artanh(sqrt(E_t / U_m) / kappa_R) -- the radius inside which
a single unbiased well is below E_t, the U < E_t of Eq. (9) without the bias of Eq. (10) -- and
|v_arm| < v_tar_max. Eq. (9) itself cannot score the DT variant: its bias lifts U above E_t
while the arm still sits on the object (docs/CHOICES.md, Experiments).
"""
from __future__ import annotations

import math
import time

import numpy as np

from ...core.config import resolve_values
from ...core import arms
from ...core.engine import run_many
from ...core.kernels import build
from ...core.following import FollowingTracker


def close_radius(params) -> float:
    """r_c (m): inside it a single unbiased well U_m kappa_R^2 tanh^2(R / s_R) (Eqs. (3), (4))
    is below E_t."""
    x = math.sqrt(params.E_t_over_U_m) / params.kappa_R
    return params.s_R * math.atanh(min(x, 1.0 - 1e-12))


def columns(run: dict) -> dict[str, int]:
    """Column name -> index of a run's trace (:func:`arm_selforg.core.kernels.trace_columns`)."""
    return {c: i for i, c in enumerate(run['columns'])}


def distances(trace: np.ndarray, col: dict, n: int) -> np.ndarray:
    """R_i columns of an engine trace, shape (rows, n)."""
    return np.stack([trace[:, col[f'R_{i}']] for i in range(n)], axis=1)


def series(trace: np.ndarray, col: dict, n: int, E_t=None):
    """An engine trace as the arrays of Fig. 3 (:class:`arm_selforg.figures.Series`)."""
    from ...figures import Series
    t = trace[:, col['t']]
    return Series(t=t, v_arm=trace[:, col['v_arm']], U=trace[:, col['U']],
                  f=trace[:, col['f']], following=trace[:, col['following']],
                  R=distances(trace, col, n), E_t=E_t,
                  velocities=(t, [(trace[:, col['v_alpha']], r'$v_\alpha$'),
                                  (trace[:, col['v_beta']], r'$v_\beta$')]))


def episode_stats(eps: np.ndarray, n: int, dt_sample: float, total: float) -> dict:
    """P_new, mean residence time and each object's share of the total time from episodes;
    the episodes' durations, start times and the exploration times between them (s)."""
    dur = (eps[:, 1] - eps[:, 0]) * dt_sample if len(eps) else np.zeros(0)
    explore = (eps[1:, 0] - eps[:-1, 1]) * dt_sample if len(eps) > 1 else np.zeros(0)
    share = np.zeros(n)
    for (a, b, tgt), d in zip(eps, dur):
        share[tgt] += d
    p_new = float(np.mean(eps[1:, 2] != eps[:-1, 2])) if len(eps) > 1 else float('nan')
    return {'p_new': p_new, 'episodes': int(len(eps)),
            'residence_mean_s': float(dur.mean()) if len(dur) else float('nan'),
            'durations_s': dur.astype(np.float32),
            'starts_s': (eps[:, 0] * dt_sample if len(eps) else np.zeros(0)).astype(np.float32),
            'explore_s': explore.astype(np.float32),
            'share': (share / total).tolist(),
            'targets': eps[:, 2].astype(np.int8) if len(eps) else np.zeros(0, np.int8)}


def geometric_score(trace: np.ndarray, col: dict, params, every: int) -> dict:
    """Score a trace with the geometric criterion (see the module docstring)."""
    n = params.n_targets
    R = distances(trace, col, n)
    near = np.argmin(R, axis=1)
    mask = (R.min(axis=1) < close_radius(params)) & (trace[:, col['v_arm']] < params.v_tar_max)
    tracker = FollowingTracker(n, capacity=len(mask) // 2 + 1)   # the episode rule of Eq. (9)
    tracker.update_series(mask, near)
    tracker.finish()
    out = episode_stats(tracker.episodes, n, every * params.dt, len(trace) * every * params.dt)
    out['p_close'] = tracker.p_close
    out['bias_mean'] = trace[:, [col[f'b_{i}'] for i in range(n)]].mean(axis=0).tolist()
    return out


def task_arm(task: dict):
    """The arm kind of ``task`` (:mod:`...core.arms`): its key covers the arm's code and, for a
    chain, the URDF's content (a robot name or a path in the parameters does not). Read from
    the arm's own parameters alone: the full check is the task's, when it runs."""
    p = task['params']
    return arms.module(p['arm']).kind(p)


def pack_key(task: dict) -> str:
    """Tasks with equal keys can run in one ensemble: the same steps and options, variant,
    number of objects, integrator and arm (what core.engine.Ensemble requires), and dt (a pack's
    Lyapunov renormalisation interval in steps is taken from its first task's dt)."""
    import json
    p = task['params']
    return json.dumps([task['steps'], task.get('options', {}), p.get('variant'),
                       p.get('n_targets'), p.get('integrator'), p.get('dt'),
                       task_arm(task).key], sort_keys=True,
                      default=float)


SECTION_STATE = ('cos alpha', 'sin alpha', 'cos beta', 'sin beta', 'v_alpha', 'v_beta')
"""The state at a section crossing: the angles as points on the circle, the velocities (rad/s),
then the variant's state."""


def poincare(trace: np.ndarray, col: dict, column: str, level: float, from_t: float,
             state_names) -> dict:
    """Upward crossings of ``column`` through ``level`` after ``from_t`` (s), linearly
    interpolated between trace rows: ``t`` (s) and ``state`` rows (SECTION_STATE, then the
    variant's state)."""
    t = trace[:, col['t']]
    x = trace[:, col[column]] - level
    k = np.nonzero((x[:-1] < 0) & (x[1:] >= 0) & (t[:-1] >= from_t))[0]
    w = -x[k] / (x[k + 1] - x[k])

    def at(name):
        return trace[k, col[name]] * (1 - w) + trace[k + 1, col[name]] * w
    a, b = at('alpha'), at('beta')
    rows = [np.cos(a), np.sin(a), np.cos(b), np.sin(b), at('v_alpha'), at('v_beta')] + \
        [at(s) for s in state_names]
    return {'t': t[k] + w * (t[k + 1] - t[k]), 'state': np.stack(rows, axis=1),
            'names': list(SECTION_STATE) + list(state_names)}


def ran_code(params) -> str:
    """The name of the compiled code that runs ``params`` (its variant on its arm)."""
    return build(params.variant_module, arms.of(params)).code


def compute(task: dict) -> dict:
    """Run one task (see the module docstring) and return its JSON/pickle-able result."""
    return compute_pack([task])[0]


def compute_plant(task: dict) -> dict:
    """A task with the ``plant`` option: each seed on the physical arm."""
    from ...plant.loop import run_plant
    from ...plant.mujoco_arm import PlantConfig
    cfg = PlantConfig(**task['options']['plant'])
    base = resolve_values(task['params'])
    runs, wall = [], 0.0
    for s in task['seeds']:
        r = run_plant(base.replace(seed=int(s)), cfg, int(task['steps']))
        wall += r['wall_s']
        runs.append({k: r[k] for k in ('seed', 'p_close', 'p_new', 'episodes', 'steps',
                                       'runaway', 'runaway_t', 'runaway_share',
                                       'plant_failure', 'clamps', 'limit_steps',
                                       'steps_per_s')})
    return {'runs': runs, 'arm_steps': int(task['steps']) * len(runs), 'wall_s': wall,
            'code': [ran_code(base)]}


def compute_lyapunov(tasks: list[dict]) -> list[dict]:
    """Tasks with the ``lyapunov`` option, as one ensemble of pairs."""
    from ...core.lyapunov import largest_exponent
    opts = tasks[0]['options']['lyapunov']
    plists = [[resolve_values(t['params']).replace(seed=int(s)) for s in t['seeds']]
              for t in tasks]
    plist = [p for pl in plists for p in pl]
    dt, steps = plist[0].dt, int(tasks[0]['steps'])
    renorm = max(1, int(round(float(opts['renorm_s']) / dt)))
    transient = int(round(float(opts.get('transient_s', 0.0)) / dt))
    t0 = time.perf_counter()
    runs = largest_exponent(plist, steps, d0=float(opts.get('d0', 1e-8)), renorm_steps=renorm,
                            transient_steps=transient)
    wall = time.perf_counter() - t0
    out, k = [], 0
    for pl in plists:
        out.append({'runs': runs[k:k + len(pl)], 'arm_steps': 3 * (steps + transient) * len(pl),
                    'wall_s': wall * len(pl) / len(plist),
                    'code': [ran_code(plist[0])]})
        k += len(pl)
    return out


def compute_pack(tasks: list[dict]) -> list[dict]:
    """Run tasks of one :func:`pack_key` as one ensemble; their results, in order (each as
    :func:`compute` gives it alone: an arm's numbers do not depend on its neighbours).
    Tasks with the ``plant`` option run one by one on the physical arm."""
    import numba
    numba.set_num_threads(1)    # parallelism comes from running many packs at once
    task = tasks[0]
    opts = dict(task.get('options', {}))
    if opts.get('plant'):
        return [compute_plant(t) for t in tasks]
    if opts.get('lyapunov'):
        return compute_lyapunov(tasks)
    plists = []
    for t in tasks:
        base = resolve_values(t['params'])
        plists.append([base.replace(seed=int(s)) for s in t['seeds']])
    plist = [p for pl in plists for p in pl]
    steps = int(task['steps'])
    kw = {'episode_capacity': int(opts.get('episode_capacity', 20_000))}
    if opts.get('hist_bins'):
        kw['hist_bins'] = int(opts['hist_bins'])
    geo_every = int(opts.get('geo_every', 10))
    if opts.get('trace_every'):
        kw['trace_every'] = int(opts['trace_every'])
        kw['trace_rows'] = int(opts.get('trace_rows', -(-steps // kw['trace_every'])))
    elif opts.get('geometric'):
        kw['trace_every'] = geo_every
        kw['trace_rows'] = -(-steps // geo_every)
    elif opts.get('section'):
        kw['trace_every'] = int(opts['section']['every'])
        kw['trace_rows'] = -(-steps // kw['trace_every'])
    t0 = time.perf_counter()
    results = run_many(plist, steps, batches=int(opts.get('batches', 0)), **kw)
    wall = time.perf_counter() - t0
    runs = []
    for prm, res in zip(plist, results):
        n = prm.n_targets
        eps = res.episodes
        row = {'seed': prm.seed, 'p_close': res.p_close, 'p_new': res.p_new,
               'episodes': res.n_episodes, 'truncated': res.episodes_truncated,
               'final_arm': res.final_arm.tolist(), 'final_state': res.final_state.tolist(),
               'runaway': res.runaway, 'runaway_t': res.runaway_t,
               'runaway_share': res.runaway_share, 'limit_share': res.limit_share}
        if res.batch_stats is not None:
            row['batch_stats'] = res.batch_stats
        st = episode_stats(eps, n, prm.dt, steps * prm.dt)
        row.update({'residence_mean_s': st['residence_mean_s'], 'durations_s': st['durations_s'],
                    'starts_s': st['starts_s'], 'explore_s': st['explore_s'],
                    'share': st['share'], 'targets': st['targets'],
                    'longest_s': float(st['durations_s'].max()) if len(eps) else 0.0})
        if res.hist is not None:
            row['hist'] = res.hist.astype(np.int64)
            row['hist_edges'] = res.hist_edges
        if opts.get('geometric') and res.trace is not None:
            row['geo'] = geometric_score(res.trace, res.columns, prm, kw['trace_every'])
        if opts.get('section') and res.trace is not None:
            sec = opts['section']
            row['section'] = poincare(res.trace, res.columns, sec['column'], sec['level'],
                                      sec['from_t'], prm.variant_module.state_names)
        if opts.get('trace_every') and res.trace is not None:
            row['columns'] = list(res.columns)
            row['trace'] = res.trace.astype(np.float32 if opts.get('trace_f32') else np.float64)
        runs.append(row)
    out, k = [], 0
    for pl in plists:
        out.append({'runs': runs[k:k + len(pl)], 'arm_steps': steps * len(pl),
                    'wall_s': wall * len(pl) / len(plist),
                    'code': sorted({r.code for r in results[k:k + len(pl)]})})
        k += len(pl)
    return out


def mean_sd(values) -> tuple[float, float]:
    """Mean and sample standard deviation of the finite values (NaN when none)."""
    v = np.asarray([x for x in values if x is not None and np.isfinite(x)], float)
    if not len(v):
        return float('nan'), float('nan')
    return float(v.mean()), float(v.std(ddof=1)) if len(v) > 1 else 0.0


__all__ = ['compute', 'close_radius', 'geometric_score', 'mean_sd',
           'distances', 'columns', 'series']
