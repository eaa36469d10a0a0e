"""``convergence``: the ``table`` again at dt = 0.01, 0.005, 0.0025, 0.001, 0.0005 (explicit
Euler) and with RK4 at dt = 0.01 and 0.005, every run over the same physical time. Per-run
distributions, and a look at every run that stands apart from the others of its setting."""
from __future__ import annotations

import numpy as np

from ..core.config import preset
from ..core.stability import STABILITY_INTERVAL, limit_of
from ..stats import standard_error
from .paper import PAPER_RESULTS
from .. import figures as pl
from .machinery.context import pm, run_points, setting_label, stat
from .machinery.report import table
from .table import VARIANTS, paper_points
from .machinery.tasks import columns

NAME = 'convergence'
TITLE = 'Time-step convergence of the table (Euler dt = 0.01 ... 0.0005, RK4 0.01, 0.005)'
SETTINGS = [('euler', 0.01), ('euler', 0.005), ('euler', 0.0025), ('euler', 0.001),
            ('euler', 0.0005), ('rk4', 0.01), ('rk4', 0.005)]
OUTLIER_MIN = 0.05
"""A run is an outlier when it lies more than max(4 robust s.d., 0.05) from its setting's
median in P_close or P_new (robust s.d. = 1.4826 x median absolute deviation)."""
COMPONENT_SETTINGS = [('euler', 0.01), ('euler', 0.001), ('rk4', 0.01)]
COMPONENT_SECONDS = 2000.0
"""Which clause of Eq. (9) moves with dt: one seed per variant and setting, sampled every
0.05 s over this many seconds."""
DIAG_ROWS = 4000
"""Rows of the coarse trace taken when an outlier is re-run for a look."""


def outliers(values: list[float]) -> list[int]:
    v = np.asarray(values, float)
    ok = np.isfinite(v)
    if ok.sum() < 3:
        return []
    med = np.median(v[ok])
    mad = 1.4826 * np.median(np.abs(v[ok] - med))
    lim = max(4 * mad, OUTLIER_MIN)
    return [i for i in range(len(v)) if ok[i] and abs(v[i] - med) > lim]


def compute(ctx) -> dict:
    """The runs of every setting and what the report reads from them, as plain data: ``by``
    (variant, method, dt) -> the per-seed runs; ``found`` the outliers (variant, method, dt,
    seed) and ``diag`` their coarse traces; ``clauses`` (variant, method, dt) -> the share of
    time each clause of Eq. (9) holds (seed 0 over ``comp_seconds``)."""
    seeds = ctx.seeds(6, 2)
    points, where = [], []
    for method, dt in SETTINGS:
        for pt in paper_points(ctx, dt=dt, integrator=method, seeds=seeds):
            points.append(pt)
            where.append((pt[0].variant, method, dt))
    runs = run_points(ctx, points, 'convergence')
    by = {w: rr for w, rr in zip(where, runs)}
    point_of = {w: (p, s) for (p, s, _, _), w in zip(points, where)}
    # --- outliers and a look at them ---------------------------------------------------------
    found = []
    for (v, method, dt), rr in by.items():
        flagged = set()
        for key in ('p_close', 'p_new'):
            for i in outliers([r[key] for r in rr]):
                flagged.add(i)
        for i in sorted(flagged):
            found.append((v, method, dt, rr[i]['seed']))
    diag_points = []
    for v, method, dt, seed in found:
        prm, steps = point_of[(v, method, dt)]
        every = max(1, steps // DIAG_ROWS)
        diag_points.append((prm, steps, [seed], {'trace_every': every, 'trace_rows': DIAG_ROWS,
                                                 'trace_f32': True}))
    diag = run_points(ctx, diag_points, 'convergence outliers') if diag_points else []
    # --- which clause of Eq. (9) moves with dt ---------------------------------------------
    comp_seconds = COMPONENT_SECONDS * (0.1 if ctx.quick else 1.0) * ctx.scale
    comp_points, comp_where = [], []
    for v in VARIANTS:
        for method, dt in COMPONENT_SETTINGS:
            prm = point_of[(v, method, dt)][0]
            steps = int(round(comp_seconds / dt))
            every = max(1, int(round(0.05 / dt)))
            comp_points.append((prm, steps, [0], {'trace_every': every,
                                                  'trace_rows': -(-steps // every),
                                                  'trace_f32': True}))
            comp_where.append((v, method, dt))
    clauses = {}
    for w, rr, (prm, *_r) in zip(comp_where, run_points(ctx, comp_points, 'convergence eq9'),
                                 comp_points):
        tr, col = np.asarray(rr[0]['trace']), columns(rr[0])
        a = tr[:, col['U']] < prm.E_t
        b = tr[:, col['f']] < 0
        c = tr[:, col['v_arm']] < prm.v_tar_max
        clauses[w] = {'U': float(a.mean()), 'f': float(b.mean()), 'v_arm': float(c.mean()),
                      'U_f': float((a & b).mean()), 'all': float((a & b & c).mean()),
                      'v_arm_median': float(np.median(tr[a & b, col['v_arm']]))
                      if (a & b).any() else 0.0}
    return {'seeds': seeds, 'steps': points[0][1], 'by': by, 'found': found, 'diag': diag,
            'comp_seconds': comp_seconds, 'clauses': clauses}


def tables(result: dict) -> tuple[list, list, list]:
    """(the per-setting rows, the CSV rows of every run, the clause rows) of the result."""
    by, clauses = result['by'], result['clauses']
    rows, csv = [], []
    for v in VARIANTS:
        for method, dt in SETTINGS:
            rr = by[(v, method, dt)]
            pc, pn = stat(rr, 'p_close'), stat(rr, 'p_new')
            med_pc = float(np.median([r['p_close'] for r in rr]))
            med_pn = float(np.nanmedian([r['p_new'] for r in rr]))
            rows.append([v, setting_label(method, dt), f"{PAPER_RESULTS[v]['p_close']:.2f}",
                         pm(*pc), f'{med_pc:.3f}', f"{PAPER_RESULTS[v]['p_new']:.2f}",
                         pm(*pn), f'{med_pn:.3f}',
                         ' '.join(f"{r['p_close']:.2f}" for r in rr)])
            for r in rr:
                csv.append([v, method, dt, r['seed'], r['p_close'], r['p_new'], r['episodes'],
                            r['residence_mean_s'], r['longest_s'],
                            *(r['final_state'] + [float('nan')] * 2)[:2]])
    comp_rows = [[v, setting_label(method, dt), f"{k['U']:.3f}", f"{k['f']:.3f}",
                  f"{k['v_arm']:.3f}", f"{k['U_f']:.3f}", f"{k['all']:.3f}",
                  f"{k['v_arm_median']:.3f}"] for (v, method, dt), k in clauses.items()]
    return rows, csv, comp_rows


def figure(result: dict, path: str) -> str:
    """convergence.png: every run's P_close and P_new per setting, outliers open red."""
    by = result['by']

    def draw(ax, v, key):
        for k, (method, dt) in enumerate(SETTINGS):
            vals = [r[key] for r in by[(v, method, dt)]]
            jitter = (np.arange(len(vals)) - (len(vals) - 1) / 2) * 0.06
            bad = set(outliers(vals))
            for i, (x, y) in enumerate(zip(k + jitter, vals)):
                ax.plot(x, y, 'o', ms=5, color=pl.RED if i in bad else pl.BLUE,
                        mfc='none' if i in bad else pl.BLUE, alpha=0.8)
            ax.plot([k - 0.25, k + 0.25], [np.nanmean(vals)] * 2, color='k', lw=1.5)
        ax.axhline(PAPER_RESULTS[v][key], color=pl.RED, ls='--', lw=1, label='paper')
    return pl.settings_panels(VARIANTS, [setting_label(*s) for s in SETTINGS], draw,
                              f"Per-run values, {len(result['seeds'])} seeds each, same "
                              f"physical time ({result['steps'] * 0.01:.0f} s) per run; black: "
                              'mean; open red: outlier', path)


def outlier_figure(result: dict, path: str) -> str:
    """convergence-outliers.png: the coarse trace of each outlier (its first state, U)."""
    diag = result['diag']
    fig, axes = pl.figure(len(diag), 1, size=(10, 2.6 * len(diag)), sharex=False)
    for k, ((v, method, dt, seed), dr) in enumerate(zip(result['found'], diag)):
        tr, col = np.asarray(dr[0]['trace']), columns(dr[0])
        ax = axes[k, 0]
        t = tr[:, col['t']]
        first = dr[0]['columns'][5]          # the variant's first state variable
        ax.plot(t, tr[:, col[first]], lw=0.8, color=pl.RED)
        ax.set_ylabel(first, color=pl.RED)
        ax2 = ax.twinx()
        ax2.plot(t, tr[:, col['U']], lw=0.4, color=pl.BLUE, alpha=0.7)
        ax2.set_ylabel('U (J)', color=pl.BLUE)
        ax.set_title(f'{v} {setting_label(method, dt)} seed {seed} (outlier), coarse trace',
                     loc='left', fontsize=9)
    axes[-1, 0].set_xlabel('t (s)')
    return pl.save(fig, path)


def outlier_notes(result: dict) -> list[str]:
    """What happened in each outlier run (:func:`describe`)."""
    notes = []
    for (v, method, dt, seed), dr in zip(result['found'], result['diag']):
        tr, col = np.asarray(dr[0]['trace']), columns(dr[0])
        rr = result['by'][(v, method, dt)]
        me = next(r for r in rr if r['seed'] == seed)
        others = [r for r in rr if r['seed'] != seed]
        notes.append(describe(v, method, dt, me, others, tr, col))
    return notes


def clause_lines(result: dict) -> list[str]:
    """Per variant: how often U < E_t and f < 0, and |v_arm| < v_tar_max, hold at each dt."""
    k = result['clauses']
    clause = []
    for v in VARIANTS:
        x0, x1 = k[(v, 'euler', 0.01)]['U_f'], k[(v, 'euler', 0.001)]['U_f']
        same = abs(x1 - x0) <= 0.1 * x0
        s0, s1 = k[(v, 'euler', 0.01)]['v_arm'], k[(v, 'euler', 0.001)]['v_arm']
        clause.append(f'{v}: U < E_t and f < 0 hold {x0:.3f} -> {x1:.3f} of the time (Euler '
                      f"0.01 -> 0.001; RK4 {k[(v, 'rk4', 0.01)]['U_f']:.3f}), "
                      + ('about as often' if same else 'not as often') +
                      f'; |v_arm| < v_tar_max {s0:.3f} -> {s1:.3f} (RK4 '
                      f"{k[(v, 'rk4', 0.01)]['v_arm']:.3f}): the accurately integrated arm is "
                      + ('faster' if s1 < s0 else 'slower') + ' than v_tar_max more often')
    return clause


def verdicts(result: dict) -> list[str]:
    """Per variant: are P_close and P_new converged in dt (paired differences by seed)?"""
    by, seeds = result['by'], result['seeds']
    verdict = []

    def gap(key, a, b):
        """'x -> y (difference d ± s.e.)' between settings a and b; the runs are paired by
        seed (the same objects), so the s.e. is that of the per-seed differences."""
        ma, mb = stat(by[(v, *a)], key)[0], stat(by[(v, *b)], key)[0]
        ra = {r['seed']: r[key] for r in by[(v, *a)]}
        d = np.array([r[key] - ra[r['seed']] for r in by[(v, *b)] if r['seed'] in ra], float)
        d = d[np.isfinite(d)]
        err = standard_error(d)
        agree = abs(ma - mb) <= 2 * err
        return (f'{ma:.3f} -> {mb:.3f} ({setting_label(*a)} -> {setting_label(*b)}: '
                f'{mb - ma:+.3f} ± {err:.3f}, {"agree" if agree else "differ"})'), agree
    for v in VARIANTS:
        parts, rk_ok = [], True
        for key, name in (('p_close', 'P_close'), ('p_new', 'P_new')):
            e1, _ = gap(key, ('euler', 0.01), ('euler', 0.001))
            e2, ok2 = gap(key, ('euler', 0.001), ('euler', 0.0005))
            r1, ok3 = gap(key, ('rk4', 0.01), ('rk4', 0.005))
            x, ok4 = gap(key, ('euler', 0.0005), ('rk4', 0.005))
            rk_ok = rk_ok and ok3
            parts.append(f'{name} {e1}; {e2}; {r1}; Euler 0.0005 vs RK4 0.005: {x}')
        verdict.append(f'- {v}: ' + '. '.join(parts) + '. ' +
                       (f'RK4 agrees with itself at half the step within 2 paired s.e. '
                        f'({len(seeds)} seeds: smaller differences are not resolved), so the '
                        'RK4 value is our best estimate of the converged one.' if rk_ok else
                        'RK4 at half the step differs: not converged even there.'))
    return verdict


def run(ctx) -> str:
    result = compute(ctx)
    by, found, diag, seeds = result['by'], result['found'], result['diag'], result['seeds']
    steps, comp_seconds = result['steps'], result['comp_seconds']
    rows, csv, comp_rows = tables(result)
    figure(result, ctx.path('convergence.png'))
    notes = []
    if diag:
        outlier_figure(result, ctx.path('convergence-outliers.png'))
        notes = outlier_notes(result)
    ctx.write_csv('convergence.csv', ['variant', 'integrator', 'dt', 'seed', 'p_close', 'p_new',
                                      'episodes', 'residence_mean_s', 'longest_episode_s',
                                      'final_state_0', 'final_state_1'], csv)
    runaway = {(v, m, d): sum(1 for r in by[(v, m, d)] if r['runaway'])
               for v in VARIANTS for m, d in SETTINGS}
    ctx.write_json('convergence.json', {'settings': SETTINGS, 'seeds': seeds,
                                        'outliers': [{'variant': v, 'integrator': m, 'dt': d,
                                                      'seed': s} for v, m, d, s in found],
                                        'notes': notes})
    return '\n'.join([
        '## Time-step convergence', '',
        'The `table` runs repeated with explicit Euler at dt = 0.01, 0.005, 0.0025, 0.001, '
        '0.0005 s and RK4 at dt = 0.01, 0.005 s; every run covers the same physical time, '
        f'{steps * 0.01:.0f} s ({steps:.0e} steps at dt = 0.01, twenty times as '
        'many at 0.0005); '
        f'{len(seeds)} seeds per setting. The objects move the same way at every dt (their '
        'speeds and segment durations are in time units). Files: `convergence.png` (every run), '
        '`convergence.csv`, `convergence.json`' +
        (', `convergence-outliers.png`.' if diag else '.'), '',
        table(['variant', 'setting', 'paper P_close', 'P_close', 'median', 'paper P_new',
               'P_new', 'median', 'P_close per run'], rows), '',
        '**Are the paper\'s statistics converged in dt?**', '', *verdicts(result), '',
        f'Which clause of Eq. (9) moves with dt (seed 0, {comp_seconds:.0f} s, sampled every '
        '0.05 s):', '',
        table(['variant', 'setting', 'U < E_t', 'f < 0', '|v_arm| < v_tar_max',
               'U < E_t and f < 0', 'all three (P_close)',
               'median |v_arm| when U < E_t, f < 0 (m/s)'], comp_rows), '',
        f'**Runs that stand apart** (more than max(4 robust s.d., {OUTLIER_MIN}) from the '
        f'median of their setting): {len(found) or "none"}.', '',
        *(notes or ['No run stands apart from the others of its setting.']),
        '', '**Runaway runs** (f below the scheme\'s stability limit, `core/stability.py`; the '
        '`trap` section measures its rate): ' + '; '.join(
            f'{v} {setting_label(m, d)}: {runaway[(v, m, d)]} of {len(by[(v, m, d)])}'
            for v in VARIANTS for m, d in SETTINGS if runaway[(v, m, d)]) +
        ('' if any(runaway.values()) else 'none') + '. TP\'s f has no lower bound: with the '
        'arm at rest far from every object (U about U_m) it falls at up to (U_m - E_t) / '
        f'tau_f = {fall_rate():.1f} 1/s per second, and past f_limit the explicit scheme '
        'makes the arm jitter and f keeps falling.',
        '', 'Reading the clause table: ' + '; '.join(clause_lines(result)) + '. Where the arm '
        'is faster more often Eq. (9)\'s P_close falls: explicit Euler at dt = 0.01 damps '
        'that motion numerically. The paper\'s ED and AT numbers are therefore numbers of the '
        'scheme Euler dt = 0.01 (which we reproduce), not of the continuous model.'])


def fall_rate(params=None) -> float:
    """TP's f falls at up to (U_m - E_t) / tau_f (1/s per s) with the hand far from every
    object (U_T ~ U_m; default: the TP preset)."""
    p = params or preset('TP')
    return (p.U_m - p.E_t) / p.tau_f


def describe(v, method, dt, me, others, tr, col) -> str:
    """A few sentences on what happened in an outlier run, from its numbers and trace."""
    med = {k: float(np.nanmedian([o[k] for o in others])) for k in
           ('p_close', 'p_new', 'episodes', 'longest_s', 'residence_mean_s')}
    total = float(tr[-1, col['t']]) if len(tr) else float('nan')
    d0 = tr[:, col[list(col)[5]]]      # the variant's first state variable (trace_columns)
    half = len(d0) // 2
    frac_long = me['longest_s'] / total if total else float('nan')
    parts = [f"- **{v} {setting_label(method, dt)}, seed {me['seed']}**: "
             f"P_close {me['p_close']:.3f} "
             f"(others' median {med['p_close']:.3f}), P_new {me['p_new']:.3f} "
             f"({med['p_new']:.3f}), {me['episodes']} episodes ({med['episodes']:.0f}), "
             f"longest episode {me['longest_s']:.0f} s = {100 * frac_long:.1f} % of the run "
             f"(others {med['longest_s']:.0f} s), final dissipation state "
             f"{tuple(round(x, 3) for x in me['final_state'])}; its first range first/second "
             f"half [{d0[:half].min():.3g}, {d0[:half].max():.3g}] / "
             f"[{d0[half:].min():.3g}, {d0[half:].max():.3g}]."]
    typical = float(np.median([abs(o['final_state'][0]) for o in others])) if others else 0.0
    if v == 'TP' and d0.min() < -100 and abs(d0.min()) > 10 * max(typical, 1.0):
        t = tr[:, col['t']]
        bound = -limit_of(preset('TP', integrator=method, dt=dt))
        k_bad = int(np.argmax(d0 < -bound)) if (d0 < -bound).any() else len(d0) - 1
        k_run = int(np.argmax(d0 < -0.1 * bound))   # where the fall began, for the story
        before = (t > t[k_run] - 150) & (t <= t[k_run])
        u_before = float(np.max(tr[before, col['U']])) if before.any() else float('nan')
        v_after = float(np.median(tr[k_bad:, col['v_arm']]))
        v_norm = float(np.median(tr[:k_run, col['v_arm']])) if k_run else float('nan')
        parts.append(
            f'What happened: at t = {t[k_run]:.0f} s the arm came to rest far from every '
            f'object (U up to {u_before:.1f} J, close to U_m: the tanh wells are saturated '
            'there and exert almost no force). TP\'s f obeys tau_f df/dt = E_t - U_T and is '
            'not bounded, so with U_T > E_t it falls steadily. Once |f| exceeds the explicit '
            f'scheme\'s stability limit for the velocity damping (stable while |f| kappa_v dt '
            f'/ s_v < {STABILITY_INTERVAL[method]:.2f}), i.e. |f| > {bound:.0f} 1/s here (from t = '
            f'{t[k_bad]:.0f} s), Eq. (5) is integrated unstably: the hand jitters at a median '
            f'{v_after:.2f} m/s (before the trap {v_norm:.2f} m/s), Eq. (9)\'s |v_arm| < '
            'v_tar_max fails, U_T stays above E_t and f keeps falling -- ' +
            ('the run does not recover' if me['final_state'][0] <= 0.99 * d0.min() else
             'the run partly recovers') + f' (f reaches {d0.min():.0f} 1/s and ends at '
            f"{me['final_state'][0]:.0f}; the median run ends at |f| = {typical:.1f}).")
    return ' '.join(parts)
