"""``trap``: TP's runaway measured -- how often, how soon, and what P_close is without it.

TP's f has no bound of its own (Eq. (7)); once it falls below the scheme's stability limit
(:mod:`arm_selforg.core.stability`) the arm jitters and f keeps falling. For Euler dt = 0.01,
0.005 and RK4 dt = 0.01 we run many seeds over a long physical time and report the fraction of
runs trapped versus time, the hazard per unit time (events over the arm-time at risk, Garwood's
95 % interval), whether any run came back (the steps below the limit against the time since
entry), and P_close over the untrapped time (batches that end before the run's entry).
"""
from __future__ import annotations

import numpy as np

from ..core.config import preset
from ..stats import batch_increments, poisson_rate
from ..core import following as fl
from .. import figures as pl
from .machinery.context import run_points, setting_label
from .machinery.report import table

NAME = 'trap'
TITLE = "TP's trap: runaway fraction versus time and dt, its hazard, P_close without it"
SETTINGS = (('euler', 0.01), ('euler', 0.005), ('rk4', 0.01))
BATCHES = 30


def summarise(runs: list[dict], seconds: float, dt: float) -> dict:
    """The trap's numbers of one setting's runs (see the module docstring)."""
    entry = np.array([r['runaway_t'] if r['runaway'] else np.nan for r in runs], float)
    trapped = np.isfinite(entry)
    at_risk = float(np.where(trapped, entry, seconds).sum())
    # came back: fewer steps below the limit than steps since entry (1 % slack)
    back = [bool(r['runaway'] and r['runaway_share'] < 0.99 * (seconds - r['runaway_t']) /
                 seconds) for r in runs]
    free_close, free_steps = 0, 0
    for r, t0 in zip(runs, entry):
        inc = batch_increments(r['batch_stats'])
        ends = np.cumsum(inc[:, fl.N_STEPS]) * dt
        keep = ends <= t0 if np.isfinite(t0) else np.ones(len(ends), bool)
        free_close += int(inc[keep, fl.N_CLOSE].sum())
        free_steps += int(inc[keep, fl.N_STEPS].sum())
    clean = [r['p_close'] for r, t in zip(runs, trapped) if not t]
    return {'runs': len(runs), 'trapped': int(trapped.sum()), 'came_back': int(sum(back)),
            'entry_t': entry.tolist(), 'hazard': poisson_rate(int(trapped.sum()), at_risk),
            'p_close_untrapped_time': free_close / free_steps if free_steps else float('nan'),
            'p_close_untrapped_runs': (float(np.mean(clean)), float(np.std(clean, ddof=1)))
            if len(clean) > 1 else (float('nan'), float('nan')),
            'p_close_all': float(np.mean([r['p_close'] for r in runs]))}


def run(ctx) -> str:
    seconds = ctx.steps(3_000_000, 200_000) * 0.01
    seeds = ctx.seeds(64, 8)
    points = []
    for method, dt in SETTINGS:
        points.append((preset('TP', integrator=method, dt=dt), int(round(seconds / dt)), seeds,
                       {'batches': BATCHES}))
    runs = run_points(ctx, points, 'trap')
    out = {setting_label(m, dt): summarise(rr, seconds, dt)
           for (m, dt), rr in zip(SETTINGS, runs)}
    marks = [seconds / 30, seconds / 10, seconds / 3, seconds]
    rows = []
    fig, ax = pl.figure(1, 1, size=(7, 4))
    a = ax[0, 0]
    for k, (name, s) in enumerate(out.items()):
        entry = np.asarray(s['entry_t'], float)
        frac = [float(np.mean(np.nan_to_num(entry, nan=np.inf) <= t)) for t in marks]
        s['fraction_trapped'] = dict(zip([f'{t:g} s' for t in marks], frac))
        h = s['hazard']
        pu, pus = s['p_close_untrapped_runs']
        rows.append([name, f"{s['trapped']} of {s['runs']}",
                     ' / '.join(f'{f:.2f}' for f in frac),
                     f"{h['rate']:.2g} [{h['lo']:.2g}, {h['hi']:.2g}]", str(s['came_back']),
                     f"{s['p_close_all']:.3f}", f"{s['p_close_untrapped_time']:.3f}",
                     f'{pu:.3f} ± {pus:.3f}'])
        t = np.sort(entry[np.isfinite(entry)])
        col = (pl.BLUE, pl.RED, pl.GREEN)[k % 3]
        a.step(np.concatenate([[0], t, [seconds]]),
               np.concatenate([[0], np.arange(1, len(t) + 1), [len(t)]]) / len(entry),
               where='post', color=col, label=f'{name}: {len(t)} of {len(entry)}')
        grid = np.linspace(0, seconds, 200)
        a.plot(grid, 1 - np.exp(-h['rate'] * grid), ':', color=col, lw=1)
    a.set_xlabel('time (s)')
    a.set_ylabel('fraction of runs trapped')
    a.set_title(f'TP, {len(seeds)} seeds per scheme; dotted: 1 - exp(-hazard t)', fontsize=10)
    a.grid(alpha=0.3)
    a.legend(fontsize=8)
    pl.save(fig, ctx.path('trap.png'))
    ctx.write_json('trap.json', {'seconds': seconds, 'seeds': seeds, 'settings': out})
    return '\n'.join([
        "## TP's trap: runaway is nearly absorbing, and TP's P_close is quasi-stationary", '',
        f'{len(seeds)} seeds per scheme, {seconds:.0f} s each (TP preset, n = 3, M-PV); '
        'a run is trapped from the first step whose f is below the scheme\'s stability limit '
        'f_limit = -c s_v / (kappa_v dt) (c = 2 Euler, 2.785 RK4; `core/stability.py`). '
        'Hazard: trapped runs over the arm-seconds at risk, 95 % Garwood interval. "Came '
        'back": trapped runs with fewer steps below the limit than steps since entry. '
        'P_close "untrapped time": pooled over the batches of '
        f'{seconds / BATCHES:.0f} s that end before the run\'s entry. '
        'Files: `trap.png`, `trap.json`.', '',
        table(['scheme', 'trapped by the end', 'fraction trapped at ' +
               ' / '.join(f'{t:.0f}' for t in marks) + ' s', 'hazard (1/s) [95 %]',
               'came back', 'P_close (all runs)', 'P_close (untrapped time)',
               'P_close (untrapped runs, mean ± sd)'], rows), '',
        'Once past the limit the explicit scheme makes the arm jitter instead of rest, U stays '
        'above E_t and TP\'s f keeps falling. The trap is nearly absorbing: of '
        f'{sum(s["trapped"] for s in out.values())} trapped runs, '
        f'{sum(s["came_back"] for s in out.values())} spent some time back above the limit '
        'after their entry (the hazard counts first entries only). With a nonzero hazard and '
        'few returns the share of trapped runs grows with the run length, and so does the '
        'share of trapped time in a long run: TP\'s long-run P_close falls towards that of the '
        'trapped state, and the paper\'s 0.69 (and ours in `table`) is a quasi-stationary '
        'value, the P_close of the untrapped time. Every run of every experiment is checked: '
        'the report\'s header counts the runaway runs per experiment.'])
