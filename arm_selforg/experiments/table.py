"""``table``: P_close and P_new for ED, TP and AT with the paper's parameters (n = 3, M-PV).

Paper (section "Robustness with respect to parameter changes"): P_close = 0.44/0.69/0.44,
P_new = 0.17/0.07/0.14 for ED/TP/AT.
"""
from __future__ import annotations

from ..core.config import preset
from ..stats import batch_means, seed_spread
from .paper import PAPER_RESULTS
from .. import figures as pl
from .machinery.context import pm, run_points, stat
from .machinery.report import table

NAME = 'table'
TITLE = 'P_close and P_new for ED, TP, AT (paper: 0.44/0.69/0.44 and 0.17/0.07/0.14)'
VARIANTS = ('ED', 'TP', 'AT')
HIST_BINS = 80
BATCHES = 20
"""Batches per run for the batch-means standard errors (stats.py)."""
PAPER_ROUNDING = 0.005
"""The paper gives two decimals: its value is known to +- 0.005."""


def paper_points(ctx, dt: float = 0.01, integrator: str = 'euler', seeds=None):
    """The three paper variants for the same physical time as 1e6 steps at dt = 0.01 (1e5
    steps in --quick), rho(R_i) histogram included (shared with ``distance`` and
    ``convergence``: equal tasks are computed once)."""
    base_steps = ctx.steps(1_000_000, 100_000)
    steps = int(round(base_steps * 0.01 / dt))
    seeds = seeds if seeds is not None else ctx.seeds(32, 2)
    return [(preset(v, dt=dt, integrator=integrator), steps, seeds,
             {'hist_bins': HIST_BINS, 'batches': BATCHES}) for v in VARIANTS]


def run(ctx) -> str:
    points = paper_points(ctx)
    runs = run_points(ctx, points, 'table')
    rows, csv, gaps, beyond, trapped = [], [], [], [], []
    for (params, steps, seeds, _), rr in zip(points, runs):
        v = params.variant
        pc, pn, ne = stat(rr, 'p_close'), stat(rr, 'p_new'), stat(rr, 'episodes')
        res = stat(rr, 'residence_mean_s')
        paper = PAPER_RESULTS[v]
        bm = batch_means([r['batch_stats'] for r in rr], params.dt)
        se = {'P_close': (seed_spread([r['p_close'] for r in rr])['se'], bm['p_close_se']),
              'P_new': (seed_spread([r['p_new'] for r in rr])['se'], bm['p_new_se'])}
        rows.append([v, f"{paper['p_close']:.2f}", pm(*pc),
                     f"{se['P_close'][0]:.4f} / {se['P_close'][1]:.4f}",
                     f"{paper['p_new']:.2f}", pm(*pn),
                     f"{se['P_new'][0]:.4f} / {se['P_new'][1]:.4f}", f'{ne[0]:.0f}',
                     f'{res[0]:.2f}', str(sum(1 for r in rr if r['runaway']))])
        for key, (m, sd) in (('P_close', pc), ('P_new', pn)):
            ref = paper[key.lower()]
            s = max(se[key])
            if s > 0 and abs(m - ref) - PAPER_ROUNDING > 2 * s:
                beyond.append(f'{v} {key} ({m - ref:+.3f})')
            gaps.append(f'{v} {key}: ours - paper = {m - ref:+.3f} '
                        f'({abs(m - ref) / s:.1f} standard errors of our mean)'
                        if s > 0 else f'{v} {key}: ours - paper = {m - ref:+.3f}')
        clean = [r for r in rr if not r['runaway']]
        if len(clean) < len(rr):
            cp, cn = stat(clean, 'p_close'), stat(clean, 'p_new')
            trapped.append(f'{v} without its {len(rr) - len(clean)} runaway runs: P_close '
                           f'{pm(*cp)} ({"higher" if cp[0] > pc[0] else "lower"} than with '
                           f'them), P_new {pm(*cn)}')
        for r in rr:
            csv.append([v, r['seed'], steps, r['p_close'], r['p_new'], r['episodes'],
                        r['residence_mean_s']])
    ctx.write_csv('table.csv', ['variant', 'seed', 'steps', 'p_close', 'p_new', 'episodes',
                                'residence_mean_s'], csv)
    fig, ax = pl.figure(1, 2, size=(9, 3.6))
    for j, key in enumerate(('p_close', 'p_new')):
        a = ax[0, j]
        for k, ((params, *_), rr) in enumerate(zip(points, runs)):
            vals = [r[key] for r in rr]
            a.plot([k + 0.1 * ((i % 5) - 2) / 2 for i in range(len(vals))], vals, 'o',
                   color=pl.BLUE, alpha=0.6, ms=4, label='our runs' if k == 0 else None)
            a.plot([k], [PAPER_RESULTS[params.variant][key]], '*', color=pl.RED, ms=13,
                   mec='k', label='paper' if k == 0 else None)
        a.set_xticks(range(len(points)), [p[0].variant for p in points])
        a.set_ylabel({'p_close': '$P_{close}$', 'p_new': '$P_{new}$'}[key])
        a.set_ylim(0, 0.85 if key == 'p_close' else 0.4)
        a.grid(alpha=0.3)
        a.legend(fontsize=8)
    fig.suptitle(f'Eq. (9) statistics, n = 3, M-PV, {points[0][1]:.0e} steps per run')
    pl.save(fig, ctx.path('table.png'))
    steps = points[0][1]
    md = ['## Table: P_close and P_new for ED, TP, AT', '',
          f'{len(points[0][2])} seeds per variant, {steps:.0e} steps of dt = 0.01 s each '
          f'(explicit Euler, n = 3, M-PV, v_max = 0.1 m/s); mean ± seed standard deviation, '
          'then the standard error of the mean two ways: from the seeds (sd / sqrt(seeds)) and '
          f'from batch means ({BATCHES} batches per run, pooled; `stats.py`), which '
          'respect the correlation within a run and agree with the seeds\' when the runs are '
          'long enough. Distances to the paper use the larger of the two. '
          'Files: `table.png`, `table.csv`.', '',
          table(['variant', 'paper P_close', 'our P_close', 's.e. seeds / batches',
                 'paper P_new', 'our P_new', 's.e. seeds / batches', 'episodes per run',
                 'mean episode (s)', 'runaway runs'], rows), '',
          'Distance to the paper: ' + '; '.join(gaps) + '.', '',
          'More than 2 standard errors outside the paper\'s rounding interval (its value '
          f'± {PAPER_ROUNDING}): ' + (', '.join(beyond) if beyond else 'none') + '.' +
          (' Runaway runs (`trap` section): ' + '; '.join(trapped) + '.'
           if trapped else ''), '',
          'Why they differ where they do: the paper gives two decimals and no error bars, so '
          'only a gap beyond its rounding and our standard errors (above) is a disagreement. '
          'P_new depends on details the paper leaves open -- '
          'how an episode\'s target is assigned '
          '(we take the object nearest most often) and, mainly, what counts as one episode: '
          'Eq. (9) flickers when |v_arm| crosses v_tar_max, which splits one visit into '
          'several episodes on the same object, and every such pair counts as "not new"; '
          'the initial state and the object start positions are not given either. Our '
          'definitions are in docs/CHOICES.md. Larger gaps in '
          'P_close follow from the time step: the paper\'s explicit Euler at dt = 0.01 is not '
          'converged (section "Time-step convergence").']
    return '\n'.join(md)
