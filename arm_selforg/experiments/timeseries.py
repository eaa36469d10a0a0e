"""``timeseries``: the ED time series of Fig. 3 -- v_alpha, v_beta, |v_arm|, f and U with the
following phases of Eq. (9) shaded, and the distances R_i to the n = 3 objects."""
from __future__ import annotations

import numpy as np

from ..core.config import preset
from .. import figures as pl
from .machinery.context import run_points
from .machinery.report import table
from .machinery.tasks import columns, distances, series

NAME = 'timeseries'
TITLE = 'ED time series (Fig. 3)'
WINDOW_S = 150.0
"""Length of the plotted window (s); the paper's axis is not legible, 150 s shows ~20 episodes."""
WARMUP_S = 50.0
"""Initial transient left out of the plot (the arm starts at rest far from the objects)."""


def trace_point(ctx, params, window_s=WINDOW_S, warmup_s=WARMUP_S, every=1):
    steps = int(round((warmup_s + window_s) / params.dt))
    return (params, steps, [0], {'trace_every': every, 'trace_rows': -(-steps // every)})


def run(ctx) -> str:
    params = preset('ED')
    point = trace_point(ctx, params)
    [rr] = run_points(ctx, [point], 'timeseries')
    tr, col = np.asarray(rr[0]['trace']), columns(rr[0])
    tr = tr[tr[:, col['t']] >= WARMUP_S]
    fig, axes = pl.figure(4, 1, size=(10, 9), sharex=True)
    pl.timeseries_panels(axes[:, 0], series(tr, col, params.n_targets, params.E_t))
    fig.suptitle('ED, n = 3, v_max = 0.1 m/s, seed 0 (Fig. 3); shaded: Eq. (9) holds')
    pl.save(fig, ctx.path('timeseries.png'))
    foll = tr[:, col['following']] > 0.5
    f = tr[:, col['f']]
    R = distances(tr, col, params.n_targets)
    nearest_in = [float(np.mean(R[foll].min(axis=1))) if foll.any() else float('nan')]
    rows = [['fraction of the window shaded (P_close)', f'{foll.mean():.3f}'],
            ['fraction with f < 0', f'{np.mean(f < 0):.3f}'],
            ['fraction with f < 0 inside shaded phases', '1.000 (part of Eq. (9))'],
            ['mean |v_arm| shaded / unshaded (m/s)',
             f'{tr[foll, col["v_arm"]].mean():.3f} / {tr[~foll, col["v_arm"]].mean():.3f}'],
            ['mean nearest R_i while shaded (m)', f'{nearest_in[0]:.3f}'],
            ['max f, min f (1/s)', f'{f.max():.2f}, {f.min():.2f}']]
    ctx.write_csv('timeseries.csv', ['t', 'v_alpha', 'v_beta', 'v_arm', 'f', 'U', 'following']
                  + [f'R_{i + 1}' for i in range(params.n_targets)],
                  [[*(tr[k, col[c]] for c in ('t', 'v_alpha', 'v_beta', 'v_arm', 'f', 'U',
                                              'following')), *R[k]]
                   for k in range(0, len(tr), 10)])
    return '\n'.join([
        '## Time series, ED (Fig. 3)', '',
        f'Seed 0, t = {WARMUP_S:.0f} ... {WARMUP_S + WINDOW_S:.0f} s (the first {WARMUP_S:.0f} '
        's, the start from rest, are left out). Files: `timeseries.png`, `timeseries.csv` '
        '(every 10th step).', '',
        table(['quantity', 'value'], rows), '',
        'As in the paper: laminar following phases (small, smooth velocities, the hand on one '
        'object, f < 0) alternate with irregular explorative phases with large angular '
        'velocities. f drops fast to negative values when the hand reaches an object and '
        'recovers slowly (tau_f df0/dt = E_t - U with U < E_t); the arm leaves some time after '
        'f has turned positive, the lag the paper mentions. The seed and the window are ours, '
        'so the sequence of objects differs from the paper\'s plot; only its character can be '
        'compared.'])
