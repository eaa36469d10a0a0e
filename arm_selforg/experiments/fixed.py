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
from ..core.kernels import arm_points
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


def crossings(t: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Times of upward zero crossings of x (linear interpolation)."""
    k = np.nonzero((x[:-1] < 0) & (x[1:] >= 0))[0]
    return t[k] - x[k] * (t[k + 1] - t[k]) / (x[k + 1] - x[k])


def limit_cycle_period(tr: np.ndarray, col: dict) -> dict:
    """Period of the late-time motion from the upward zero crossings of f0 (d0): the smallest
    number m of crossing intervals after which the state repeats, and the mean of the sums of
    m consecutive intervals."""
    t, d0 = tr[:, col['t']], tr[:, col['f0']]
    late = t >= t[-1] / 2
    tc = crossings(t[late], d0[late])
    if len(tc) < 4:
        return {'period_s': float('nan'), 'crossings': int(len(tc))}
    idx = np.searchsorted(t, tc)
    state = np.stack([np.cos(tr[idx, col['alpha']]), np.sin(tr[idx, col['alpha']]),
                      np.cos(tr[idx, col['beta']]), np.sin(tr[idx, col['beta']]),
                      tr[idx, col['v_alpha']], tr[idx, col['v_beta']]], axis=1)
    best = None
    for m in range(1, min(6, len(tc) // 3) + 1):
        err = float(np.max(np.abs(state[m:] - state[:-m])))
        if err < 0.05:
            best = m
            break
    m = best or 1
    sums = tc[m:] - tc[:-m]
    return {'period_s': float(np.mean(sums)), 'period_sd_s': float(np.std(sums)),
            'crossings_per_period': m, 'crossings': int(len(tc)),
            'repeats': best is not None}


def run(ctx) -> str:
    ed = fixed_params('ED')
    steps_cycle = ctx.steps(200_000, 60_000)
    every = 5
    cycle_point = (ed, steps_cycle, [0], {'trace_every': every,
                                          'trace_rows': -(-steps_cycle // every)})
    alphas = np.linspace(0.0, 2 * math.pi, 12, endpoint=False)
    betas = np.linspace(0.3, 2 * math.pi - 0.3, 8)
    steps_fp = ctx.steps(30_000, 20_000)
    fp_points = []
    for a in alphas:
        for b in betas:
            fp_points.append((fixed_params('DT', f_0=F0_CONSTANT, b_max=0.0,
                                           alpha0=float(a), beta0=float(b)), steps_fp, [0], {}))
    runs = run_points(ctx, [cycle_point] + fp_points, 'fixed')
    tr, col = np.asarray(runs[0][0]['trace']), columns(runs[0][0])
    per = limit_cycle_period(tr, col)
    # --- figure: Fig. 7-like panels for the last ~3 periods, plus the fixpoints -----------
    fig = pl.plt.figure(figsize=(13, 9))
    gs = fig.add_gridspec(4, 2, width_ratios=[2.2, 1])
    axes = [fig.add_subplot(gs[i, 0]) for i in range(4)]
    span = 3 * per['period_s'] if np.isfinite(per['period_s']) else 100.0
    window = tr[tr[:, col['t']] >= tr[-1, col['t']] - span]
    pl.timeseries_panels(axes, series(window, col, 1))
    axes[0].set_title(f'ED, object at (3/8, 3/8) L: limit cycle, period '
                      f'{per["period_s"]:.2f} s', loc='left', fontsize=10)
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
    # fixpoints
    ends = []
    for (prm, *_), rr in zip(fp_points, runs[1:]):
        a, b, va, vb = rr[0]['final_arm']
        ex, ey, hxe, hye = (float(v[0]) for v in arm_points([a], [b], prm.l1, prm.l2))
        ends.append({'alpha0': prm.alpha0, 'beta0': prm.beta0, 'alpha': a, 'beta': b,
                     'bend': 'left' if math.sin(b) > 0 else 'right',
                     'R': math.hypot(hxe - x0, hye - y0), 'speed': math.hypot(va, vb),
                     'points': (ex, ey, hxe, hye)})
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
    pl.save(fig, ctx.path('fixed.png'))
    converged = [e for e in ends if e['R'] < 1e-2 and e['speed'] < 1e-3]
    left = [e for e in converged if e['bend'] == 'left']
    right = [e for e in converged if e['bend'] == 'right']

    def spread(group, key):
        if not group:
            return 'n/a'
        vals = np.unwrap([g[key] for g in group])
        return f'{np.mean(vals) % (2 * math.pi):.4f} (spread {np.ptp(vals):.1e})'
    ctx.write_json('fixed.json', {'limit_cycle': per, 'steps_cycle': steps_cycle,
                                  'fixpoint_runs': ends, 'f_0': F0_CONSTANT,
                                  'steps_fixpoint': steps_fp})
    rows = [['ED limit-cycle period (s)',
             f"{per['period_s']:.3f} ± {per.get('period_sd_s', float('nan')):.1e}"],
            ['f0 zero crossings per period', str(per.get('crossings_per_period', 'n/a'))],
            ['state repeats after one period (to 0.05)', str(per.get('repeats'))],
            ['constant f: runs ending on the object at rest',
             f'{len(converged)} of {len(ends)}'],
            ['left bend: runs, final (alpha, beta)',
             f"{len(left)}: {spread(left, 'alpha')}, {spread(left, 'beta')}"],
            ['right bend: runs, final (alpha, beta)',
             f"{len(right)}: {spread(right, 'alpha')}, {spread(right, 'beta')}"]]
    return '\n'.join([
        '## A single resting object (Fig. 7)', '',
        f'Object fixed at (3/8, 3/8) L = (0.75, 0.75) m, deterministic. ED: {steps_cycle:.0e} '
        f'steps from rest; the period is measured over the second half. Fixpoints: constant '
        f'f = f_0 = {F0_CONSTANT} 1/s (DT variant with b_max = 0, i.e. no bias: exactly Eq. '
        f'(5) with f = f_0), {len(ends)} runs of {steps_fp:.0e} steps from a 12 x 8 grid of '
        'initial (alpha, beta), at rest. Files: `fixed.png`, `fixed.json`.', '',
        table(['quantity', 'value'], rows), '',
        'Paper: the constant-dissipation arm has two stable fixpoints, a right and a left bend '
        '-- we find exactly two end states, the two mirror solutions of the inverse kinematics '
        'for the object. With ED the arm settles into a limit cycle that revisits the '
        'destabilized fixpoint; the paper gives no period (its figure\'s axis is not in the '
        'text), so the number is ours. Eq. (9) does not apply here (v_tar_max = 0), as the '
        'paper notes.'])
