"""``criterion``: which following criterion gives P_close and P_new that converge in dt.

The paper's Eq. (9) flickers: its clause |v_arm| < v_tar_max switches on and off while the
arm sits on one object, and the number of such flickers depends on the scheme and on dt. For
each criterion of the metrics (``criterion`` eq9, hysteresis, gap; docs/CHOICES.md,
"Following criterion") we rerun the ``convergence`` settings (Euler dt = 0.01, 0.005,
0.0025, 0.001 and RK4 0.01, the same physical time each, the same seeds and objects) and ask
whether the settings agree within their batch-means errors (a chi-square of the five values
about their weighted mean), whether ED, TP, AT keep the paper's ordering, and how many
episodes are re-entries of the same object after a gap shorter than 1 s (flicker).

The criterion is a metric: the dynamics (and the runs' trajectories) are the same for every
criterion, so the differences between criteria at one setting are differences of bookkeeping.
"""
from __future__ import annotations

import math

import numpy as np

from .. import figures as pl
from ..core.names import CRITERIA
from ..stats import batch_means, chi2_cdf_even
from .machinery.context import run_points, setting_label
from .machinery.report import table
from .table import VARIANTS, paper_points

NAME = 'criterion'
TITLE = 'A following criterion that converges in dt (eq9, hysteresis, gap)'
SETTINGS = [('euler', 0.01), ('euler', 0.005), ('euler', 0.0025), ('euler', 0.001),
            ('rk4', 0.01)]
FLICKER_S = 1.0
"""A re-entry of the same object after a gap shorter than this (s) is counted as flicker."""
AGREE_P = 0.05
"""The settings agree when the chi-square of their values about the weighted mean has a
p-value above this."""


def points(ctx, criterion: str, settings=SETTINGS, seeds=None):
    """The ``table`` points (``paper_points``: same tasks, so eq9 shares the ``convergence``
    runs) at each setting, scored with ``criterion``; keys (variant, method, dt)."""
    seeds = ctx.seeds(6, 2) if seeds is None else seeds
    out, where = [], []
    for method, dt in settings:
        for prm, steps, sd, opts in paper_points(ctx, dt=dt, integrator=method, seeds=seeds):
            if criterion != 'eq9':
                prm = prm.replace(criterion=criterion)
            out.append((prm, steps, sd, opts))
            where.append((prm.variant, method, dt))
    return out, where


def flicker(runs: list[dict], seconds: float) -> float:
    """Re-entries of the same object after a gap shorter than FLICKER_S, per 10^4 s."""
    k = 0
    for r in runs:
        t, g = np.asarray(r['targets']), np.asarray(r['explore_s'])
        k += int(np.sum((t[1:] == t[:-1]) & (g < FLICKER_S)))
    return k / (len(runs) * seconds) * 1e4


def consistency(values, errors) -> dict:
    """Weighted mean of independent values with standard errors, chi-square about it and its
    p-value (dof = len - 1, even dof exact: stats)."""
    x, e = np.asarray(values, float), np.asarray(errors, float)
    if not (np.isfinite(x).all() and np.isfinite(e).all() and (e > 0).all()):
        return {'mean': math.nan, 'chi2': math.nan, 'dof': len(x) - 1, 'p': math.nan}
    w = 1.0 / e ** 2
    m = float((w * x).sum() / w.sum())
    chi2 = float((w * (x - m) ** 2).sum())
    dof = len(x) - 1
    p = 1.0 - chi2_cdf_even(chi2, dof) if dof % 2 == 0 and dof > 0 else math.nan
    return {'mean': m, 'chi2': chi2, 'dof': dof, 'p': float(p)}


def extrapolate(dts, values, errors) -> tuple[float, float]:
    """Euler's first-order limit: the intercept at dt = 0 (and its standard error) of the
    weighted straight line through (dt, value) (weights 1 / s.e.^2)."""
    x, y, e = (np.asarray(a, float) for a in (dts, values, errors))
    if not (np.isfinite(y).all() and np.isfinite(e).all() and (e > 0).all()) or len(x) < 3:
        return math.nan, math.nan
    A = np.stack([np.ones_like(x), x], 1) / e[:, None]
    cov = np.linalg.inv(A.T @ A)
    a = cov @ (A.T @ (y / e))
    return float(a[0]), float(math.sqrt(cov[0, 0]))


def ordering(stats: dict) -> dict:
    """The paper's qualitative ordering at one setting (stats: variant -> (P_close, P_new)):
    TP follows most and switches least; ED switches more often than AT."""
    ed, tp, at = (stats[v] for v in VARIANTS)
    return {'TP follows most': tp[0] > max(ed[0], at[0]),
            'TP switches least': tp[1] < min(ed[1], at[1]),
            'ED switches more than AT': ed[1] > at[1]}


def compute(ctx) -> dict:
    """The runs of every criterion at every setting, reduced to plain numbers: ``res``
    (criterion, variant, method, dt) -> pooled P_close, P_new (batch-means s.e.), episodes
    and flicker per 10^4 s, runaway runs; ``convergence`` (criterion, variant, statistic) ->
    the consistency of all settings and of the three finest, with Euler's limit at dt = 0;
    ``order`` criterion -> setting -> the paper's ordering kept."""
    seeds = ctx.seeds(6, 2)
    pts, where, owner = [], [], []
    for c in CRITERIA:
        p, w = points(ctx, c, seeds=seeds)
        pts += p
        where += w
        owner += [c] * len(p)
    runs = run_points(ctx, pts, 'criterion')
    seconds = pts[0][1] * pts[0][0].dt
    res = {}
    for c, w, (prm, steps, _, _), rr in zip(owner, where, pts, runs):
        bm = batch_means([r['batch_stats'] for r in rr], prm.dt)
        res[(c, *w)] = {'p_close': bm['p_close'], 'p_close_se': bm['p_close_se'],
                        'p_new': bm['p_new'], 'p_new_se': bm['p_new_se'],
                        'episodes': float(np.mean([r['episodes'] for r in rr])) *
                        1e4 / seconds,
                        'flicker': flicker(rr, seconds),
                        'runaway': sum(1 for r in rr if r['runaway'])}
    summary = {}
    for c in CRITERIA:
        for v in VARIANTS:
            for key in ('p_close', 'p_new'):
                vals = [res[(c, v, *s)][key] for s in SETTINGS]
                errs = [res[(c, v, *s)][key + '_se'] for s in SETTINGS]
                k = consistency(vals, errs)
                fine = consistency(vals[2:], errs[2:])     # Euler 0.0025, 0.001, RK4
                a, ae = extrapolate([d for m, d in SETTINGS if m == 'euler'], vals[:-1],
                                    errs[:-1])
                z = (a - vals[-1]) / math.hypot(ae, errs[-1])
                k['limit'], k['limit_se'], k['limit_z'] = a, ae, z
                summary[(c, v, key)] = (k, fine)
    order = {c: {setting_label(*s): ordering({v: (res[(c, v, *s)]['p_close'],
                                                  res[(c, v, *s)]['p_new']) for v in VARIANTS})
                 for s in SETTINGS} for c in CRITERIA}
    return {'seeds': seeds, 'seconds': seconds, 'res': res, 'convergence': summary,
            'order': order}


def tables(result: dict) -> tuple[list, list, list]:
    """(the per-point rows, the convergence rows, the CSV rows) of :func:`compute`'s result."""
    res, summary = result['res'], result['convergence']
    conv_rows = []
    for c in CRITERIA:
        for v in VARIANTS:
            cells = [c, v]
            for key in ('p_close', 'p_new'):
                vals = [res[(c, v, *s)][key] for s in SETTINGS]
                k, fine = summary[(c, v, key)]
                cells += [f"{min(vals):.3f} - {max(vals):.3f}",
                          f"{k['chi2']:.1f} / {k['dof']} (p = {k['p']:.2g})",
                          f"{fine['chi2']:.1f} / {fine['dof']} (p = {fine['p']:.2g})",
                          f"{k['limit']:.3f} ± {k['limit_se']:.3f} vs {vals[-1]:.3f} "
                          f"({k['limit_z']:+.1f} s.e.)"]
            conv_rows.append(cells)
    rows, csv = [], []
    for c in CRITERIA:
        for v in VARIANTS:
            for s in SETTINGS:
                r = res[(c, v, *s)]
                rows.append([c, v, setting_label(*s),
                             f"{r['p_close']:.3f} ± {r['p_close_se']:.3f}",
                             f"{r['p_new']:.3f} ± {r['p_new_se']:.3f}", f"{r['episodes']:.0f}",
                             f"{r['flicker']:.0f}", str(r['runaway'])])
                csv.append([c, v, s[0], s[1], r['p_close'], r['p_close_se'], r['p_new'],
                            r['p_new_se'], r['episodes'], r['flicker'], r['runaway']])
    return rows, conv_rows, csv


def figure(result: dict, path: str) -> str:
    """criterion.png: each criterion's P_close and P_new with batch-means errors per setting."""
    res = result['res']
    colours = {'eq9': pl.RED, 'hysteresis': pl.GREEN, 'gap': pl.BLUE}
    x = np.arange(len(SETTINGS))

    def draw(ax, v, key):
        for k, c in enumerate(CRITERIA):
            y = [res[(c, v, *s)][key] for s in SETTINGS]
            e = [res[(c, v, *s)][key + '_se'] for s in SETTINGS]
            ax.errorbar(x + (k - 1) * 0.08, y, yerr=e, fmt='o-', ms=4, capsize=3,
                        color=colours[c], label=c)
    return pl.settings_panels(VARIANTS, [setting_label(*s) for s in SETTINGS], draw,
                              f"Pooled over {len(result['seeds'])} seeds x "
                              f"{result['seconds']:.0f} s per point; error bars: batch-means "
                              'standard errors', path)


def verdicts(result: dict) -> list[str]:
    """One line per criterion: which statistics converge, flicker, the paper's ordering."""
    res, summary, order = result['res'], result['convergence'], result['order']
    verdict = []
    for c in CRITERIA:
        conv = [f"{v} {'P_close' if key == 'p_close' else 'P_new'}"
                for v in VARIANTS for key in ('p_close', 'p_new')
                if summary[(c, v, key)][0]['p'] > AGREE_P]
        fine = [f"{v} {'P_close' if key == 'p_close' else 'P_new'}"
                for v in VARIANTS for key in ('p_close', 'p_new')
                if summary[(c, v, key)][1]['p'] > AGREE_P]
        limit = [f"{v} {'P_close' if key == 'p_close' else 'P_new'}"
                 for v in VARIANTS for key in ('p_close', 'p_new')
                 if abs(summary[(c, v, key)][0]['limit_z']) <= 2]
        kept = {name: sum(o[name] for o in order[c].values()) for name in
                next(iter(order[c].values()))}
        verdict.append(
            f"- **{c}**: all five settings agree (p > {AGREE_P}) for "
            f"{', '.join(conv) or 'none'}; Euler 0.0025, 0.001 and RK4 agree for "
            f"{', '.join(fine) or 'none'}; Euler's straight line to dt = 0 meets RK4 within 2 "
            f"s.e. for {', '.join(limit) or 'none'}. Flicker (same-object re-entries after < "
            f"{FLICKER_S:g} s) per 10^4 s: " + ', '.join(
                f"{v} {min(res[(c, v, *s)]['flicker'] for s in SETTINGS):.0f}-"
                f"{max(res[(c, v, *s)]['flicker'] for s in SETTINGS):.0f}" for v in VARIANTS) +
            '. Paper ordering kept at ' + ', '.join(
                f'{n} {k} of {len(SETTINGS)}' for n, k in kept.items()) + ' settings.')
    return verdict


def run(ctx) -> str:
    result = compute(ctx)
    res, seeds, seconds = result['res'], result['seeds'], result['seconds']
    rows, conv_rows, csv = tables(result)
    ctx.write_csv('criterion.csv', ['criterion', 'variant', 'integrator', 'dt', 'p_close',
                                    'p_close_se', 'p_new', 'p_new_se', 'episodes_per_1e4_s',
                                    'flicker_per_1e4_s', 'runaway_runs'], csv)
    ctx.write_json('criterion.json', {
        'settings': SETTINGS, 'seeds': seeds, 'seconds': seconds, 'criteria': CRITERIA,
        'results': [{'criterion': c, 'variant': v, 'integrator': m, 'dt': d, **r}
                    for (c, v, m, d), r in res.items()],
        'convergence': [{'criterion': c, 'variant': v, 'statistic': key, 'all': a,
                         'fine': f} for (c, v, key), (a, f) in result['convergence'].items()],
        'ordering': result['order']})
    figure(result, ctx.path('criterion.png'))
    runaway = sum(r['runaway'] for r in res.values())
    trapped = sorted({f'{v} {setting_label(m, d)}' for (c, v, m, d), r in res.items()
                      if r['runaway']})
    return '\n'.join([
        '## A following criterion that converges in dt', '',
        'Eq. (9) scored three ways (docs/CHOICES.md, "Following criterion"): **eq9** (the '
        "paper's), **hysteresis** (E_t and v_tar_max widened by 1 + criterion_band = 1.5 "
        'while the criterion holds) and **gap** (gaps shorter than tau_gap = 1 s merged into '
        'the episode). The same runs as `convergence` (ED, TP, AT presets, n = 3, M-PV): '
        f'{len(seeds)} seeds x {seconds:.0f} s per setting, the same physical time and objects '
        'at every dt; P_close and P_new pooled over the seeds with batch-means standard '
        'errors (20 batches per run, `stats.py`). "Agree": the chi-square of the '
        f'five settings about their weighted mean has p > {AGREE_P}. "Flicker": re-entries of '
        f'the same object after a gap shorter than {FLICKER_S:g} s, per 10^4 s. Runaway runs '
        f'among all points: {runaway} (their time counts as it is, which pulls P_close down '
        f"where they occur: {', '.join(trapped) or 'nowhere'}; `trap`). Files: "
        '`criterion.png`, `criterion.csv`, `criterion.json`.', '',
        table(['criterion', 'variant', 'setting', 'P_close ± s.e.', 'P_new ± s.e.',
               'episodes per 10^4 s', 'flicker per 10^4 s', 'runaway runs'], rows), '',
        'Convergence: the range over the five settings and chi-square / dof (p) about the '
        'weighted mean, for all five settings and for the three finest (Euler 0.0025, 0.001, '
        'RK4 0.01); and, since explicit Euler converges at first order, the intercept at dt = 0 '
        'of a weighted straight line through the four Euler values against RK4 0.01 (which '
        '`convergence` finds converged at half its step):', '',
        table(['criterion', 'variant', 'P_close range', 'chi2 all', 'chi2 fine',
               'Euler at dt -> 0 vs RK4', 'P_new range', 'chi2 all', 'chi2 fine',
               'Euler at dt -> 0 vs RK4'], conv_rows), '',
        '**Which criterion converges?**', '', *verdicts(result), '',
        'The criterion is bookkeeping: at one setting every criterion scores the same '
        'trajectories. Where even the merged criterion does not converge across all five '
        'settings, the dynamics themselves move with dt (explicit Euler at dt = 0.01 damps '
        'the arm numerically, `convergence`), which no criterion can undo.'])
