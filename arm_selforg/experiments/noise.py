"""``noise``: the paper's "resistant to external noise" tested -- P_close and P_new of ED, TP,
AT against Langevin noise on the arm's velocities (sigma_v) and noise on the sensed object
positions (sigma_x), one at a time (:mod:`arm_selforg.core.noise`).

Euler dt = 0.01 (the paper's scheme), n = 3, M-PV. Error bars: batch means (20 batches per
run, pooled over the seeds, :mod:`arm_selforg.stats`). Breakdown: from sigma = 0
up, the first grid amplitude where a statistic is below half of its noise-free value.

Beside Eq. (9)'s P_close and P_new, two measures that noise cannot fool by cutting an episode
into pieces: *near*, the share of time the hand is within r_c of an object (from rho(R_i) of
the true positions, no speed clause), which separates "the arm leaves its objects" from "the
arm stays but jitters faster than v_tar_max"; and the *switch rate*, the target changes
between consecutive episodes per 100 s (P_new times the episode pairs, over the time), which
does not fall when a noisy arm splits one visit into many episodes on the same object (P_new
does: most pairs then repeat the object).
"""
from __future__ import annotations

import numpy as np

from ..core.config import preset
from ..core import following as fl
from ..stats import (MIN_BATCH_S, batch_increments, batch_means, seed_spread,
                     standard_error)
from .. import figures as pl
from .machinery.context import run_points, stat
from .machinery.report import table
from .machinery.tasks import close_radius

NAME = 'noise'
TITLE = 'Noise on the velocities and on the sensed objects: P_close, P_new versus amplitude'
VARIANTS = ('ED', 'TP', 'AT')
SIGMA_V = (0.0, 0.003, 0.01, 0.03, 0.1, 0.3, 1.0)
"""sigma_v (rad/s/sqrt(s)): per step of 0.01 s a velocity kick of sigma_v / 10 rad/s."""
SIGMA_X = (0.0, 0.001, 0.003, 0.01, 0.03, 0.1, 0.3)
"""sigma_x (m), against s_R = 1 m and r_c = 0.23 m."""
STATISTICS = ('p_close', 'p_new', 'switch_rate', 'near')
NAMES = {'p_close': 'P_close', 'p_new': 'P_new', 'switch_rate': 'the switch rate',
         'near': 'near'}
KINDS = (('sigma_v', 'rad/s/sqrt(s)', SIGMA_V), ('sigma_x', 'm', SIGMA_X))
BATCHES = 20
HIST_BINS = 400


def near_share(runs, params) -> tuple[float, float]:
    """Mean and seed s.d. of the share of time the hand is within r_c of an object: n times
    rho(R_i)'s weight below the largest bin edge <= r_c (objects rarely share it)."""
    vals = []
    for r in runs:
        h, edges = np.asarray(r['hist'], float), np.asarray(r['hist_edges'])
        below = edges[1:] <= close_radius(params)
        vals.append(params.n_targets * h[below].sum() / h.sum())
    s = seed_spread(vals)
    return s['mean'], s['sd']


def switch_rate(runs, dt: float) -> tuple[float, float]:
    """Target changes per 100 s, pooled over the runs, and its batch-means standard error (the
    seed spread's when the batches are shorter than MIN_BATCH_S)."""
    inc = np.vstack([batch_increments(r['batch_stats']) for r in runs])
    inc = inc[inc[:, fl.N_STEPS] > 0]
    t = inc[:, fl.N_STEPS] * dt
    rate = 100.0 * inc[:, fl.N_SWITCH].sum() / t.sum()
    if len(inc) > 1 and t.min() >= MIN_BATCH_S:
        se = standard_error(100.0 * inc[:, fl.N_SWITCH] / t)
    else:
        se = seed_spread([100.0 * r['batch_stats'][-1][fl.N_SWITCH] /
                          (r['batch_stats'][-1][fl.N_STEPS] * dt) for r in runs])['se']
    return float(rate), se


def summarise(runs, params) -> dict:
    bm = batch_means([r['batch_stats'] for r in runs], params.dt)
    pc, pn = seed_spread([r['p_close'] for r in runs]), seed_spread([r['p_new'] for r in runs])
    rate, rate_se = switch_rate(runs, params.dt)
    return {'p_close': bm['p_close'], 'p_close_se': bm['p_close_se'], 'p_new': bm['p_new'],
            'p_new_se': bm['p_new_se'], 'p_close_seed_se': pc['se'], 'p_new_seed_se': pn['se'],
            'switch_rate': rate, 'switch_rate_se': rate_se,
            'near': near_share(runs, params), 'episodes': stat(runs, 'episodes')[0],
            'residence_s': stat(runs, 'residence_mean_s')[0],
            'runaway': sum(1 for r in runs if r['runaway']),
            'runaway_share': float(np.mean([r['runaway_share'] for r in runs])),
            'runs': len(runs)}


def _value(row, key):
    return row[key][0] if key == 'near' else row[key]


def breakdown(values, rows, key: str) -> tuple[str, float | None]:
    """From sigma = 0 up, the first amplitude whose ``key`` is below half of sigma = 0's."""
    ref = _value(rows[0], key)
    for v, s in zip(values[1:], rows[1:]):
        if not _value(s, key) >= 0.5 * ref:   # NaN (no episode pairs) counts as broken
            return f'{v:g}', v
    return f'none up to {values[-1]:g}', None


def compute(ctx) -> dict:
    """Every point's statistics (``got``: (variant, noise, sigma) -> :func:`summarise`)."""
    steps = ctx.steps(500_000, 100_000)
    seeds = ctx.seeds(8, 2)
    opts = {'batches': BATCHES, 'hist_bins': HIST_BINS}
    points, where = [], []
    for v in VARIANTS:
        for kind, _unit, values in KINDS:
            for x in values:
                if kind == 'sigma_x' and x == 0.0:
                    continue                 # the same point as sigma_v = 0
                points.append((preset(v, **{kind: x}), steps, seeds, opts))
                where.append((v, kind, x))
    runs = run_points(ctx, points, 'noise')
    got = {w: summarise(rr, p) for w, rr, (p, *_r) in zip(where, runs, points)}
    for v in VARIANTS:
        got[(v, 'sigma_x', 0.0)] = got[(v, 'sigma_v', 0.0)]
    return {'steps': steps, 'seeds': seeds, 'got': got}


def tables(result: dict) -> tuple[list, list, dict]:
    """(the report rows, the CSV rows, the JSON) of the result, with the breakdowns."""
    steps, got = result['steps'], result['got']
    csv, md, out = [], [], {'steps': steps, 'seeds': result['seeds'], 'dt': 0.01,
                            'batches': BATCHES, 'points': []}
    for kind, unit, values in KINDS:
        for v in VARIANTS:
            rows = [got[(v, kind, s)] for s in values]
            brk = {key: breakdown(values, rows, key) for key in STATISTICS}
            md.append([v, f'{kind} ({unit})'] +
                      [' / '.join(f'{_value(r, key):.2f}' for r in rows) for key in STATISTICS] +
                      [' / '.join(f'{max(r[f"{key}_se"] for r in rows):.3f}'
                                  for key in STATISTICS[:3])] +
                      [brk[key][0] for key in STATISTICS] +
                      [' / '.join(str(r['runaway']) for r in rows)])
            for s, r in zip(values, rows):
                csv.append([v, kind, s, r['p_close'], r['p_close_se'], r['p_close_seed_se'],
                            r['p_new'], r['p_new_se'], r['p_new_seed_se'], r['switch_rate'],
                            r['switch_rate_se'], r['near'][0], r['near'][1], r['episodes'],
                            r['residence_s'], r['runaway'], r['runaway_share'], r['runs'],
                            steps])
                out['points'].append({'variant': v, 'kind': kind, 'sigma': s, **r})
            out.setdefault('breakdown', {})[f'{v} {kind}'] = {k: b[1] for k, b in brk.items()}
    return md, csv, out


def figure(result: dict, path: str) -> str:
    """noise.png: P_close, P_new and the switch rate against each noise's amplitude."""
    got, seeds, steps = result['got'], result['seeds'], result['steps']
    fig, axes = pl.figure(2, 3, size=(15, 7.5))
    colours = dict(zip(VARIANTS, (pl.BLUE, pl.RED, pl.GREEN)))
    for row, (kind, unit, values) in enumerate(KINDS):
        x = np.arange(len(values))
        for v in VARIANTS:
            rows = [got[(v, kind, s)] for s in values]
            for col, key in enumerate(('p_close', 'p_new', 'switch_rate')):
                ax = axes[row, col]
                ax.errorbar(x, [r[key] for r in rows], [2 * r[f'{key}_se'] for r in rows],
                            fmt='o-', color=colours[v], ms=4, capsize=2, label=v)
                if key == 'p_close':
                    ax.plot(x, [r['near'][0] for r in rows], ':', color=colours[v], lw=1,
                            label=f'{v} near (R < r_c)')
        for col, name in enumerate(('$P_{close}$', '$P_{new}$', 'switches per 100 s')):
            ax = axes[row, col]
            ax.set_xticks(x, [f'{s:g}' for s in values])
            ax.set_xlabel(f'{kind} ({unit})')
            ax.set_ylabel(name)
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7)
    fig.suptitle(f'Noise, Euler dt = 0.01, n = 3: {len(seeds)} seeds x {steps * 0.01:.0f} s '
                 'per point; bars: 2 batch-means s.e.; dotted: time near an object',
                 fontsize=10)
    return pl.save(fig, path)


def run(ctx) -> str:
    result = compute(ctx)
    steps, seeds, got = result['steps'], result['seeds'], result['got']
    md, csv, out = tables(result)
    figure(result, ctx.path('noise.png'))
    ctx.write_csv('noise.csv', ['variant', 'noise', 'sigma', 'p_close', 'p_close_se',
                                'p_close_seed_se', 'p_new', 'p_new_se', 'p_new_seed_se',
                                'switch_rate', 'switch_rate_se', 'near', 'near_sd',
                                'episodes_mean', 'residence_mean_s', 'runaway_runs',
                                'runaway_share', 'seeds', 'steps'], csv)
    ctx.write_json('noise.json', out)
    return '\n'.join([
        '## Noise: is the switching "resistant to external noise"?', '',
        f'ED, TP, AT at the paper\'s scheme (Euler dt = 0.01 s), n = 3, M-PV; {len(seeds)} '
        f'seeds x {steps:.0e} steps ({steps * 0.01:.0f} s) per point, one noise at a time: '
        'Langevin noise on v_alpha, v_beta (sigma_v: each step adds sigma_v sqrt(dt) N(0, 1), '
        'Euler-Maruyama) or noise on the sensed object positions (sigma_x: each step the arm '
        'sees m_i + sigma_x N(0, 1) per coordinate; Eq. (9) is evaluated on what the arm '
        'senses, as the nodes do). The paper claims that "our approach is resistant to '
        'external noise" (Discussion) without a test or an amplitude.', '',
        'Statistics per point, pooled over the seeds: Eq. (9)\'s P_close and P_new; the '
        '*switch rate*, target changes between consecutive episodes per 100 s (robust to an '
        'episode cut into pieces on the same object, which lowers P_new without any switch '
        'less); *near*, the share of time the hand is within r_c = '
        f'{close_radius(preset("ED")):.2f} m of an object (true positions, no speed clause). '
        f'Errors: batch means ({BATCHES} batches of {steps * 0.01 / BATCHES:.0f} s per run, '
        'pooled; the seed spread when batches are shorter than 200 s); the column gives them '
        'as the largest over the row, the CSV at every point. Breakdown: from sigma = 0 up, the '
        'first grid amplitude where the statistic is below half of its noise-free value (a '
        'grid point: the threshold lies between it and the one before). Files: `noise.png`, '
        '`noise.csv`, `noise.json`.', '',
        f'sigma_v grid {" / ".join(f"{s:g}" for s in SIGMA_V)} rad/s/sqrt(s) (a kick of '
        'sigma_v / 10 rad/s per step); sigma_x grid '
        f'{" / ".join(f"{s:g}" for s in SIGMA_X)} m.', '',
        table(['variant', 'noise', 'P_close', 'P_new', 'switches / 100 s', 'near',
               'largest s.e. P_close / P_new / switches', 'P_close halves at',
               'P_new halves at', 'switch rate halves at', 'near halves at',
               'runaway runs'], md), '',
        finding(got)])


def finding(got) -> str:
    """The measured answer in words, from the numbers."""
    parts = []
    for v in VARIANTS:
        for kind, unit, values in KINDS:
            rows = [got[(v, kind, s)] for s in values]
            at = {key: breakdown(values, rows, key)[1] for key in STATISTICS}

            def show(key, x):
                name = NAMES[key]
                if x is None:
                    return f'{name} holds to {values[-1]:g}'
                r = rows[values.index(x)]
                return (f'{name} halves at {x:g} ({_value(rows[0], key):.3f} -> '
                        f'{_value(r, key):.3f} ± {r.get(f"{key}_se", r["near"][1]):.3f})')
            parts.append(f'{v}, {kind} ({unit}): ' +
                         ', '.join(show(k, at[k]) for k in STATISTICS))
    return '\n'.join([
        '**Finding.** ' + '; '.join(parts) + '.', '',
        'Read with the episode counts (CSV: `episodes_mean`, `residence_mean_s`): where P_new '
        'halves long before the switch rate, noise cuts one stay on an object into many short '
        'Eq. (9) episodes (U or |v_arm| flickers across its threshold), so most episode pairs '
        'repeat the object: Eq. (9)\'s P_new measures that fragmentation, not fewer switches. '
        'Where P_close halves long before *near*, the arm still stays at its objects but its '
        'hand moves faster than v_tar_max: Eq. (9)\'s speed clause fails, not the following. '
        'Where *near* halves, check the runaway runs: ' + runaway_text(got) + '.'])


def runaway_text(got) -> str:
    """The points where most runs ran away, with the share of their time below f_limit."""
    bad = [f'{v} {kind} = {s:g} ({r["runaway"]} of {r["runs"]} runs, '
           f'{100 * r["runaway_share"]:.0f} % of the time below f_limit)'
           for (v, kind, s), r in sorted(got.items()) if r['runaway'] > r['runs'] / 2 and
           not (kind == 'sigma_x' and s == 0.0)]
    return ('most runs ran away (f below the scheme\'s stability limit, core/stability.py: '
            'the arm jitters, a breakdown the exact model need not share) at ' +
            '; '.join(bad)) if bad else 'no point has a majority of runaway runs'
