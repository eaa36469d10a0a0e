"""One-at-a-time parameter sweeps around the ED reference (used by ``sweep-global`` and
``sweep-ed``): every point is an independent task (a few seeds each).

The sweeps run with the context's scheme (``experiments --integrator rk4 --dt X``; default the
paper's Euler dt = 0.01) over the same physical time; with another scheme the Euler dt = 0.01
sweep is run (or taken from the cache) beside it and :func:`trends` says which of the paper's
trends survive."""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

from ..paper import PAPER_RESULTS
from ... import figures as pl
from ...stats import batch_means, range_quantile
from .context import REFERENCE_SCHEME, run_points, stat
from .report import table

BATCHES = 20
"""Batches per run for the points' batch-means errors (stats.py)."""


@dataclass
class Sweep:
    key: str                      # column name in the CSV
    label: str                    # axis label
    values: list                  # swept values
    ref: float                    # reference value (the paper's)
    build: Callable               # value -> Params
    alt: tuple | None = None      # (legend, build) for a second series in the same panel
    claims: tuple = (None, None)  # the paper's trend of (P_close, P_new): 'up', 'down',
    #                               'flat', 'moderate' (max/min < 1.5) or None (no claim)


def scheme_label(method: str, dt: float) -> str:
    return f'{"RK4" if method == "rk4" else "Euler"} dt = {dt:g}'


def point_se(runs, dt: float, key: str) -> float:
    """A point's standard error of ``key``: batch means when its batches are long enough,
    else the seed spread / sqrt(seeds)."""
    if all('batch_stats' in r for r in runs):
        se = batch_means([r['batch_stats'] for r in runs], dt)[f'{key}_se']
        if math.isfinite(se):
            return se
    m, sd = stat(runs, key)
    return sd / math.sqrt(len(runs)) if len(runs) > 1 else math.nan


def run_sweeps(ctx, name: str, sweeps: list[Sweep], title: str) -> tuple[list, list]:
    """Run and plot the sweeps with the context's scheme (and the reference scheme beside it
    when they differ: series 'ref', 'ref-alt' of ``res``); returns (csv rows, [markdown
    table, steps, seeds, res, trends markdown or '']). ``res[(sweep, series)]``: rows
    (value, (P_close mean, sd), (P_new mean, sd), P_close s.e., P_new s.e.)."""
    method, dt = ctx.scheme
    schemes = [('', (method, dt))] + \
        ([('ref', REFERENCE_SCHEME)] if (method, dt) != REFERENCE_SCHEME else [])
    steps = ctx.steps(1_000_000, 100_000)
    seeds = ctx.seeds(4, 2)
    points, where = [], []
    for tag, (m, h) in schemes:
        n_steps = int(round(steps * REFERENCE_SCHEME[1] / h))     # the same physical time
        for j, sw in enumerate(sweeps):
            alt = [('alt', sw.alt[1])] if sw.alt else []
            for series, build in [('main', sw.build)] + alt:
                for v in sw.values:
                    params = build(v).replace(integrator=m, dt=h)
                    points.append((params, n_steps, seeds, {'batches': BATCHES}))
                    where.append((j, series if not tag else
                                  ('ref' if series == 'main' else 'ref-alt'), v))
    runs = run_points(ctx, points, name)
    res: dict = {}
    runaway: dict = {}
    csv = []
    for (j, series, v), rr, (params, *_rest) in zip(where, runs, points):
        pc, pn = stat(rr, 'p_close'), stat(rr, 'p_new')
        res.setdefault((j, series), []).append((v, pc, pn, point_se(rr, params.dt, 'p_close'),
                                                point_se(rr, params.dt, 'p_new')))
        bad = sum(1 for r in rr if r['runaway'])
        if bad:
            runaway.setdefault((j, series), []).append(f'{v:g}: {bad} of {len(rr)}')
        csv.append([sweeps[j].key, series, params.integrator, params.dt, v, pc[0], pc[1],
                    res[(j, series)][-1][3], pn[0], pn[1], res[(j, series)][-1][4],
                    stat(rr, 'episodes')[0], len(rr), _rest[0], bad])
    cols = 2
    rows_n = -(-len(sweeps) // cols)
    fig, axes = pl.figure(rows_n, cols, size=(10, 3.6 * rows_n))
    paper = PAPER_RESULTS['ED']
    md_rows = []
    for j, sw in enumerate(sweeps):
        ax = axes[j // cols, j % cols]
        data = res[(j, 'main')]
        x = [d[0] for d in data]
        pl.sweep_panel(ax, x, [d[1][0] for d in data], [d[1][1] for d in data],
                       [d[2][0] for d in data], [d[2][1] for d in data], sw.label, sw.ref,
                       paper['p_close'], paper['p_new'])
        if sw.alt:
            alt = res[(j, 'alt')]
            ax.plot(x, [d[1][0] for d in alt], 'o--', mfc='none', color=pl.RED, ms=5,
                    label=f'$P_{{close}}$, {sw.alt[0]}')
            ax.plot(x, [d[2][0] for d in alt], '^--', mfc='none', color=pl.GREEN, ms=5,
                    label=f'$P_{{new}}$, {sw.alt[0]}')
        if (j, 'ref') in res:
            ref = res[(j, 'ref')]
            ax.plot(x, [d[1][0] for d in ref], '-', color=pl.GREY, lw=1,
                    label=f'$P_{{close}}$, {scheme_label(*REFERENCE_SCHEME)}')
            ax.plot(x, [d[2][0] for d in ref], '--', color=pl.GREY, lw=1,
                    label=f'$P_{{new}}$, {scheme_label(*REFERENCE_SCHEME)}')
        ax.legend(fontsize=7, loc='best')
        lo, hi = data[0], data[-1]
        md_rows.append([sw.label, f'{sw.values[0]:g} ... {sw.values[-1]:g} ({len(sw.values)})',
                        f'{sw.ref:g}',
                        f'{lo[1][0]:.2f} → {hi[1][0]:.2f}', f'{lo[2][0]:.2f} → {hi[2][0]:.2f}',
                        f'{max(d[1][1] for d in data):.3f} / {max(d[2][1] for d in data):.3f}',
                        ', '.join(runaway.get((j, 'main'), [])) or 'none'])
        if sw.alt:
            alt = res[(j, 'alt')]
            md_rows.append([f'{sw.label}, {sw.alt[0]}', '(same values)', f'{sw.ref:g}',
                            f'{alt[0][1][0]:.2f} → {alt[-1][1][0]:.2f}',
                            f'{alt[0][2][0]:.2f} → {alt[-1][2][0]:.2f}',
                            f'{max(d[1][1] for d in alt):.3f} / '
                            f'{max(d[2][1] for d in alt):.3f}',
                            ', '.join(runaway.get((j, 'alt'), [])) or 'none'])
    for k in range(len(sweeps), rows_n * cols):
        axes[k // cols, k % cols].axis('off')
    fig.suptitle(f'{title}, {scheme_label(method, dt)}; {len(seeds)} seeds x '
                 f'{steps * REFERENCE_SCHEME[1]:.0f} s per point, bars: seed s.d.; '
                 'stars: paper at the reference', fontsize=10)
    pl.save(fig, ctx.path(f'{name}.png'))
    ctx.write_csv(f'{name}.csv', ['parameter', 'series', 'integrator', 'dt', 'value',
                                  'p_close', 'p_close_sd', 'p_close_se', 'p_new', 'p_new_sd',
                                  'p_new_se', 'episodes_mean', 'seeds', 'steps',
                                  'runaway_runs'], csv)
    header = ['parameter', 'swept range (points)', 'reference', 'P_close first → last',
              'P_new first → last', 'largest seed s.d. P_close / P_new',
              'runaway runs (value: runs)']
    trend_md = trends(sweeps, res, (method, dt)) if len(schemes) > 1 else ''
    return csv, [table(header, md_rows), steps, seeds, res, trend_md]


def trend(data, claim: str | None, col: int) -> tuple[str, bool | None]:
    """The trend of column ``col`` (1: P_close, 2: P_new) of a sweep's rows, and whether it is
    the paper's ``claim``: up/down = last - first beyond 2 s.e. (the two points' errors
    combined); flat = the range of the means within the 95 % range of as many means with no
    effect (:func:`range_quantile` times the largest s.e.); moderate = max/min < 1.5."""
    means = [d[col][0] for d in data]
    ses = [d[col + 2] for d in data]
    change = means[-1] - means[0]
    se = math.hypot(ses[0], ses[-1])
    word = 'up' if change > 2 * se else 'down' if change < -2 * se else 'no change'
    text = f'{means[0]:.2f} → {means[-1]:.2f} (± {se:.3f}, {word})'
    if claim in ('up', 'down'):
        return text, word == claim
    if claim == 'flat':
        q, spread = range_quantile(len(means)), max(means) - min(means)
        ok = spread <= q * max(ses)
        return text + f', range {spread:.2f} vs {q * max(ses):.3f}', ok
    if claim == 'moderate':
        ratio = max(means) / min(means) if min(means) > 0 else math.inf
        return text + f', max/min x{ratio:.1f}', ratio < 1.5
    return text, None


VERDICTS = {(True, True): 'survives', (True, False): 'does not survive',
            (False, True): 'holds only here', (False, False): 'holds with neither'}
"""(the trend holds at the reference scheme, at the new one) -> the verdict."""


def trends(sweeps: list[Sweep], res: dict, scheme: tuple) -> str:
    """Per sweep and statistic: the paper's trend, ours at the reference scheme and at
    ``scheme``, and whether it survives there."""
    rows = []

    def mark(ok):
        return '' if ok is None else ' ✓' if ok else ' ✗'
    for j, sw in enumerate(sweeps):
        for series, label in [('main', sw.label)] + ([('alt', f'{sw.label}, {sw.alt[0]}')]
                                                     if sw.alt else []):
            ref_key = 'ref' if series == 'main' else 'ref-alt'
            for col, (stat_name, claim) in enumerate(zip(('P_close', 'P_new'), sw.claims), 1):
                ref_text, ref_ok = trend(res[(j, ref_key)], claim, col)
                new_text, new_ok = trend(res[(j, series)], claim, col)
                verdict = VERDICTS[(ref_ok, new_ok)] if claim else 'no claim'
                rows.append([label, stat_name, claim or '-', ref_text + mark(ref_ok),
                             new_text + mark(new_ok), verdict])
    return table(['sweep', 'statistic', 'paper', scheme_label(*REFERENCE_SCHEME),
                  scheme_label(*scheme), 'paper\'s trend with ' + scheme_label(*scheme)],
                 rows)
