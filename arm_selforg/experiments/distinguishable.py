"""``distinguishable``: one step past the paper -- distinguishable targets (DT), Eq. (10).

Constant dissipation f = f_0 < 0 and a bias b_i(t) per object, R_i -> sqrt(R_i^2 + b_i^2).
The bias evolution (``arm_selforg.core.variants.dt``, docs/CHOICES.md): object i charges
while it is the object nearest to the hand and is followed (Eq. (9)) or already charging
(b_i > b_max / 10), tau_b_up db_i/dt = b_max w_i - b_i; otherwise it discharges,
tau_b_down db_i/dt = -b_i. A charged object's well is flat: the arm slides off to another one.

Compared with ED using the bias-free geometric criterion (``tasks.geometric_score``), because
Eq. (9)'s U < E_t stops holding as soon as b_i grows. Shown: residence times and P_new against
ED, the order of visits (alternation or cycle, set by the bias), and the share of time each object
gets set by the weights w_i (``b_weights``).
"""
from __future__ import annotations

import numpy as np

from ..core.config import preset
from .. import figures as pl
from .machinery.context import pm, run_points, stat
from .machinery.report import table
from .machinery.tasks import close_radius, columns, distances

NAME = 'distinguishable'
TITLE = 'Distinguishable targets, Eq. (10), against ED'
F_0 = preset('DT').f_0
"""The constant dissipation of the DT runs (1/s): config/dt.yaml's."""
WEIGHTS = [[1.0, 1.0, 1.0], [1.0, 0.6, 0.3], [1.0, 1.0, 0.0]]
ORDER_SCAN = [(b, td) for b in (0.6, 1.0, 1.5) for td in (30.0, 120.0)]
"""(b_max, tau_b_down) pairs: how deep and how long-lived the bias is sets the visit order."""


def dt_params(**kw):
    return preset('DT', f_0=F_0, **kw)


def visits(targets) -> np.ndarray:
    """The sequence of objects visited: episode targets with repeats merged."""
    t = np.asarray(targets, int)
    if not len(t):
        return t
    return t[np.concatenate([[True], t[1:] != t[:-1]])]


def cyclic_fraction(targets) -> float:
    """Among visit triples a -> b -> c, the fraction with c != a (n = 3: 0.5 for a random
    choice of the next object, 1 for a strict cycle)."""
    v = visits(targets)
    if len(v) < 3:
        return float('nan')
    return float(np.mean(v[2:] != v[:-2]))


def compute(ctx) -> dict:
    """The runs: ED and DT (``r_ed``, ``r_dt``), DT per weight (``r_w``, in WEIGHTS order),
    per (b_max, tau_b_down) of ORDER_SCAN (``scan_runs``) and one traced DT run."""
    steps = ctx.steps(1_000_000, 100_000)
    seeds = ctx.seeds(4, 2)
    opts = {'geometric': True, 'geo_every': 10}
    ed = preset('ED')
    base = dt_params()
    points = [(ed, steps, seeds, opts), (base, steps, seeds, opts)]
    points += [(dt_params(b_weights=w), steps, seeds, opts) for w in WEIGHTS[1:]]
    scan_keys = [k for k in ORDER_SCAN if k != (base.b_max, base.tau_b_down)]
    points += [(dt_params(b_max=b, tau_b_down=td), steps, seeds, opts) for b, td in scan_keys]
    window = 300.0
    tr_steps = int(round(window / base.dt))
    points.append((base, tr_steps, [0], {'trace_every': 2, 'trace_rows': tr_steps // 2}))
    runs = run_points(ctx, points, 'distinguishable')
    r_ed, r_dt = runs[0], runs[1]
    r_w = [r_dt] + runs[2:2 + len(WEIGHTS) - 1]
    k = 2 + len(WEIGHTS) - 1
    scan_runs = {(base.b_max, base.tau_b_down): r_dt}
    for key in scan_keys:
        scan_runs[key] = runs[k]
        k += 1
    return {'steps': steps, 'seeds': seeds, 'ed': ed, 'base': base, 'r_ed': r_ed,
            'r_dt': r_dt, 'r_w': r_w, 'scan_runs': scan_runs, 'r_trace': runs[k]}


def geo(rr, key):
    """Mean and seed s.d. of a geometric-criterion statistic."""
    return stat(rr, key, sub='geo')


def tables(result: dict) -> dict:
    """The comparison, share and order rows, with the numbers the figure draws (``shares``:
    mean and s.d. per weight; ``cyclic``: b_max -> fraction per tau_b_down; ``ed_cyclic``)."""
    steps, r_ed, r_dt = result['steps'], result['r_ed'], result['r_dt']
    share_rows, shares = [], []
    for w, rr in zip(WEIGHTS, result['r_w']):
        sh = np.array([r['geo']['share'] for r in rr])
        m, s = sh.mean(axis=0), sh.std(axis=0, ddof=1) if len(sh) > 1 else 0 * sh[0]
        shares.append((m, s))
        share_rows.append(['(' + ', '.join(f'{x:g}' for x in w) + ')',
                           ', '.join(f'{a:.3f} ± {b:.3f}' for a, b in zip(m, s)),
                           pm(*geo(rr, 'p_close')), pm(*geo(rr, 'p_new'))])
    ed_cyc = np.nanmean([cyclic_fraction(r['geo']['targets']) for r in r_ed])
    order_rows, cyclic = [], {}
    tds = sorted({td for _, td in ORDER_SCAN})
    for b in sorted({b for b, _ in ORDER_SCAN}):
        cyc = [np.nanmean([cyclic_fraction(r['geo']['targets'])
                           for r in result['scan_runs'][(b, td)]]) for td in tds]
        cyclic[b] = cyc
        for td, c in zip(tds, cyc):
            rr = result['scan_runs'][(b, td)]
            order_rows.append([f'{b:g}', f'{td:g}', f'{c:.3f}', pm(*geo(rr, 'p_close')),
                               pm(*geo(rr, 'p_new'))])
    cmp_rows = []
    for name, rr, r0 in (('ED', r_ed, result['ed']), ('DT', r_dt, result['base'])):
        cyc_v = np.nanmean([cyclic_fraction(r['geo']['targets']) for r in rr])
        per_visit = np.mean([steps * r0.dt / max(1, len(visits(r['geo']['targets'])))
                             for r in rr])
        cmp_rows.append([name, pm(*stat(rr, 'p_close')), pm(*stat(rr, 'p_new')),
                         pm(*geo(rr, 'p_close')), pm(*geo(rr, 'p_new')),
                         pm(*geo(rr, 'residence_mean_s'), 2), f'{per_visit:.1f}',
                         f'{cyc_v:.3f}'])
    return {'cmp_rows': cmp_rows, 'share_rows': share_rows, 'order_rows': order_rows,
            'shares': shares, 'cyclic': cyclic, 'tds': tds, 'ed_cyclic': ed_cyc}


def figure(result: dict, t: dict, path: str) -> str:
    """distinguishable.png: residence times, biases and distances, shares, cyclic fraction."""
    base, r_trace = result['base'], result['r_trace']
    fig, axes = pl.figure(2, 2, size=(12, 8.5))
    ax = axes[0, 0]
    bins = np.logspace(-1, 2.5, 36)
    for rr, name, col in ((result['r_ed'], 'ED', pl.RED), (result['r_dt'], 'DT', pl.BLUE)):
        d = np.concatenate([np.asarray(r['geo']['durations_s']) for r in rr])
        ax.hist(d, bins=bins, histtype='step', lw=1.5, color=col, density=True,
                label=f'{name}: mean {d.mean():.2f} s, median {np.median(d):.2f} s')
    ax.set_xscale('log')
    ax.set_yscale('log')
    ax.set_xlabel('residence time (s), geometric criterion')
    ax.set_ylabel('density (1/s)')
    ax.legend(fontsize=8)
    ax.set_title('residence times', fontsize=10)
    ax = axes[0, 1]
    tr, col = np.asarray(r_trace[0]['trace']), columns(r_trace[0])
    tr = tr[tr[:, col['t']] >= 100.0]
    n = base.n_targets
    R = distances(tr, col, n)
    for i in range(n):
        c = pl.target_colour(i)
        ax.plot(tr[:, col['t']], R[:, i], lw=0.7, color=c, alpha=0.55)
        ax.plot(tr[:, col['t']], tr[:, col[f'b_{i}']], lw=1.8, color=c, label=f'$b_{i + 1}$')
    ax.axhline(close_radius(base), color=pl.GREY, ls=':', lw=1)
    ax.set_ylim(0, 2.0)
    ax.set_xlabel('t (s)')
    ax.set_ylabel('$b_i$ (thick), $R_i$ (thin) (m)')
    ax.legend(fontsize=8, loc='upper right', ncol=3)
    ax.set_title('DT, seed 0: biases and distances', fontsize=10)
    ax = axes[1, 0]
    width = 0.8 / len(WEIGHTS)
    for j, (w, (m, s)) in enumerate(zip(WEIGHTS, t['shares'])):
        ax.bar(np.arange(n) + (j - 1) * width, m, width, yerr=s, capsize=2,
               label='w = ' + ', '.join(f'{x:g}' for x in w))
    ax.set_xticks(range(n), [f'object {i + 1}' for i in range(n)])
    ax.set_ylabel('share of the time close to it')
    ax.legend(fontsize=8)
    ax.set_title('b_weights set the share of time', fontsize=10)
    ax = axes[1, 1]
    tds, ed_cyc = t['tds'], t['ed_cyclic']
    for j, (b, cyc) in enumerate(t['cyclic'].items()):
        ax.plot(tds, cyc, 's-', color=pl.target_colour(j), label=f'$b_{{max}}$ = {b:g} m')
    ax.axhline(ed_cyc, color='k', ls='--', lw=1, label=f'ED: {ed_cyc:.2f}')
    ax.axhline(0.5, color=pl.GREY, ls=':', lw=1, label='random next object')
    ax.set_xscale('log')
    ax.set_xticks(tds, [f'{x:g}' for x in tds])
    ax.set_ylim(0, 1)
    ax.set_xlabel(r'$\tau_{b,down}$ (s)')
    ax.set_ylabel('cyclic fraction of visits')
    ax.legend(fontsize=7)
    ax.set_title('DT: the bias sets the order (a -> b -> c vs a -> b -> a)', fontsize=10)
    fig.suptitle(f"Distinguishable targets, f = f_0 = {F_0} 1/s, n = 3; "
                 f"{len(result['seeds'])} seeds x {result['steps']:.0e} steps", fontsize=10)
    return pl.save(fig, path)


def run(ctx) -> str:
    result = compute(ctx)
    t = tables(result)
    figure(result, t, ctx.path('distinguishable.png'))
    base = result['base']
    ctx.write_json('distinguishable.json', {
        'steps': result['steps'], 'seeds': result['seeds'], 'f_0': F_0,
        'bias_params': {'tau_b_up': base.tau_b_up, 'tau_b_down': base.tau_b_down,
                        'b_max': base.b_max},
        'compare': {h: row for h, row in zip(['ED', 'DT'], t['cmp_rows'])},
        'weights': {str(w): row for w, row in zip(WEIGHTS, t['share_rows'])},
        'order_scan': t['order_rows']})
    return report(result, t)


def report(result: dict, t: dict) -> str:
    """The section of REPORT.md, its sentences computed from the tables."""
    steps, seeds, base, ed_cyc = result['steps'], result['seeds'], result['base'], t['ed_cyclic']
    cmp_rows, share_rows, order_rows = t['cmp_rows'], t['share_rows'], t['order_rows']
    return '\n'.join([
        '## One step past the paper: distinguishable targets (Eq. (10))', '',
        f'Variant DT: constant f = f_0 = {F_0} 1/s, R_i -> sqrt(R_i^2 + b_i^2); bias dynamics '
        '(core/variants/dt.py): object i charges, tau_b_up db_i/dt = b_max w_i - b_i, while it is '
        'the nearest object and is followed (Eq. (9)) or already charging (b_i > b_max/10); '
        'otherwise tau_b_down db_i/dt = -b_i. Defaults: tau_b_up = '
        f'{base.tau_b_up:g} s, tau_b_down = {base.tau_b_down:g} s, b_max = {base.b_max:g} m, '
        f'w_i = 1 (YAML: `config/dt.yaml`). {len(seeds)} seeds x {steps:.0e} steps per case. '
        'Files: `distinguishable.png`, `distinguishable.json`.', '',
        f'Scoring: the bias lifts U above E_t while the arm still sits on its object, so Eq. '
        f'(9) reports almost nothing for DT (first columns). Both variants are therefore also '
        f'scored with a bias-free geometric criterion: nearest R_i < r_c = '
        f'{close_radius(base):.3f} m (where a lone unbiased well reaches E_t) and '
        '|v_arm| < v_tar_max, sampled every 10 steps.', '',
        table(['variant', 'Eq. (9) P_close', 'Eq. (9) P_new', 'geometric P_close',
               'geometric P_new', 'mean episode (s)', 'time per visit (s)',
               'cyclic fraction of visits'],
              cmp_rows), '',
        '*Episode*: a maximal run of close samples (it flickers when |v_arm| crosses '
        'v_tar_max); *visit*: consecutive episodes on the same object merged, time per visit = '
        'run time / visits. *Cyclic fraction*: among visits a -> b -> c to different objects '
        'in a row, the share '
        'with c != a: 0.5 when the next object is picked at random among the other two, 1 for '
        'a strict cycle a -> b -> c -> a.', '',
        '**Share of time set by the weights** (objects 1-3, share of the run spent close to '
        'each; a small w_i keeps object i attractive longer; w_i = 0 never gets boring):', '',
        table(['b_weights', 'share per object', 'geometric P_close', 'geometric P_new'],
              share_rows), '',
        '**Order set by the bias** (cyclic fraction against how deep, b_max, and how '
        'long-lived, tau_b_down, the bias is):', '',
        table(['b_max (m)', 'tau_b_down (s)', 'cyclic fraction', 'geometric P_close',
               'geometric P_new'], order_rows), '',
        f'ED\'s cyclic fraction is {ed_cyc:.2f} ('
        + ('close to' if abs(ed_cyc - 0.5) < 0.05 else 'below' if ed_cyc < 0.5 else 'above')
        + ' the 0.5 of a random pick of the next object). With a shallow, '
        'short-lived bias DT alternates between two neighbouring objects (a -> b -> a: the '
        'nearest well wins even if it is still a little charged); a deeper bias that is '
        'remembered longer pushes the arm on to the object it has not visited, towards the '
        'cycle a -> b -> c -> a -- at the price of a smaller P_close (the arm spends longer '
        'searching when every nearby well is flat).',
        '', 'Design notes are in docs/CHOICES.md (Experiments).'])
