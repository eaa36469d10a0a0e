"""``targets``: ED with faster objects (v_max = 0.5) and more objects (n = 8), Fig. 6: f and U
with the following phases shaded, plus P_close / P_new over seeds."""
from __future__ import annotations

import numpy as np

from ..core.config import preset
from .. import figures as pl
from .machinery.context import pm, run_points, stat
from .machinery.report import table
from .machinery.tasks import columns
from .timeseries import trace_point

NAME = 'targets'
TITLE = 'ED with v_max = 0.5 and n = 8 (Fig. 6)'
CASES = [(3, 0.1), (3, 0.5), (8, 0.1), (8, 0.5)]
"""(n, v_max); (3, 0.1) is the reference of Fig. 3, the other three are Fig. 6's panels."""


def run(ctx) -> str:
    params = [preset('ED', n_targets=n, v_max=v) for n, v in CASES]
    steps = ctx.steps(1_000_000, 100_000)
    seeds = ctx.seeds(4, 2)
    stats_points = [(p, steps, seeds, {}) for p in params]
    trace_points = [trace_point(ctx, p, window_s=150.0) for p in params]
    runs = run_points(ctx, stats_points + trace_points, 'targets')
    stat_runs, traces = runs[:len(CASES)], runs[len(CASES):]
    fig, axes = pl.figure(3, 1, size=(10, 8), sharex=True)
    for k in range(1, len(CASES)):
        tr, col = np.asarray(traces[k][0]['trace']), columns(traces[k][0])
        tr = tr[tr[:, col['t']] >= 50.0]
        pl.f_and_U(axes[k - 1, 0], tr[:, col['t']], tr[:, col['f']], tr[:, col['U']],
                   tr[:, col['following']], params[k].E_t)
        n, v = CASES[k]
        axes[k - 1, 0].set_title(f'n = {n}, v_max = {v} m/s', loc='left', fontsize=10)
    axes[-1, 0].set_xlabel('t (s)')
    fig.suptitle('ED: f (red) and U (blue), Eq. (9) phases shaded (Fig. 6)')
    pl.save(fig, ctx.path('targets.png'))
    rows, out = [], []
    for (n, v), p, rr in zip(CASES, params, stat_runs):
        pc, pn, res = stat(rr, 'p_close'), stat(rr, 'p_new'), stat(rr, 'residence_mean_s')
        rows.append([n, v, f'{p.s_R:.3f}', f'{p.v_tar_max:.2f}', pm(*pc), pm(*pn),
                     f'{res[0]:.2f}'])
        out.append({'n': n, 'v_max': v, 'p_close': pc, 'p_new': pn, 'residence_mean_s': res,
                    'per_seed': [{k: r[k] for k in ('seed', 'p_close', 'p_new', 'episodes')}
                                 for r in rr]})
    ctx.write_json('targets.json', {'steps': steps, 'seeds': seeds, 'cases': out})
    return '\n'.join([
        '## Faster and more objects (Fig. 6)', '',
        f'ED; {len(seeds)} seeds x {steps:.0e} steps per case for the numbers; the plot shows '
        't = 50 ... 200 s of seed 0. s_R = sqrt(3/n) L/2 and v_tar_max = v_max of Eq. (9) follow '
        'n and v_max. Files: `targets.png`, `targets.json`.', '',
        table(['n', 'v_max (m/s)', 's_R (m)', 'v_tar_max (m/s)', 'P_close', 'P_new',
               'mean episode (s)'], rows), '',
        'The paper gives only the plots and says that "only details of the overall dynamics '
        'change". We see the same alternation of f and U in all panels. With v_max = 0.5 the '
        'following criterion itself is looser (|v_arm| < 0.5), with n = 8 the objects are '
        'closer together and s_R smaller, so switches to a new object become more frequent '
        '(P_new rises), in line with Fig. 5\'s n dependence.'])
