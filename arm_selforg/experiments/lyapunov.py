"""``lyapunov``: is the exploration chaotic? The largest Lyapunov exponent (issue 10, item 4).

Two-trajectory renormalisation (:mod:`arm_selforg.core.lyapunov`): two arms of one ensemble
with the same seed (the same object paths), the second put d0 = 1e-8 away after a transient,
renormalised every T_r = 1 s. For ED, TP, AT with moving objects (Table 1, n = 3, M-PV) and
the ED arm on Fig. 7's resting object; RK4 at dt = 0.01 and 0.005 (converged in dt?) and the
paper's Euler 0.01. Error bars: the standard error over seeds and, within runs, batch means of
the growth series (:func:`arm_selforg.stats.series_mean`).

Checks of the method: the constant-dissipation arm resting on the object (DT with b_max = 0,
f_0 = -0.5 1/s, biases relaxing fast) must give the largest real part of the eigenvalues of
Eq. (5) linearised at its fixpoint (:func:`fixpoint_exponent`), negative; the exponent must not
depend on T_r (0.25, 1, 4 s).
"""
from __future__ import annotations

import math

import numpy as np

from ..core.config import preset
from ..core.kernels import evaluate
from ..stats import seed_spread, series_mean
from .. import figures as pl
from .fixed import fixed_params
from .machinery.context import run_points
from .machinery.report import table

NAME = 'lyapunov'
TITLE = 'Is the exploration chaotic? The largest Lyapunov exponent'
SCHEMES = (('rk4', 0.01), ('rk4', 0.005), ('euler', 0.01))
CASES = (('ED', 'moving'), ('TP', 'moving'), ('AT', 'moving'), ('ED', 'fixed'))
RENORM_S = 1.0
"""The renormalisation interval T_r (s)."""
RENORM_CHECK = (0.25, 1.0, 4.0)
TRANSIENT_S = 100.0
D0 = 1e-8
FIXPOINT = {'f_0': -0.5, 'b_max': 0.0, 'tau_b_up': 0.1, 'tau_b_down': 0.1}
"""The known system: Eq. (5) with constant f = f_0 (DT with no bias; the biases' own
perturbations decay at -1/tau = -10 1/s, faster than the arm's)."""


def case_params(variant: str, where: str, method: str, dt: float):
    if where == 'fixed':
        return fixed_params(variant, integrator=method, dt=dt)
    return preset(variant, integrator=method, dt=dt)


def start_angles(seed: int) -> dict:
    """Initial angles (rad) of seed ``seed`` for the resting object, whose runs would
    otherwise differ only in the direction of the perturbation: seed 0 the model's start,
    the others drawn uniformly (alpha in [0, 2 pi), beta in [0.3, 2 pi - 0.3])."""
    if seed == 0:
        return {}
    u = np.random.default_rng([7, seed]).random(2)
    return {'alpha0': float(2 * np.pi * u[0]), 'beta0': float(0.3 + (2 * np.pi - 0.6) * u[1])}


def fixpoint_exponent(params, arm) -> float:
    """The largest real part (1/s) of the eigenvalues of Eq. (5) with constant f linearised at
    the rest state ``arm`` = (alpha, beta, 0, 0): d(alpha, beta)/dt = c (v_alpha, v_beta),
    d(v)/dt = f c v - H (alpha, beta), c = kappa_v / s_v = T'(0), H the Hessian of U (central
    differences of the gradient, :func:`arm_selforg.core.kernels.evaluate`)."""
    n = params.n_targets
    pos = np.asarray(params.target_positions, float).reshape(n, 2)
    h = 1e-5
    H = np.zeros((2, 2))
    for j in range(2):
        grads = []
        for sgn in (1.0, -1.0):
            x = np.array(arm[:4], float)
            x[2:] = 0.0
            x[j] += sgn * h
            r = evaluate(params, x, params.variant_module.initial_state(params), pos[:, 0],
                         pos[:, 1])
            grads.append(np.array([r['dU_alpha'], r['dU_beta']]))
        H[:, j] = (grads[0] - grads[1]) / (2 * h)
    f = evaluate(params, np.asarray(arm[:4], float), (), pos[:, 0], pos[:, 1])['f']
    c = params.kappa_v / params.s_v
    J = np.block([[np.zeros((2, 2)), c * np.eye(2)], [-H, f * c * np.eye(2)]])
    return float(np.max(np.linalg.eigvals(J).real))


def summary(runs: list[dict]) -> dict:
    """Mean and seed s.e. of the exponents; the batch-means s.e. of the pooled growth."""
    ex = [r['exponent'] for r in runs if not r.get('engine_fault')]
    sp = seed_spread(ex)
    T = runs[0]['interval_s']
    pooled = [series_mean(np.asarray(r['growth'], float) / T) for r in runs
              if not r.get('engine_fault')] or [{'se': math.nan}]
    se_b = float(np.sqrt(np.nansum([p['se'] ** 2 for p in pooled])) / len(pooled))
    return {'mean': sp['mean'], 'sd': sp['sd'], 'se_seeds': sp['se'], 'se_batches': se_b,
            'seeds': sp['n'], 'finite': sum(1 for r in runs if r['finite']),
            'runaway': sum(1 for r in runs if r.get('runaway')), 'exponents': ex,
            'engine_faults': sum(1 for r in runs if r.get('engine_fault'))}


def fmt(s: dict, digits: int = 3) -> str:
    if not np.isfinite(s['mean']):
        return 'n/a'
    return (f"{s['mean']:.{digits}f} ± {s['se_seeds']:.{digits}f} "
            f"({s['se_batches']:.{digits}f})" +
            (f" [{s['runaway']} of {s['seeds']} runaway]" if s['runaway'] else '') +
            (f" [{s['engine_faults']} run(s) dropped: engine fault]" if s['engine_faults']
             else ''))


def compute(ctx) -> dict:
    """Every cell's runs and their exponents: ``runs`` and ``res`` keyed ('case', variant,
    objects, method, dt), ('renorm', T_r), ('fixpoint', method, dt); ``theory`` the
    linearised exponent (1/s) at the constant-f arm's rest state ``rest``."""
    seconds = ctx.steps(200_000, 50_000) * 0.01
    seeds = ctx.seeds(8, 2)
    opts = {'lyapunov': {'renorm_s': RENORM_S, 'transient_s': TRANSIENT_S, 'd0': D0}}
    points, keys = [], []
    for variant, where in CASES:
        for method, dt in SCHEMES:
            prm = case_params(variant, where, method, dt)
            if where == 'moving':
                points.append((prm, int(round(seconds / dt)), seeds, opts))
                keys.append(('case', variant, where, method, dt))
                continue
            for s in seeds:     # a resting object: each seed its own start (start_angles)
                points.append((prm.replace(seed=s, **start_angles(s)),
                               int(round(seconds / dt)), [s], opts))
                keys.append(('case', variant, where, method, dt, s))
    for tr in RENORM_CHECK:
        if tr == RENORM_S:
            continue
        o = {'lyapunov': dict(opts['lyapunov'], renorm_s=tr)}
        points.append((case_params('ED', 'moving', 'rk4', 0.01), int(round(seconds / 0.01)),
                       seeds, o))
        keys.append(('renorm', tr))
    fp = {}
    for method, dt in SCHEMES[:2]:
        prm = fixed_params('DT', integrator=method, dt=dt, **FIXPOINT)
        fp[(method, dt)] = prm
        points.append((prm, int(round(seconds / dt)), seeds,
                       {'lyapunov': dict(opts['lyapunov'], transient_s=200.0)}))
        keys.append(('fixpoint', method, dt))
    # the fixpoint itself, for the linearisation: the arm at rest after 300 s
    points.append((fp[SCHEMES[0]], 30_000, [0], {}))
    keys.append(('rest',))
    runs = {}
    for k, rr in zip(keys, run_points(ctx, points, NAME)):
        runs.setdefault(k[:5] if k[0] == 'case' else k, []).extend(rr)
    res = {k: summary(v) for k, v in runs.items() if k[0] != 'rest'}
    rest = runs[('rest',)][0]['final_arm']
    theory = fixpoint_exponent(fp[SCHEMES[0]], rest)
    for tr in RENORM_CHECK:
        if tr == RENORM_S:
            res[('renorm', tr)] = res[('case', 'ED', 'moving', 'rk4', 0.01)]
    return {'seconds': seconds, 'seeds': seeds, 'runs': runs, 'res': res, 'rest': rest,
            'theory': theory}


def figure(result: dict, path: str) -> str:
    """lyapunov.png: the exponents per case and scheme, the running estimate, T_r check."""
    res, runs, theory = result['res'], result['runs'], result['theory']
    seeds, seconds = result['seeds'], result['seconds']
    fig, axes = pl.figure(1, 3, size=(15, 4.6))
    ax = axes[0, 0]
    colours = {SCHEMES[0]: pl.BLUE, SCHEMES[1]: pl.GREEN, SCHEMES[2]: pl.RED}
    for j, (variant, where) in enumerate(CASES):
        for k, (method, dt) in enumerate(SCHEMES):
            s = res[('case', variant, where, method, dt)]
            ax.errorbar(j + 0.2 * (k - 1), s['mean'], yerr=2 * s['se_seeds'], fmt='o',
                        color=colours[(method, dt)], capsize=3,
                        label=f'{method} {dt:g}' if j == 0 else None)
            ax.plot([j + 0.2 * (k - 1)] * len(s['exponents']), s['exponents'], '.',
                    color=colours[(method, dt)], alpha=0.35, ms=4)
    ax.axhline(0, color='k', lw=0.8)
    ax.set_xticks(range(len(CASES)), [f'{v}, {w}' for v, w in CASES])
    ax.set_ylabel(r'largest Lyapunov exponent $\lambda$ (1/s)')
    ax.legend(fontsize=8)
    ax.set_title(f'{len(seeds)} seeds x {seconds:g} s; bars: 2 s.e. over seeds', fontsize=10)
    ax = axes[0, 1]
    for j, (variant, where) in enumerate(CASES):
        r = runs[('case', variant, where, 'rk4', 0.01)][0]
        g = np.asarray(r['growth'], float)
        t = np.arange(1, len(g) + 1) * r['interval_s']
        ax.plot(t, np.cumsum(g) / t, color=pl.target_colour(j), label=f'{variant}, {where}')
    for (method, dt) in SCHEMES[:1]:
        r = runs[('fixpoint', method, dt)][0]
        g = np.asarray(r['growth'], float)
        t = np.arange(1, len(g) + 1) * r['interval_s']
        ax.plot(t, np.cumsum(g) / t, color='k', label='constant f, fixpoint')
    ax.axhline(theory, color='k', ls=':', lw=1, label=f'linearised: {theory:.3f} 1/s')
    ax.axhline(0, color=pl.GREY, lw=0.8)
    ax.set_xscale('log')
    ax.set_xlabel('t (s) after the transient')
    ax.set_ylabel(r'running estimate of $\lambda$ (1/s)')
    ax.legend(fontsize=7)
    ax.set_title('convergence of the estimate (RK4 0.01, seed 0)', fontsize=10)
    ax = axes[0, 2]
    trs = list(RENORM_CHECK)
    m = [res[('renorm', tr)]['mean'] for tr in trs]
    e = [2 * res[('renorm', tr)]['se_seeds'] for tr in trs]
    ax.errorbar(trs, m, yerr=e, fmt='s-', color=pl.BLUE, capsize=3)
    ax.set_xscale('log')
    ax.minorticks_off()
    ax.set_xticks(trs, [f'{x:g}' for x in trs])
    ax.set_xlabel('renormalisation interval $T_r$ (s)')
    ax.set_ylabel(r'$\lambda$ (1/s), ED moving, RK4 0.01')
    ax.set_title('independent of $T_r$ (same seeds)', fontsize=10)
    fig.suptitle('Largest Lyapunov exponent, two-trajectory renormalisation '
                 f'(d0 = {D0:g}, T_r = {RENORM_S:g} s, {TRANSIENT_S:g} s transient)',
                 fontsize=10)
    return pl.save(fig, path)


def tables(result: dict) -> tuple[list, list, list, list]:
    """(case rows, fixpoint rows, T_r rows, CSV rows) of the result."""
    res, theory, seconds = result['res'], result['theory'], result['seconds']
    trs = list(RENORM_CHECK)
    rows, csv = [], []
    for variant, where in CASES:
        cells = [f'{variant}, {where} object' + ('s' if where == 'moving' else '')]
        for method, dt in SCHEMES:
            s = res[('case', variant, where, method, dt)]
            cells.append(fmt(s))
            csv.append([variant, where, method, dt, RENORM_S, s['mean'], s['sd'], s['se_seeds'],
                        s['se_batches'], s['seeds'], seconds])
        rows.append(cells)
    fp_rows = []
    for method, dt in SCHEMES[:2]:
        s = res[('fixpoint', method, dt)]
        fp_rows.append([f'{method} {dt:g}', fmt(s, 4), f'{theory:.4f}',
                        f"{s['mean'] - theory:+.4f}"])
        csv.append(['DT-fixpoint', 'fixed', method, dt, RENORM_S, s['mean'], s['sd'],
                    s['se_seeds'], s['se_batches'], s['seeds'], seconds])
    tr_rows = []
    for tr in trs:
        s = res[('renorm', tr)]
        tr_rows.append([f'{tr:g}', fmt(s)])
        if tr != RENORM_S:
            csv.append(['ED', 'moving', 'rk4', 0.01, tr, s['mean'], s['sd'], s['se_seeds'],
                        s['se_batches'], s['seeds'], seconds])
    return rows, fp_rows, tr_rows, csv


def run(ctx) -> str:
    result = compute(ctx)
    figure(result, ctx.path('lyapunov.png'))
    rows, fp_rows, tr_rows, csv = tables(result)
    res, seconds = result['res'], result['seconds']
    ctx.write_csv('lyapunov.csv', ['variant', 'objects', 'integrator', 'dt', 'renorm_s',
                                   'exponent', 'exponent_sd', 'se_seeds', 'se_batches',
                                   'seeds', 'seconds'], csv)
    ctx.write_json('lyapunov.json', {
        'seconds': seconds, 'seeds': result['seeds'], 'renorm_s': RENORM_S,
        'transient_s': TRANSIENT_S,
        'd0': D0, 'fixpoint_theory': result['theory'], 'fixpoint_rest_state': result['rest'],
        'results': {' '.join(str(x) for x in k): v for k, v in res.items()}})
    return report(result, rows, fp_rows, tr_rows)


def report(result: dict, rows: list, fp_rows: list, tr_rows: list) -> str:
    """The section of REPORT.md, its sentences computed from the exponents."""
    res, seeds, seconds = result['res'], result['seeds'], result['seconds']
    faults = sum(v['engine_faults'] for k, v in res.items()
                 if not (k[0] == 'renorm' and k[1] == RENORM_S))
    total = sum(v['seeds'] + v['engine_faults'] for k, v in res.items()
                if not (k[0] == 'renorm' and k[1] == RENORM_S))
    ed = res[('case', 'ED', 'moving', 'rk4', 0.01)]
    ed2 = res[('case', 'ED', 'moving', 'rk4', 0.005)]

    def gap(x, y):
        return abs(x['mean'] - y['mean']) / float(np.hypot(x['se_seeds'], y['se_seeds']))
    converged, unconverged, euler_gap = [], [], []
    for v, w in CASES:
        a, b, e = (res[('case', v, w, m, d)] for m, d in SCHEMES)
        (converged if gap(a, b) <= 2 else unconverged).append(f'{v} ({w}, {gap(a, b):.1f})')
        euler_gap.append(f'{v} ({w}) {gap(e, b):.1f}')
    fx = res[('case', 'ED', 'fixed', 'rk4', 0.005)]
    if fx['mean'] > 3 * fx['se_seeds']:
        fixed_text = ('The ED arm on the resting object (Fig. 7) has a positive exponent, '
                      f"{fx['mean']:.3f} ± {fx['se_seeds']:.3f} 1/s (RK4 0.005, {fx['seeds']} "
                      'start states): its motion near the object is chaotic, not a closed limit '
                      'cycle (compare the `fixed` section\'s return map).')
    else:
        fixed_text = ('The ED arm on the resting object (Fig. 7): '
                      f"{fx['mean']:.3f} ± {fx['se_seeds']:.3f} 1/s (RK4 0.005), not positive "
                      'by 3 standard errors: consistent with a limit cycle (exponent 0).')
    efold = f" (a separation e-folds in about {1 / ed2['mean']:.0f} s)" if ed2['mean'] > 0 \
        else ''
    chaotic = [f'{v} ({w})' for v, w in CASES
               if res[('case', v, w, 'rk4', 0.005)]['mean'] >
               3 * max(res[('case', v, w, 'rk4', 0.005)]['se_seeds'], 1e-12)]
    lines = [
        '## Is the exploration chaotic? Largest Lyapunov exponents', '',
        'Two-trajectory renormalisation (`core/lyapunov.py`): two arms of one engine ensemble with '
        'the same seed, hence the same object paths, the second moved d0 = '
        f'{D0:g} away (a random direction in (alpha, beta, v_alpha, v_beta, the variant\'s '
        f'state, b_i)) after a {TRANSIENT_S:g} s transient, renormalised every T_r = '
        f'{RENORM_S:g} s; lambda = mean ln(d/d0) / T_r. With moving objects the system is '
        'driven: lambda is the exponent of the arm given the object paths. '
        f'{len(seeds)} seeds x {seconds:g} s per cell; cells: mean ± standard error over the '
        'seeds (in brackets: the batch-means standard error of the pooled growth series, 20 '
        'batches per run). A third arm per run, an unperturbed copy of the first, must stay '
        'equal to it bit for bit; runs where the engine broke that are dropped and counted: '
        f'{faults} of {total} here. Files: `lyapunov.png`, `lyapunov.csv`, `lyapunov.json`.',
        '',
        table(['case', 'RK4 dt = 0.01 (1/s)', 'RK4 dt = 0.005 (1/s)',
               'Euler dt = 0.01 (1/s), the paper\'s'], rows), '',
        '**Method checks.** The known system: the constant-dissipation arm on Fig. 7\'s object '
        f"(DT with b_max = 0, f_0 = {FIXPOINT['f_0']} 1/s, bias time constants 0.1 s), whose "
        'largest exponent is the largest real part of the eigenvalues of Eq. (5) linearised at '
        'its rest state (Hessian of U by central differences):', '',
        table(['scheme', 'measured (1/s)', 'linearised (1/s)', 'difference'], fp_rows), '',
        'Renormalisation interval (ED, moving objects, RK4 0.01, the same seeds):', '',
        table(['T_r (s)', 'lambda (1/s)'], tr_rows), '',
        f"**Finding.** With moving objects ED's lambda is {ed['mean']:.3f} ± "
        f"{ed['se_seeds']:.3f} 1/s at RK4 0.01 and {ed2['mean']:.3f} ± {ed2['se_seeds']:.3f} "
        f"1/s at RK4 0.005" + efold + '. Positive by more than 3 standard errors over the '
        'seeds at RK4 0.005 (chaotic): ' + (', '.join(chaotic) or 'none') +
        '. Converged in dt (RK4 0.01 against 0.005 within 2 combined standard errors): ' +
        (', '.join(converged) or 'none') + '; not: ' + (', '.join(unconverged) or 'none') +
        '. The paper\'s Euler 0.01 against RK4 0.005, difference in combined standard '
        'errors: ' + ', '.join(euler_gap) + '. ' + fixed_text]
    return '\n'.join(lines)
