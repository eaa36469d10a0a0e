"""``residence``: how long the arm stays with an object and how long it explores in between.

For ED, TP and AT at the paper's scheme (Euler dt = 0.01, n = 3, M-PV) the episodes are
scored with the ``gap`` criterion (``criterion``: gaps shorter than tau_gap merged, so that
flicker of Eq. (9) does not dominate) and, for comparison, with eq9 itself (the ``table``
runs). Residence times are the episodes' durations, exploration times the gaps between
consecutive episodes. For each: the distribution on log axes, mean (seed standard error),
median, coefficient of variation (1 for an exponential) and the mean excess
e(u) = E[X - u | X > u] at the 50th and 90th percentiles (constant for an exponential tail,
growing for a heavier one, shrinking for a lighter one); and the transition matrix between
consecutive episodes' objects. Episodes that start after a run's runaway (TP's trap,
``core/stability.py``) are left out.
"""
from __future__ import annotations

import math

import numpy as np

from ..core.params import TAU_GAP
from ..stats import seed_spread, standard_error
from .. import figures as pl
from .machinery.context import run_points
from .machinery.report import table
from .table import VARIANTS, paper_points

NAME = 'residence'
TITLE = 'Residence and exploration times, their tails, the transitions between objects'
CRITERIA = ('gap', 'eq9')
QUANTILES = (0.5, 0.9)
"""Where the mean excess is taken (quantiles of the pooled times)."""


def untrapped(run: dict) -> np.ndarray:
    """Mask of the run's episodes that start before its runaway (all when none)."""
    starts = np.asarray(run['starts_s'], float)
    return starts < run['runaway_t'] if run['runaway'] else np.ones(len(starts), bool)


def times(runs: list[dict]) -> tuple[list[np.ndarray], list[np.ndarray], np.ndarray]:
    """Per run: residence times, exploration times (s) of the untrapped episodes; and the
    pooled transition counts between consecutive episodes' objects."""
    res, exp, n = [], [], 0
    pairs = []
    for r in runs:
        keep = untrapped(r)
        d = np.asarray(r['durations_s'], float)[keep]
        g = np.asarray(r['explore_s'], float)[keep[1:]] if len(keep) > 1 else np.zeros(0)
        t = np.asarray(r['targets'], int)[keep]
        res.append(d)
        exp.append(g)
        pairs.append(np.stack([t[:-1], t[1:]], 1) if len(t) > 1 else np.zeros((0, 2), int))
        n = max(n, len(r['share']))
    counts = np.zeros((n, n), np.int64)
    for p in pairs:
        np.add.at(counts, (p[:, 0], p[:, 1]), 1)
    return res, exp, counts


def fast_switches(runs: list[dict], below: float) -> tuple[int, int]:
    """(gaps shorter than ``below`` s, of those followed by another object): the switches a
    gap criterion with tau_gap = ``below`` would merge away."""
    short = other = 0
    for r in runs:
        keep = untrapped(r)
        t = np.asarray(r['targets'], int)[keep]
        g = np.asarray(r['explore_s'], float)[keep[1:]][:max(len(t) - 1, 0)]
        s = g < below
        short += int(s.sum())
        other += int((s & (t[1:] != t[:-1])).sum())
    return short, other


def mean_excess(x: np.ndarray, q: float) -> tuple[float, float, int]:
    """e(u) at u = the q-quantile of x: mean and standard error of X - u over X > u, count."""
    if len(x) < 10:
        return math.nan, math.nan, 0
    u = float(np.quantile(x, q))
    ex = x[x > u] - u
    if len(ex) < 2:
        return math.nan, math.nan, len(ex)
    return float(ex.mean()), standard_error(ex), len(ex)


def describe(per_run: list[np.ndarray]) -> dict:
    """The numbers of one kind of time (see the module docstring)."""
    x = np.concatenate(per_run) if per_run else np.zeros(0)
    means = seed_spread([float(a.mean()) for a in per_run if len(a)])
    out = {'count': int(len(x)), 'mean': float(x.mean()) if len(x) else math.nan,
           'mean_se': means['se'], 'median': float(np.median(x)) if len(x) else math.nan,
           'cv': float(x.std() / x.mean()) if len(x) and x.mean() > 0 else math.nan,
           'below_1s': float(np.mean(x < 1.0)) if len(x) else math.nan}
    for q in QUANTILES:
        e, se, k = mean_excess(x, q)
        out[f'excess_q{int(q * 100)}'] = (e, se, k)
    e1, s1, _ = out[f'excess_q{int(QUANTILES[0] * 100)}']
    e2, s2, _ = out[f'excess_q{int(QUANTILES[1] * 100)}']
    diff = e2 - e1
    err = math.hypot(s1, s2)
    out['tail'] = ('n/a' if not math.isfinite(diff) else
                   'e(u) constant: exponential-like' if abs(diff) <= 2 * err else
                   'e(u) grows: heavier than exponential' if diff > 0 else
                   'e(u) falls: lighter than exponential')
    return out


def log_hist(ax, x: np.ndarray, colour, style, text):
    """Density on log-log axes with logarithmic bins."""
    x = x[x > 0]
    if len(x) < 2:
        return
    edges = np.geomspace(max(x.min(), 1e-3), x.max() * 1.0001, 30)
    h, _ = np.histogram(x, edges)
    dens = h / (len(x) * np.diff(edges))
    mid = np.sqrt(edges[1:] * edges[:-1])
    ok = h > 0
    ax.loglog(mid[ok], dens[ok], style, color=colour, ms=3, lw=1, label=text)


def compute(ctx) -> dict:
    """Per (criterion, variant) in ``out``: residence and exploration statistics
    (:func:`describe`), short gaps, transition counts and matrix, runaway runs; ``_res``,
    ``_exp`` all residence and exploration times (s)."""
    seeds = ctx.seeds(32, 2)
    pts, owner = [], []
    for c in CRITERIA:
        for prm, steps, sd, opts in paper_points(ctx, seeds=seeds):
            pts.append((prm if c == 'eq9' else prm.replace(criterion=c), steps, sd, opts))
            owner.append((c, prm.variant))
    runs = run_points(ctx, pts, 'residence')
    seconds = pts[0][1] * pts[0][0].dt
    out = {}
    for (c, v), rr in zip(owner, runs):
        res, exp, counts = times(rr)
        P = counts / np.maximum(counts.sum(axis=1, keepdims=True), 1)
        out[(c, v)] = {'residence': describe(res), 'exploration': describe(exp),
                       'short_gaps': fast_switches(rr, TAU_GAP),
                       'transitions': counts.tolist(), 'transition_matrix': P.tolist(),
                       'runaway_runs': sum(1 for r in rr if r['runaway']),
                       '_res': np.concatenate(res), '_exp': np.concatenate(exp)}
    return {'seeds': seeds, 'seconds': seconds, 'out': out}


def tables(result: dict) -> tuple[list, list, list]:
    """(the time rows, the transition rows, the CSV rows) of the result."""
    rows, trans_rows, csv = [], [], []
    for (c, v), r in result['out'].items():
        for kind in ('residence', 'exploration'):
            d = r[kind]
            e1, e2 = d['excess_q50'], d['excess_q90']
            rows.append([c, v, kind, str(d['count']), f"{d['mean']:.2f} ± {d['mean_se']:.2f}",
                         f"{d['median']:.2f}", f"{d['cv']:.2f}",
                         f'{e1[0]:.2f} ± {e1[1]:.2f}', f'{e2[0]:.2f} ± {e2[1]:.2f}', d['tail']])
            csv.append([c, v, kind, d['count'], d['mean'], d['mean_se'], d['median'], d['cv'],
                        e1[0], e1[1], e2[0], e2[1], d['tail']])
        counts, P = np.asarray(r['transitions']), np.asarray(r['transition_matrix'])
        n = counts.shape[0]
        stay = float(np.trace(counts) / counts.sum()) if counts.sum() else math.nan
        trans_rows.append([c, v, '; '.join(' '.join(f'{P[i, j]:.2f}' for j in range(n))
                                           for i in range(n)),
                           str(int(counts.sum())), f'{stay:.3f}', f'{1 - stay:.3f}'])
    return rows, trans_rows, csv


def figure(result: dict, path: str) -> str:
    """residence.png: densities of both times (gap, eq9), survival functions (gap)."""
    out, seeds, seconds = result['out'], result['seeds'], result['seconds']
    fig, axes = pl.figure(2, len(VARIANTS), size=(13, 7.5))
    for j, v in enumerate(VARIANTS):
        ax = axes[0, j]
        for c, style in (('gap', 'o-'), ('eq9', 'x:')):
            r = out[(c, v)]
            log_hist(ax, r['_res'], pl.BLUE, style, f'residence ({c})')
            log_hist(ax, r['_exp'], pl.RED, style, f'exploration ({c})')
        ax.set_title(f'{v}: densities (1/s), log bins', fontsize=10)
        ax.set_xlabel('time (s)')
        ax.grid(alpha=0.3, which='both')
        if j == 0:
            ax.legend(fontsize=7)
        ax = axes[1, j]
        r = out[('gap', v)]
        for key, colour, text in (('_res', pl.BLUE, 'residence'),
                                  ('_exp', pl.RED, 'exploration')):
            x = np.sort(r[key])
            if not len(x):
                continue
            ccdf = 1.0 - np.arange(len(x)) / len(x)
            ax.semilogy(x, ccdf, color=colour, lw=1.2, label=f'{text} (gap)')
            grid = np.linspace(0, x.max(), 100)
            ax.semilogy(grid, np.exp(-grid / x.mean()), ':', color=colour, lw=1,
                        label=f'exp(-t / {x.mean():.1f} s)')
        ax.set_ylim(0.5 / max(len(r['_res']), 1), 1.1)
        ax.set_title(f'{v}: P(time > t), gap criterion', fontsize=10)
        ax.set_xlabel('t (s)')
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle(f'Euler dt = 0.01, {len(seeds)} seeds x {seconds:.0f} s per variant', fontsize=10)
    return pl.save(fig, path)


def findings(result: dict) -> list[str]:
    """One line per variant: the gap criterion's times against eq9's."""
    out = result['out']
    finding = []
    for v in VARIANTS:
        g, e = out[('gap', v)], out[('eq9', v)]
        finding.append(
            f"- {v}: with gap, {g['residence']['count']} residences of mean "
            f"{g['residence']['mean']:.2f} ± {g['residence']['mean_se']:.2f} s "
            f"({g['residence']['below_1s']:.0%} of them shorter than 1 s; CV "
            f"{g['residence']['cv']:.2f}, tail {g['residence']['tail']}) and explorations of "
            f"mean {g['exploration']['mean']:.2f} ± {g['exploration']['mean_se']:.2f} s (CV "
            f"{g['exploration']['cv']:.2f}, tail {g['exploration']['tail']}); eq9 cuts the "
            f"same runs into {e['residence']['count']} residences of mean "
            f"{e['residence']['mean']:.2f} s with median exploration "
            f"{e['exploration']['median']:.2f} s (flicker); of eq9's "
            f"{e['short_gaps'][0]} gaps shorter than {TAU_GAP:g} s, {e['short_gaps'][1]} "
            f"({e['short_gaps'][1] / max(e['short_gaps'][0], 1):.1%}) lead to another object "
            '(switches the gap criterion merges away).')
    return finding


def run(ctx) -> str:
    result = compute(ctx)
    out, seeds, seconds = result['out'], result['seeds'], result['seconds']
    rows, trans_rows, csv = tables(result)
    ctx.write_csv('residence.csv', ['criterion', 'variant', 'kind', 'count', 'mean_s',
                                    'mean_se_s', 'median_s', 'cv', 'excess_q50_s',
                                    'excess_q50_se_s', 'excess_q90_s', 'excess_q90_se_s',
                                    'tail'], csv)
    ctx.write_json('residence.json', {
        'seeds': seeds, 'seconds': seconds, 'criteria': CRITERIA,
        'results': [{'criterion': c, 'variant': v, **{k: x for k, x in r.items()
                                                      if not k.startswith('_')}}
                    for (c, v), r in out.items()]})
    figure(result, ctx.path('residence.png'))
    return '\n'.join([
        '## Residence and exploration times', '',
        f'ED, TP, AT presets at Euler dt = 0.01 (n = 3, M-PV), {len(seeds)} seeds x '
        f'{seconds:.0f} s each (the `table` runs), scored with the gap criterion (tau_gap = '
        '1 s, docs/CHOICES.md) and with eq9. Residence: an episode\'s duration; exploration: '
        'the time between two consecutive episodes. Mean ± standard error over the seeds\' '
        'means; CV = sd / mean (1 for an exponential); mean excess e(u) = E[X - u | X > u] '
        'at the 50th and 90th percentiles with its standard error: equal within 2 s.e. '
        '"exponential-like", growing "heavier", shrinking "lighter". Episodes after a run\'s '
        'runaway are left out (runaway runs: ' + ', '.join(
            f"{v} {out[('gap', v)]['runaway_runs']}" for v in VARIANTS) + ' of '
        f'{len(seeds)}). Files: `residence.png`, `residence.csv`, `residence.json`.', '',
        table(['criterion', 'variant', 'time', 'count', 'mean (s)', 'median (s)', 'CV',
               'e(q50) (s)', 'e(q90) (s)', 'tail'], rows), '',
        'Transitions between the objects of consecutive episodes (row i: from object i; '
        'objects in index order; the diagonal is a return to the same object, 1 - P_new):', '',
        table(['criterion', 'variant', 'P(next = j | i), rows i', 'pairs', 'same object',
               'new object'], trans_rows), '',
        *findings(result)])
