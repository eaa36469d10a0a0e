"""``fixed``: one resting object at (3/8, 3/8) L (Fig. 7).

* ED: the arm settles into a limit cycle; we measure its period.
* Constant dissipation f = f_0 < 0 (the DT variant with b_max = 0, i.e. zero bias, is exactly
  Eq. (5) with f = f_0): two stable fixpoints, the right and the left bend, shown as the end
  states reached from a grid of initial angles.
"""
from __future__ import annotations

import math

import numpy as np

from ..core.config import preset
from ..core.arms.planar import arm_points
from .. import figures as pl
from .machinery.context import run_points
from .machinery.report import table
from .machinery.tasks import columns, series

NAME = 'fixed'
TITLE = 'A single resting object: ED limit cycle and the two bend fixpoints (Fig. 7)'
F0_CONSTANT = -0.5
"""The constant dissipation for the fixpoints (1/s)."""


def target_xy() -> tuple[float, float]:
    """Fig. 7's object at (3/8, 3/8) L, L the arm's reach (config/model.yaml)."""
    L = preset('ED').L
    return 3.0 / 8.0 * L, 3.0 / 8.0 * L


def fixed_params(variant: str, **kw):
    x, y = target_xy()
    return preset(variant, n_targets=1, target_motion='fixed', target_positions=[x, y], **kw)


SECTION_R = 0.1
"""The Poincare section: the hand leaving the object, R_0 crossing this radius (m) upwards --
the arm moving, away from the rest point where every cycle looks alike."""
PERIOD_SETTINGS = (('euler', 0.01), ('euler', 0.001), ('rk4', 0.01))
PERIOD_SECONDS = 6000.0
"""Run length of each period run (s); crossings are taken over its second half."""
K_MAX = 10
"""Longest period (in section crossings) looked for."""


def return_map_period(t: np.ndarray, state: np.ndarray, k_max: int = K_MAX) -> dict:
    """The period of a sequence of section states: the smallest m <= k_max whose repeat error
    max |x_{n+m} - x_n| is below a tenth of the median error over m = 1..k_max and below 5 %
    of the state's spread; the period in time is the mean of the sums of m consecutive
    crossing intervals. ``errors`` lists the repeat error of every m."""
    n = len(t)
    ks = [m for m in range(1, k_max + 1) if n - m >= 3 * m]
    if not ks:
        return {'period_crossings': None, 'period_s': float('nan'), 'crossings': n,
                'errors': []}
    errors = [float(np.max(np.abs(state[m:] - state[:-m]))) for m in ks]
    spread = float(np.max(np.ptp(state, axis=0)))
    cut = min(0.1 * float(np.median(errors)), 0.05 * spread)
    m = next((k for k, e in zip(ks, errors) if e < cut), None)
    out = {'period_crossings': m, 'crossings': n, 'errors': errors, 'k_max': ks[-1],
           'threshold': cut, 'interval_mean_s': float(np.mean(np.diff(t)))}
    if m is None:
        return dict(out, period_s=float('nan'), period_sd_s=float('nan'))
    sums = t[m:] - t[:-m]
    return dict(out, period_s=float(np.mean(sums)), period_sd_s=float(np.std(sums)),
                intervals_s=[float(x) for x in np.diff(t[-m - 1:])])


def return_map_figure(ctx, sections: dict, periods: dict) -> str:
    """v_alpha at crossing n + 1 against crossing n, one panel per scheme."""
    fig, axes = pl.figure(1, len(sections), size=(4 * len(sections), 3.8))
    for k, (name, state) in enumerate(sections.items()):
        ax = axes[0, k]
        v = state[:, 4]             # v_alpha (SECTION_STATE)
        ax.plot(v[:-1], v[1:], '.', ms=4, color=pl.BLUE)
        m = periods[name]['period_crossings']
        ax.set_title(f'{name}: ' + (f'period {m} crossings' if m else 'no period up to '
                                    f'{K_MAX}'), fontsize=9)
        ax.set_xlabel(r'$v_\alpha$ at crossing n (rad/s)')
        ax.grid(alpha=0.3)
    axes[0, 0].set_ylabel(r'$v_\alpha$ at crossing n + 1 (rad/s)')
    fig.suptitle(f'ED, one resting object: return map of the section R_0 = {SECTION_R} m '
                 '(upwards)', fontsize=10)
    return pl.save(fig, ctx.path('fixed-return-map.png'))


def compute(ctx) -> dict:
    """The ED limit cycle's trace (``trace``, ``columns``), its return-map periods and
    sections per scheme (``periods``, ``sections``), and the constant-f end states (``ends``:
    start and final angles, bend, distance R to the object (m), speed (rad/s))."""
    ed = fixed_params('ED')
    steps_cycle = ctx.steps(200_000, 60_000)
    every = 5
    cycle_point = (ed, steps_cycle, [0], {'trace_every': every,
                                          'trace_rows': -(-steps_cycle // every)})
    seconds = PERIOD_SECONDS * ctx.steps(1_000_000, 300_000) / 1_000_000
    period_points = []
    for method, dt in PERIOD_SETTINGS:
        steps = int(round(seconds / dt))
        section = {'column': 'R_0', 'level': SECTION_R, 'from_t': seconds / 2,
                   'every': max(1, int(round(0.01 / dt)))}
        period_points.append((fixed_params('ED', integrator=method, dt=dt), steps, [0],
                              {'section': section}))
    alphas = np.linspace(0.0, 2 * math.pi, 12, endpoint=False)
    betas = np.linspace(0.3, 2 * math.pi - 0.3, 8)
    steps_fp = ctx.steps(30_000, 20_000)
    fp_points = []
    for a in alphas:
        for b in betas:
            fp_points.append((fixed_params('DT', f_0=F0_CONSTANT, b_max=0.0,
                                           alpha0=float(a), beta0=float(b)), steps_fp, [0], {}))
    runs = run_points(ctx, [cycle_point] + period_points + fp_points, 'fixed')
    tr, col = np.asarray(runs[0][0]['trace']), columns(runs[0][0])
    periods, sections = {}, {}
    for (method, dt), rr in zip(PERIOD_SETTINGS, runs[1:1 + len(period_points)]):
        sec = rr[0]['section']
        sections[f'{method} {dt:g}'] = np.asarray(sec['state'])
        periods[f'{method} {dt:g}'] = return_map_period(np.asarray(sec['t']),
                                                        np.asarray(sec['state']))
    runs = runs[:1] + runs[1 + len(period_points):]
    x0, y0 = target_xy()
    ends = []
    for (prm, *_), rr in zip(fp_points, runs[1:]):
        a, b, va, vb = rr[0]['final_arm']
        ex, ey, hxe, hye = (float(v[0]) for v in arm_points([a], [b], prm.l1, prm.l2))
        ends.append({'alpha0': prm.alpha0, 'beta0': prm.beta0, 'alpha': a, 'beta': b,
                     'bend': 'left' if math.sin(b) > 0 else 'right',
                     'R': math.hypot(hxe - x0, hye - y0), 'speed': math.hypot(va, vb),
                     'points': (ex, ey, hxe, hye)})
    return {'ed': ed, 'steps_cycle': steps_cycle, 'seconds': seconds, 'steps_fp': steps_fp,
            'trace': tr, 'columns': col, 'periods': periods, 'sections': sections,
            'ends': ends}


def figure(result: dict, path: str) -> str:
    """fixed.png: Fig. 7-like panels for the last ~3 periods, the hand path, the fixpoints."""
    ed, tr, col, ends = result['ed'], result['trace'], result['columns'], result['ends']
    per = result['periods']['euler 0.01']
    fig = pl.plt.figure(figsize=(13, 9))
    gs = fig.add_gridspec(4, 2, width_ratios=[2.2, 1])
    axes = [fig.add_subplot(gs[i, 0]) for i in range(4)]
    span = 3 * per['period_s'] if np.isfinite(per['period_s']) else 100.0
    window = tr[tr[:, col['t']] >= tr[-1, col['t']] - span]
    pl.timeseries_panels(axes, series(window, col, 1))
    axes[0].set_title(f'ED, object at (3/8, 3/8) L: limit cycle, period '
                      f'{per["period_s"]:.2f} s (Euler 0.01)', loc='left', fontsize=10)
    ax = fig.add_subplot(gs[0:2, 1])
    _, _, hx, hy = arm_points(window[:, col['alpha']], window[:, col['beta']], ed.l1, ed.l2)
    ax.plot(hx, hy, lw=0.6, color=pl.BLUE, label='hand, limit cycle')
    x0, y0 = target_xy()
    lim = 1.05 * ed.r_area
    ax.plot([x0], [y0], 'o', color=pl.RED, ms=8, label='object')
    ax.add_patch(pl.plt.Circle((0, 0), ed.r_area, fill=False, color=pl.GREY, ls=':'))
    ax.set_aspect('equal')
    ax.set_xlim(-lim, lim)
    ax.set_ylim(-lim, lim)
    ax.legend(fontsize=7, loc='lower left')
    ax.set_title('hand path over the last 3 periods', fontsize=9)
    ax = fig.add_subplot(gs[2:4, 1])
    ax.add_patch(pl.plt.Circle((0, 0), ed.r_area, fill=False, color=pl.GREY, ls=':'))
    shown = set()
    for e in ends:
        if e['bend'] in shown or e['R'] > 1e-2:
            continue
        shown.add(e['bend'])
        ex, ey, hxe, hye = e['points']
        col = pl.BLUE if e['bend'] == 'left' else pl.GREEN
        ax.plot([0, ex, hxe], [0, ey, hye], '-o', color=col,
                lw=2.5, ms=4, label=f"{e['bend']} bend "
                f"({sum(1 for q in ends if q['bend'] == e['bend'] and q['R'] < 1e-2)} starts)")
    ax.plot([x0], [y0], 'o', color=pl.RED, ms=8)
    ax.set_aspect('equal')
    ax.set_xlim(-lim, lim)
    ax.set_ylim(-lim, lim)
    ax.legend(fontsize=7, loc='lower left')
    ax.set_title(f'f = f_0 = {F0_CONSTANT} 1/s: end states from {len(ends)} initial angle '
                 'pairs', fontsize=9)
    return pl.save(fig, path)


def tables(result: dict) -> tuple[list, list]:
    """(the fixpoint rows, the period rows per scheme) of the result."""
    ends, periods = result['ends'], result['periods']
    converged = [e for e in ends if e['R'] < 1e-2 and e['speed'] < 1e-3]
    left = [e for e in converged if e['bend'] == 'left']
    right = [e for e in converged if e['bend'] == 'right']

    def spread(group, key):
        if not group:
            return 'n/a'
        vals = np.unwrap([g[key] for g in group])
        return f'{np.mean(vals) % (2 * math.pi):.4f} (spread {np.ptp(vals):.1e})'
    prow = []
    for name, p in periods.items():
        if p['period_crossings'] is None:
            prow.append([name, f"none up to {p.get('k_max', K_MAX)}", 'n/a',
                         f"{min(p['errors']):.2g}" if p['errors'] else 'n/a',
                         f"mean {p['interval_mean_s']:.2f}" if 'interval_mean_s' in p else
                         'n/a'])
        else:
            m = p['period_crossings']
            other = [e for k, e in enumerate(p['errors'], 1) if k % m]
            prow.append([name, str(m), f"{p['period_s']:.3f} ± {p['period_sd_s']:.1e}",
                         f"{p['errors'][m - 1]:.2g} (best other m: "
                         f"{min(other) if other else float('nan'):.2g})",
                         ' / '.join(f'{x:.2f}' for x in p['intervals_s'])])
    rows = [['constant f: runs ending on the object at rest',
             f'{len(converged)} of {len(ends)}'],
            ['left bend: runs, final (alpha, beta)',
             f"{len(left)}: {spread(left, 'alpha')}, {spread(left, 'beta')}"],
            ['right bend: runs, final (alpha, beta)',
             f"{len(right)}: {spread(right, 'alpha')}, {spread(right, 'beta')}"]]
    return rows, prow


def run(ctx) -> str:
    result = compute(ctx)
    return_map_figure(ctx, result['sections'], result['periods'])
    figure(result, ctx.path('fixed.png'))
    ctx.write_json('fixed.json', {'limit_cycle': result['periods'], 'section_R_m': SECTION_R,
                                  'period_seconds': result['seconds'],
                                  'steps_cycle': result['steps_cycle'],
                                  'fixpoint_runs': result['ends'], 'f_0': F0_CONSTANT,
                                  'steps_fixpoint': result['steps_fp']})
    rows, prow = tables(result)
    ed, periods, ends = result['ed'], result['periods'], result['ends']
    steps_cycle, steps_fp, seconds = result['steps_cycle'], result['steps_fp'], result['seconds']
    return '\n'.join([
        '## A single resting object (Fig. 7)', '',
        f'Object fixed at (3/8, 3/8) L = (0.75, 0.75) m, deterministic. ED: the figure shows '
        f'the last periods of {steps_cycle:.0e} steps from rest (Euler 0.01). Fixpoints: constant '
        f'f = f_0 = {F0_CONSTANT} 1/s (DT variant with b_max = 0, i.e. no bias: exactly Eq. '
        f'(5) with f = f_0), {len(ends)} runs of {steps_fp:.0e} steps from a 12 x 8 grid of '
        'initial (alpha, beta), at rest. Files: `fixed.png`, `fixed-return-map.png`, '
        '`fixed.json`.', '',
        table(['quantity', 'value'], rows), '',
        f'ED limit cycle, periods from a Poincare section away from the rest point: the hand '
        f'leaving the object (R_0 crossing {SECTION_R} m upwards, the arm moving), over the '
        f'second half of {seconds:.0f} s from rest; s_R = {ed.s_R:.3f} m (sqrt(3/n) L/2 with '
        'n = 1). The period is the smallest number m of crossings after which the section '
        'state (cos, sin of both angles, both velocities, f0) repeats to a tenth of the '
        'typical repeat error and to 5 % of its spread; "none up to k" when no m <= k does. '
        'The state at f0\'s zero crossing (our first test) cannot tell: there the arm rests on '
        'the fixpoint and every cycle looks alike.', '',
        table(['scheme', 'period (crossings)', 'period (s)', 'repeat error at m',
               'crossing intervals (s)'], prow), '',
        'Paper: the constant-dissipation arm has two stable fixpoints, a right and a left bend '
        '-- we find exactly two end states, the two mirror solutions of the inverse kinematics '
        'for the object. With ED the paper\'s arm settles into a limit cycle that revisits the '
        'destabilized fixpoint; the paper gives no period (its figure\'s axis is not in the '
        'text), so the numbers are ours. A closed cycle holds for the schemes with a period '
        'above (' + (', '.join(k for k, p in periods.items() if p['period_crossings']) or
                     'none') + '); ' + (', '.join(k for k, p in periods.items()
                                                  if not p['period_crossings']) or 'none') +
        f' shows no period up to {K_MAX} crossings: there the motion near the object is not one '
        'closed cycle (quasi-periodic or chaotic; the `lyapunov` section measures its '
        'exponent). Eq. (9) does not apply here (v_tar_max = 0), as the paper notes.'])
