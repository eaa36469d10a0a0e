"""``order``: ordered and weighted task sequences through the bias of Eq. (10) (issue 10,
item 5; the paper's future work, its Conclusion: "a well-defined order or a given multi-modal
probability distribution").

The DT variant's two parameters for it (``core/variants/dt.py``, docs/CHOICES.md "DT order
and shares"): ``b_sequence: cyclic`` (only the object after the nearest one, in index order,
opens; the others close, their wells flat) and ``b_shares`` (object i charges with the time
constant n s_i tau_b_up, so its residence is proportional to s_i). Three parts:

(a) a prescribed cycle 0 -> 1 -> 2 -> 0 with moving objects: the forward fraction (visits
    followed by the next object of the cycle; 1/2 for a random choice) and the cyclic
    fraction, against b_max and tau_b_down;
(b) prescribed shares for n = 3, 4, 5 objects: the achieved shares of the time spent close to
    an object and their Kullback-Leibler divergence from the prescribed ones;
(c) resting objects in random geometries: in how many does the arm keep switching?

Every run is scored with the bias-free geometric criterion (``tasks.geometric_score``, as in
``distinguishable``): Eq. (9)'s U < E_t fails as soon as b_i grows.
"""
from __future__ import annotations

import math

import numpy as np

from ..core.config import preset
from ..stats import seed_spread, standard_error
from .. import figures as pl
from .distinguishable import cyclic_fraction, visits
from .machinery.context import run_points
from .machinery.report import table

NAME = 'order'
TITLE = 'Ordered and weighted task sequences through the bias of Eq. (10)'
CYCLE_SCAN = [(b, td) for b in (0.6, 0.8, 1.0, 1.5) for td in (5.0, 30.0)]
"""(b_max (m), tau_b_down (s)) of the cyclic runs in (a); the free run uses config/dt.yaml."""
SHARES = ([0.5, 0.3, 0.2], [0.8, 0.1, 0.1], [0.4, 0.3, 0.2, 0.1], [0.3, 0.25, 0.2, 0.15, 0.1])
GEOMETRIES = 12
MIN_SEPARATION = 0.5
"""Objects of a random geometry are at least this far apart (m), about 2 r_c: closer ones
cannot be told apart by the geometric criterion."""
RESTING = [('free', {}), ('free', {'b_max': 1.0}), ('free', {'b_max': 1.5}),
           ('free', {'b_max': 3.0}), ('cyclic', None),
           ('cyclic', {'b_max': 1.5, 'tau_b_down': 5.0}),
           ('cyclic', {'b_max': 3.0, 'tau_b_down': 5.0})]
"""(c)'s settings; None: the cyclic setting with the best forward fraction in (a)."""
OPTS = {'geometric': True, 'geo_every': 10}


def dt_params(**kw):
    return preset('DT', **kw)


def forward_fraction(targets, n: int) -> float:
    """Among changes of visit a -> b (repeats merged), the share with b = a + 1 mod n: 1 for
    the prescribed cycle, 1/(n - 1) for a random choice of the next object."""
    v = visits(targets)
    if len(v) < 2:
        return float('nan')
    return float(np.mean((v[1:] - v[:-1]) % n == 1))


def achieved_shares(run: dict) -> np.ndarray:
    """Each object's share of the time spent close to any object (geometric criterion)."""
    s = np.asarray(run['geo']['share'], float)
    return s / s.sum() if s.sum() > 0 else np.full(len(s), np.nan)


def kl(p, q) -> float:
    """Kullback-Leibler divergence D(p || q) = sum p_i ln(p_i / q_i) (nats); inf when q_i = 0
    where p_i > 0."""
    p, q = np.asarray(p, float), np.asarray(q, float)
    if np.any(~np.isfinite(q)):
        return float('nan')
    if np.any((q <= 0) & (p > 0)):
        return float('inf')
    m = p > 0
    return float(np.sum(p[m] * np.log(p[m] / q[m])))


def geometry(g: int, n: int = 3, r_area: float = 2.0) -> list[float]:
    """Resting objects of geometry g: uniform in the disc (seeded by g), redrawn until every
    pair is MIN_SEPARATION apart; x1, y1, x2, y2, ..."""
    rng = np.random.default_rng([2026, g])
    while True:
        r, phi = r_area * np.sqrt(rng.random(n)), 2 * math.pi * rng.random(n)
        xy = np.stack([r * np.cos(phi), r * np.sin(phi)], axis=1)
        d = np.hypot(*(xy[:, None, :] - xy[None, :, :]).transpose(2, 0, 1))
        if np.all(d[np.triu_indices(n, 1)] >= MIN_SEPARATION):
            return [float(v) for v in xy.ravel()]


def resting_outcome(run: dict, n: int, steps: int, dt: float) -> dict:
    """One resting geometry: visits overall and in the second half, objects seen there."""
    t = np.asarray(run['geo']['targets'], int)
    v = visits(t)
    late = visits(t[np.asarray(run['geo']['starts_s']) >= 0.5 * steps * dt])
    return {'visits': int(len(v)), 'late_visits': int(len(late)),
            'late_objects': int(len(set(late.tolist()))), 'stuck_first': bool(len(v) <= 1),
            'forward': forward_fraction(t, n), 'p_close': run['geo']['p_close']}


def compute(ctx) -> dict:
    """The runs of (a), (b) and (c) (``runs``: ('a', 'free') or ('a', b_max, tau_b_down),
    ('b', order, shares), ('c', setting, geometry) -> the per-seed runs), the step counts and
    the cyclic setting with the best forward fraction in (a) (``working``)."""
    steps = ctx.steps(500_000, 100_000)
    seeds = ctx.seeds(8, 2)
    points, keys = [], []
    base = dt_params()
    points.append((base, steps, seeds, OPTS))
    keys.append(('a', 'free'))
    for b, td in CYCLE_SCAN:
        points.append((dt_params(b_sequence='cyclic', b_max=b, tau_b_down=td), steps, seeds,
                       OPTS))
        keys.append(('a', b, td))
    runs = dict(zip(keys, run_points(ctx, points, NAME)))
    seconds = steps * base.dt

    def forward_mean(key):
        return np.nanmean([forward_fraction(r['geo']['targets'], 3) for r in runs[key]])
    best = max(CYCLE_SCAN, key=lambda k: forward_mean(('a',) + k))
    working = {'b_max': best[0], 'tau_b_down': best[1]}
    resting = [(m, working if e is None else e) for m, e in RESTING]
    points, keys = [], []
    for s in SHARES:
        for mode, extra in (('free', {}), ('cyclic', working)):
            points.append((dt_params(n_targets=len(s), b_shares=list(s), b_sequence=mode,
                                     **extra), steps, seeds, OPTS))
            keys.append(('b', mode, tuple(s)))
    steps_rest = ctx.steps(200_000, 60_000)
    n_geo = GEOMETRIES if not ctx.quick else 4
    for j, (mode, extra) in enumerate(resting):
        for g in range(n_geo):
            prm = dt_params(target_motion='fixed', target_positions=geometry(g),
                            v_tar_max=0.1, b_sequence=mode, **extra)
            points.append((prm, steps_rest, [0], OPTS))
            keys.append(('c', j, g))
    runs.update(zip(keys, run_points(ctx, points, NAME)))
    return {'steps': steps, 'seeds': seeds, 'seconds': seconds, 'steps_rest': steps_rest,
            'n_geo': n_geo, 'base': base, 'best': best, 'working': working,
            'resting': resting, 'runs': runs}


def order_stats(rr, n=3):
    """Forward and cyclic fraction, geometric P_close (seed spreads), visits per run."""
    fw = seed_spread([forward_fraction(r['geo']['targets'], n) for r in rr])
    cy = seed_spread([cyclic_fraction(r['geo']['targets']) for r in rr])
    pc = seed_spread([r['geo']['p_close'] for r in rr])
    nv = np.mean([len(visits(r['geo']['targets'])) for r in rr])
    return fw, cy, pc, nv


def pm(s, d=2):
    """'mean ± se' of a seed spread (or 'n/a')."""
    return 'n/a' if not np.isfinite(s['mean']) else f"{s['mean']:.{d}f} ± {s['se']:.{d}f}"


def tables(result: dict) -> dict:
    """The rows and JSON of (a), (b), (c): ``a_rows``, ``a_json``, ``b_rows``, ... ."""
    runs, base, seconds = result['runs'], result['base'], result['seconds']
    steps_rest, n_geo, resting = result['steps_rest'], result['n_geo'], result['resting']
    # --- (a) -----------------------------------------------------------------------------------
    a_rows, a_json = [], {}
    for key in [('a', 'free')] + [('a', b, td) for b, td in CYCLE_SCAN]:
        fw, cy, pc, nv = order_stats(runs[key])
        label = ('free (config/dt.yaml)', f'{base.b_max:g}', f'{base.tau_b_down:g}') \
            if key[1] == 'free' else ('cyclic', f'{key[1]:g}', f'{key[2]:g}')
        a_rows.append(list(label) + [pm(fw), pm(cy), pm(pc), f'{nv * 3600 / seconds:.0f}'])
        a_json[' '.join(str(k) for k in key[1:])] = {
            'forward': fw, 'cyclic': cy, 'p_close': pc, 'visits_per_run': nv}
    # --- (b) -----------------------------------------------------------------------------------
    b_rows, b_json = [], {}
    for s in SHARES:
        for mode in ('free', 'cyclic'):
            rr = runs[('b', mode, tuple(s))]
            sh = np.array([achieved_shares(r) for r in rr])
            m = np.nanmean(sh, axis=0)
            se = standard_error(sh, axis=0) if len(sh) > 1 else 0 * m
            kls = seed_spread([kl(s, x) for x in sh])
            pc = seed_spread([r['geo']['p_close'] for r in rr])
            b_rows.append([', '.join(f'{x:g}' for x in s), mode,
                           ', '.join(f'{a:.3f} ± {e:.3f}' for a, e in zip(m, se)),
                           f'{kl(s, m):.4f}', pm(kls, 4), pm(pc)])
            b_json[f'{mode} {s}'] = {'prescribed': s, 'achieved_mean': m, 'achieved_se': se,
                                     'kl_of_mean': kl(s, m), 'kl_per_seed': kls,
                                     'per_seed': sh, 'p_close': pc}
    # --- (c) -----------------------------------------------------------------------------------
    c_rows, c_json = [], {}
    for j, (mode, extra) in enumerate(resting):
        outs = [resting_outcome(runs[('c', j, g)][0], 3, steps_rest, base.dt)
                for g in range(n_geo)]
        prm = dt_params(b_sequence=mode, **extra)
        keep = sum(1 for o in outs if o['late_visits'] >= 2)
        every = sum(1 for o in outs if o['late_objects'] == 3)
        stuck = sum(1 for o in outs if o['stuck_first'])
        fw = [o['forward'] for o in outs if o['late_objects'] == 3]
        c_rows.append([mode, f'{prm.b_max:g}', f'{prm.tau_b_down:g}', f'{stuck} of {n_geo}',
                       f'{keep} of {n_geo}', f'{every} of {n_geo}',
                       f'{np.mean(fw):.2f}' if fw else 'n/a'])
        c_json[f'{j}: {mode} {extra}'] = outs
    return {'a_rows': a_rows, 'a_json': a_json, 'b_rows': b_rows, 'b_json': b_json,
            'c_rows': c_rows, 'c_json': c_json}


def figure(result: dict, t: dict, path: str) -> str:
    """order.png: (a) forward fraction against b_max, (b) shares, (c) resting geometries."""
    a_json, b_json, c_rows = t['a_json'], t['b_json'], t['c_rows']
    seeds, seconds, base = result['seeds'], result['seconds'], result['base']
    resting, n_geo, steps_rest = result['resting'], result['n_geo'], result['steps_rest']
    fig, axes = pl.figure(1, 3, size=(16, 4.8))
    ax = axes[0, 0]
    tds = sorted({td for _, td in CYCLE_SCAN})
    for k, td in enumerate(tds):
        bs = [b for b, t in CYCLE_SCAN if t == td]
        f = [a_json[f'{b} {td}']['forward'] for b in bs]
        ax.errorbar(bs, [x['mean'] for x in f], yerr=[2 * x['se'] for x in f], fmt='s-',
                    color=pl.target_colour(k), capsize=3,
                    label=rf'cyclic, $\tau_{{b,down}}$ = {td:g} s')
        pcs = [a_json[f'{b} {td}']['p_close']['mean'] for b in bs]
        ax.plot(bs, pcs, 'o:', color=pl.target_colour(k), mfc='none', ms=5,
                label=f'geometric P_close, {td:g} s')
    free = a_json['free']['forward']
    ax.axhline(free['mean'], color='k', ls='--', lw=1, label=f"free: {free['mean']:.2f}")
    ax.axhline(0.5, color=pl.GREY, ls=':', lw=1, label='random next object')
    ax.set_ylim(0, 1.05)
    ax.set_xlabel('$b_{max}$ (m)')
    ax.set_ylabel('forward fraction of visits (0 -> 1 -> 2 -> 0)')
    ax.legend(fontsize=7)
    ax.set_title(f'(a) prescribed cycle, moving objects; bars: 2 s.e., {len(seeds)} seeds',
                 fontsize=9)
    ax = axes[0, 1]
    xs = 0
    ticks = []
    for s in SHARES:
        for k, mode in enumerate(('free', 'cyclic')):
            d = b_json[f'{mode} {s}']
            x = xs + np.arange(len(s))
            ax.bar(x + 0.35 * k, d['achieved_mean'], 0.35, yerr=d['achieved_se'], capsize=2,
                   color=pl.BLUE if mode == 'free' else pl.GREEN,
                   label=mode if s is SHARES[0] else None)
        ax.plot(xs + np.arange(len(s)) + 0.175, s, 'k_', ms=14, mew=2,
                label='prescribed' if s is SHARES[0] else None)
        ticks.append(xs + (len(s) - 1) / 2)
        xs += len(s) + 1
    ax.set_xticks(ticks, [f'n = {len(s)}' for s in SHARES])
    ax.set_ylabel('share of the time close to an object')
    ax.legend(fontsize=7)
    ax.set_title('(b) prescribed shares (black) and achieved ones', fontsize=9)
    ax = axes[0, 2]
    labels = [f"{m} {dt_params(b_sequence=m, **e).b_max:g}" for m, e in resting]
    for k, key in enumerate(('stuck', 'keep', 'every')):
        vals = [int(r[3 + k].split(' of ')[0]) for r in c_rows]
        ax.bar(np.arange(len(resting)) + 0.27 * (k - 1), vals, 0.27,
               color=(pl.RED, pl.BLUE, pl.GREEN)[k],
               label=('stays on its first object', 'still switching (2nd half)',
                      'all 3 objects in the 2nd half')[k])
    ax.set_xticks(range(len(resting)), labels, rotation=30, fontsize=7)
    ax.set_ylabel(f'geometries (of {n_geo})')
    ax.legend(fontsize=7)
    ax.set_title('(c) resting objects, random geometries (b_max in m)', fontsize=9)
    fig.suptitle(f'Ordered and weighted sequences (DT, f_0 = {base.f_0:g} 1/s); '
                 f'{seconds:g} s per moving run, {steps_rest * base.dt:g} s per geometry',
                 fontsize=10)
    return pl.save(fig, path)


def run(ctx) -> str:
    result = compute(ctx)
    t = tables(result)
    a_rows, b_rows, c_rows = t['a_rows'], t['b_rows'], t['c_rows']
    figure(result, t, ctx.path('order.png'))
    ctx.write_json('order.json', {'steps': result['steps'], 'seeds': result['seeds'],
                                  'steps_resting': result['steps_rest'],
                                  'geometries': [geometry(g) for g in range(result['n_geo'])],
                                  'cycle': t['a_json'], 'shares': t['b_json'],
                                  'resting': t['c_json']})
    ctx.write_csv('order.csv', ['part', 'setting', 'b_max', 'tau_b_down', 'value_1',
                                'value_2', 'value_3', 'value_4'],
                  [['a'] + r[:3] + r[3:7] for r in a_rows] +
                  [['b', r[0], r[1], '', r[2], r[3], r[4], r[5]] for r in b_rows] +
                  [['c', r[0], r[1], r[2], r[3], r[4], r[5], r[6]] for r in c_rows])
    return report(result, t)


def report(result: dict, t: dict) -> str:
    """The section of REPORT.md, its sentences computed from the tables."""
    seeds, seconds, base = result['seeds'], result['seconds'], result['base']
    steps_rest, n_geo = result['steps_rest'], result['n_geo']
    best, working = result['best'], result['working']
    a_rows, a_json, b_rows, b_json = t['a_rows'], t['a_json'], t['b_rows'], t['b_json']
    c_rows, c_json = t['c_rows'], t['c_json']
    free = a_json['free']['forward']
    bf = a_json[f'{best[0]} {best[1]}']
    tds = sorted({td for _, td in CYCLE_SCAN})
    short_wins = all(a_json[f'{b} {tds[0]}']['forward']['mean'] >=
                     a_json[f'{b} {tds[-1]}']['forward']['mean']
                     for b in sorted({b for b, _ in CYCLE_SCAN}))
    pcs = [a_json[f'{b} {tds[0]}']['p_close']['mean'] for b in sorted({b for b, _ in CYCLE_SCAN})]
    pc_falls = all(x > y for x, y in zip(pcs, pcs[1:]))
    kl_free = [b_json[f'free {s}']['kl_of_mean'] for s in SHARES]
    kl_cyc = [b_json[f'cyclic {s}']['kl_of_mean'] for s in SHARES]
    kl_seed_free = [b_json[f'free {s}']['kl_per_seed']['mean'] for s in SHARES]

    def entropy(p):
        p = np.asarray(p, float)
        return float(-np.sum(p[p > 0] * np.log(p[p > 0])))
    flatter = all(entropy(b_json[f'cyclic {s}']['achieved_mean']) > entropy(s)
                  for s in SHARES)
    hopeless = sum(1 for g in range(n_geo)
                   if not any(o[g]['late_objects'] == 3 for o in c_json.values()))
    best_c = max(range(len(c_rows)), key=lambda j: int(c_rows[j][5].split(' of ')[0]))
    free_rest = c_rows[0]
    return '\n'.join([
        '## Ordered and weighted sequences: the bias of Eq. (10) prescribed', '',
        'The paper leaves "series of activities with a well-defined order or a given '
        'multi-modal probability distribution" to future work. Two DT parameters do it '
        '(`core/variants/dt.py`, docs/CHOICES.md "DT order and shares"): `b_sequence: cyclic` -- '
        'an object that is not charging opens (tau_b_down db_i/dt = -b_i) only while the object '
        'before it in the cycle 0 -> 1 -> ... -> n-1 -> 0 is the one nearest to the hand, and '
        'otherwise closes (tau_b_down db_i/dt = b_max - b_i); `b_shares` s_i -- object i charges '
        'with n s_i tau_b_up, so its residence is proportional to s_i. Scored with the '
        'geometric criterion (as `distinguishable`). Moving objects: '
        f'{len(seeds)} seeds x {seconds:g} s per setting, mean ± standard error over the seeds. '
        'Files: `order.png`, `order.json`, `order.csv`.', '',
        '**(a) A prescribed cycle.** *Forward fraction*: among changes of the visited object '
        '(visits: consecutive episodes on one object merged), the share that go to the next '
        'object of the cycle (1/2 for a random pick of one of the other two); *cyclic '
        'fraction* as in `distinguishable` (1 for any strict cycle).', '',
        table(['order', 'b_max (m)', 'tau_b_down (s)', 'forward fraction', 'cyclic fraction',
               'geometric P_close', 'visits per hour'], a_rows), '',
        f'Best: b_max = {best[0]:g} m, tau_b_down = {best[1]:g} s, forward fraction '
        f"{bf['forward']['mean']:.2f} ± {bf['forward']['se']:.2f} (free: "
        f"{free['mean']:.2f} ± {free['se']:.2f}); {'a short' if short_wins else 'no single'} "
        'tau_b_down gives the larger forward fraction at every b_max' +
        (' (the next object must open within the residence on the current one)'
         if short_wins else '') + ', and geometric P_close ' +
        ('falls as b_max grows (flatter charged wells let the arm go sooner)' if pc_falls
         else 'does not fall steadily with b_max') + '. The cycle is not strict: the remaining '
        'backward steps were not analysed one by one; candidates are the hand slowing near a '
        'closed object it passes (a visit for the geometric criterion) and moving objects '
        'drifting past it.', '',
        '**(b) Prescribed shares** (achieved: each object\'s share of the time spent close to '
        'any object; KL = D(prescribed || achieved) in nats, of the seed-mean shares and per '
        f"seed; cyclic runs with b_max = {working['b_max']:g} m, tau_b_down = "
        f"{working['tau_b_down']:g} s):", '',
        table(['prescribed s_i', 'order', 'achieved shares', 'KL of the mean', 'KL per seed',
               'geometric P_close'], b_rows), '',
        f'In free order the achieved shares follow the prescribed ones: KL of the seed-mean '
        f'shares {min(kl_free):.4f} to {max(kl_free):.4f} nats over these {len(SHARES)} '
        f'prescriptions (largest: {SHARES[int(np.argmax(kl_free))]}; per seed up to '
        f'{max(kl_seed_free):.3f}). In the cyclic order they are further off (KL '
        f'{min(kl_cyc):.3f} to {max(kl_cyc):.3f})' +
        (', pulled towards 1/n (higher entropy than the prescribed ones in every case)'
         if flatter else '') + ': there the next object is open while the current one '
        'charges, so the arm can leave before its charging time is used (our reading; not '
        'isolated by a separate run). With moving objects, shares and the prescribed cycle '
        'together therefore do not work in this form; shares alone do (on three resting '
        'objects on a triangle the two together do: `test/test_order.py`).', '',
        '**(c) Resting objects** (`target_motion: fixed`, v_tar_max = 0.1 m/s, n = 3, '
        f'{n_geo} random geometries with objects at least {MIN_SEPARATION:g} m apart, one run '
        f'of {steps_rest * base.dt:g} s each, deterministic):', '',
        table(['order', 'b_max (m)', 'tau_b_down (s)', 'stays on its first object',
               'still switching in the 2nd half', 'all 3 objects in the 2nd half',
               'forward fraction (those)'], c_rows), '',
        f'At the default b_max = {base.b_max:g} m (free order) the arm stays on its first '
        f'object in {free_rest[3]} geometries. Most geometries with all three objects still '
        f'visited in the second half: {c_rows[best_c][0]} order, b_max = {c_rows[best_c][1]} '
        f'm ({c_rows[best_c][5]}; forward fraction there {c_rows[best_c][6]}). Where it '
        'fails: with a constant f_0 < 0 the arm loses its energy and comes to rest wherever '
        'the gradient of U in the joint angles vanishes; the bias flattens a well (R_i -> '
        'sqrt(R_i^2 + b_i^2) >= R_i) but never makes it repelling, so the arm leaves a charged '
        'object only where another well pulls harder than the flattened one holds, and '
        f'resting objects never come closer to help. In {hopeless} of the {n_geo} '
        'geometries no setting of the table has all three objects visited in the second '
        'half.'])
