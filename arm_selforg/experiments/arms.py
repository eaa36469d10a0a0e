"""``arms``: does self-organized switching survive 5-7 joints in 3D and redundancy?

ED, TP and AT on the paper's planar arm, on the same arm read from ``urdf/arm.urdf`` through
the chain path (issue 21 item 8: the two must agree within their error bars), and on the robot
presets ``config/{so101,ur5,panda,xarm7}.yaml`` (core/arms/chain.py; the workspace and scales
per robot: docs/CHOICES.md, "Workspace"). Per arm and variant: P_close, P_new and episodes per
1000 s with batch-means and seed standard errors (:mod:`arm_selforg.stats`), the share of steps
spent in a joint limit's or the floor's zone, and the same at dt / 2 over the same physical
time (Euler, convergence in dt). One traced run per arm draws the hand's path in 3D, seen from
above and from the side.
"""
from __future__ import annotations

import math
import os

import numpy as np

from ..core import config
from ..core.arms.chain import ROBOTS, chain_of
from ..core.arms.planar import arm_points
from ..core.chain_kinematics import fk_jacobian
from ..core.paths import robot_preset, urdf_file
from ..stats import batch_means, seed_spread
from .. import figures as pl
from .machinery.context import pm, run_points
from .machinery.report import table
from .machinery.tasks import columns
from .paper import PAPER_RESULTS

NAME = 'arms'
TITLE = 'Any serial arm: ED, TP, AT on the planar arm, SO-101, UR5, Panda, xArm7'
VARIANTS = ('ED', 'TP', 'AT')
PLANAR, PLANAR_URDF = 'planar', 'planar-urdf'
ARMS = (PLANAR, PLANAR_URDF) + tuple(r for r in ('so101', 'ur5', 'panda', 'xarm7')
                                     if r in ROBOTS)
"""The arms, in table order: the paper's, the paper's through the chain path, the robots."""
LABELS = {PLANAR: "planar (paper's)", PLANAR_URDF: 'planar, urdf/arm.urdf', 'so101': 'SO-101',
          'ur5': 'UR5', 'panda': 'Panda', 'xarm7': 'xArm7'}
RUN_S = (2000.0, 200.0)
"""Physical time (s) of a run: full, --quick."""
BATCH_S = 200.0
"""Batch length (s) of the batch means (stats.MIN_BATCH_S: the shortest accepted)."""
TRACE_S, TRACE_EVERY = 200.0, 10
"""The traced run of each arm for the figure: its length (s), a row every this many steps."""
Z = 2.0
"""A gap counts beyond this many standard errors."""


def papers_arm_as_chain(variant: str = 'ED', **changes):
    """The paper's arm as a URDF chain (urdf/arm.urdf: shoulder_joint = alpha, elbow_joint =
    pi - beta), with the planar preset's values: the same disc around the base in the plane
    z = 0, the same scales, no floor in reach."""
    base = config.preset(variant, **changes)
    values = {'variant': variant, 'arm': 'chain', 'robot_description': urdf_file(),
              'base_link': '', 'tip_link': '', 'tool_offset': [], 'joint_limits': '',
              'q0': [base.alpha0, math.pi - base.beta0], 'joint_margin': 0.05,
              'floor_z': -10.0, 'floor_margin': 0.1, 'disc_x': 0.0, 'disc_y': 0.0,
              'disc_z': 0.0, 'r_area': base.r_area, 's_R': base.s_R, **changes}
    return config.resolve([config.Layer('planar as chain', values)]).params


def arm_params(arm: str, variant: str, **changes):
    """The parameters of ``variant`` on ``arm``: one of :data:`ARMS`, or the path of a
    parameter file (``experiments --config``)."""
    if arm == PLANAR:
        return config.preset(variant, **changes)
    if arm == PLANAR_URDF:
        return papers_arm_as_chain(variant, **changes)
    path = arm if arm.endswith(('.yaml', '.yml')) else robot_preset(arm)
    prm = config.command_line([path], variant=variant).params
    return prm.replace(**changes) if changes else prm


def arm_list(ctx) -> tuple:
    """The arms of this run: :data:`ARMS`, then the files of ``experiments --config``."""
    return tuple(ARMS) + tuple(ctx.configs)


def label(arm: str) -> str:
    """An arm's name in the table and the figure."""
    return LABELS.get(arm) or os.path.basename(arm)


def points(ctx) -> tuple[list, list]:
    """(params, steps, seeds, options) of every arm, variant and dt, and their labels."""
    seconds = RUN_S[1] if ctx.quick else RUN_S[0]
    seeds = ctx.seeds(16, 2)
    pts, where = [], []
    for arm in arm_list(ctx):
        for v in VARIANTS:
            base = arm_params(arm, v)
            for dt in (base.dt, base.dt / 2):
                steps = ctx.steps(int(round(seconds / dt)), int(round(seconds / dt)))
                batches = max(1, int(steps * dt // BATCH_S))
                pts.append((arm_params(arm, v, dt=dt), steps, seeds, {'batches': batches}))
                where.append((arm, v, dt))
    return pts, where


def summary(rr: list[dict], params, steps: int) -> dict:
    """P_close, P_new (mean over seeds, standard error: the larger of the seeds' and the batch
    means'), episodes per 1000 s, the limit share, runaway runs."""
    out = {}
    bm = batch_means([r['batch_stats'] for r in rr], params.dt)
    for key in ('p_close', 'p_new'):
        vals = [r[key] for r in rr if np.isfinite(r[key])]
        sp = seed_spread(vals)
        se = [s for s in (sp['se'], bm[f'{key}_se']) if np.isfinite(s)]
        out[key] = (float(np.mean(vals)) if vals else math.nan, max(se) if se else math.nan)
    per = [1000.0 * r['episodes'] / (steps * params.dt) for r in rr]
    out['episodes'] = (float(np.mean(per)), seed_spread(per)['se'])
    out['limit'] = (float(np.mean([r['limit_share'] for r in rr])),
                    seed_spread([r['limit_share'] for r in rr])['se'])
    out['runaway'] = sum(1 for r in rr if r['runaway'])
    out['seeds'] = len(rr)
    return out


def gap(a: tuple, b: tuple) -> float:
    """|a - b| in combined standard errors (a, b: mean, s.e.); inf when an error is 0."""
    s = math.hypot(a[1], b[1])
    return abs(a[0] - b[0]) / s if s > 0 else (0.0 if a[0] == b[0] else math.inf)


def hand_path(params, trace: np.ndarray, col: dict) -> np.ndarray:
    """The hand (rows, 3) in the base frame (m) along a trace."""
    if params.arm == 'planar':
        _, _, hx, hy = arm_points(trace[:, col['alpha']], trace[:, col['beta']], params.l1,
                                  params.l2)
        return np.column_stack([hx, hy, np.zeros_like(hx)])
    chain = chain_of(params)
    hand, _ = fk_jacobian(chain, trace[:, [col[c] for c in chain.names]])
    return hand


def object_paths(trace: np.ndarray, col: dict, n: int) -> list[np.ndarray]:
    """Each object's path (rows, 3) in the base frame (m): z = 0 where the trace has none."""
    out = []
    for i in range(n):
        z = trace[:, col[f'z_{i}']] if f'z_{i}' in col else np.zeros(len(trace))
        out.append(np.column_stack([trace[:, col[f'x_{i}']], trace[:, col[f'y_{i}']], z]))
    return out


def draw(arms_shown, traced, path: str) -> str:
    """Two views of each arm's traced run: from above (x, y) and from the side (x, z); the
    hand's path, dark where Eq. (9) holds, and the objects' paths."""
    fig, ax = pl.figure(2, len(arms_shown), size=(3.2 * len(arms_shown), 6.4))
    for k, arm in enumerate(arms_shown):
        hand, objs, follow, label = traced[arm]
        for row, (a, b, name) in enumerate(((0, 1, 'y'), (0, 2, 'z'))):
            axis = ax[row, k]
            for i, o in enumerate(objs):
                axis.plot(o[:, a], o[:, b], '-', color=pl.target_colour(i), lw=0.6, alpha=0.5)
            axis.plot(hand[:, a], hand[:, b], '-', color=pl.BLUE, lw=0.4, alpha=0.5)
            axis.plot(hand[follow, a], hand[follow, b], '.', color='k', ms=1.2)
            axis.plot([0], [0], 's', color='k', ms=5)
            axis.set_aspect('equal', adjustable='datalim')
            axis.set_xlabel('x (m)')
            axis.set_ylabel(f'{name} (m)')
            axis.grid(alpha=0.3)
            if row == 0:
                axis.set_title(label, fontsize=10)
    fig.suptitle(f'The hand (blue; black: Eq. (9) holds) and the objects, ED, seed 0, '
                 f'{TRACE_S:g} s; top: from above, bottom: from the side (base at the square)')
    pl.save(fig, path)
    return path


def run(ctx) -> str:
    pts, where = points(ctx)
    runs = run_points(ctx, pts, 'arms')
    by = {w: (pt, rr) for w, pt, rr in zip(where, pts, runs)}
    shown = [a for a in arm_list(ctx) if a != PLANAR_URDF]
    traces = [(arm_params(a, 'ED'), int(round(TRACE_S / arm_params(a, 'ED').dt)), [0],
               {'trace_every': TRACE_EVERY}) for a in shown]
    traced_runs = run_points(ctx, traces, 'arms trace')
    traced = {}
    for a, (prm, *_), rr in zip(shown, traces, traced_runs):
        r = rr[0]
        col = columns(r)
        tr = r['trace']
        traced[a] = (hand_path(prm, tr, col), object_paths(tr, col, prm.n_targets),
                     tr[:, col['following']] > 0.5, label(a))
    draw(list(traced), traced, ctx.path('arms.png'))

    csv, stats = [], {}
    for arm in arm_list(ctx):
        for v in VARIANTS:
            dt = arm_params(arm, v).dt
            (prm, steps, _, _), rr = by[(arm, v, dt)]
            (_, steps2, _, _), rr2 = by[(arm, v, dt / 2)]
            s, s2 = summary(rr, prm, steps), summary(rr2, prm.replace(dt=dt / 2), steps2)
            s['joints'] = chain_of(prm).n if prm.arm == 'chain' else 2
            stats[(arm, v)] = (s, s2)
            for d, r_list, n_steps in ((dt, rr, steps), (dt / 2, rr2, steps2)):
                for r in r_list:
                    csv.append([arm, v, d, r['seed'], n_steps, r['p_close'], r['p_new'],
                                r['episodes'], r['limit_share'], r['runaway']])
    ctx.write_csv('arms.csv', ['arm', 'variant', 'dt', 'seed', 'steps', 'p_close', 'p_new',
                               'episodes', 'limit_share', 'runaway'], csv)
    ctx.write_json('arms.json', {f'{a}/{v}': {'dt': s, 'dt/2': s2}
                                 for (a, v), (s, s2) in stats.items()})
    return '\n'.join(report(stats, pts[0][2], ctx.quick))


def report(stats: dict, seeds, quick: bool) -> list[str]:
    """The section: the table, then the claims computed from it."""
    seconds = RUN_S[1] if quick else RUN_S[0]
    claims = []
    robots = [a for a in dict.fromkeys(a for a, _ in stats) if a not in (PLANAR, PLANAR_URDF)]
    for arm in robots:
        switching = [v for v in VARIANTS
                     if stats[(arm, v)][0]['p_new'][0] > Z * stats[(arm, v)][0]['p_new'][1]
                     and stats[(arm, v)][0]['p_close'][0] > Z * stats[(arm, v)][0]['p_close'][1]]
        claims.append(f"{label(arm)}: follows and switches (P_close and P_new both more than "
                      f"{Z:g} standard errors above 0) under {', '.join(switching) or 'none'}"
                      f" (of {', '.join(VARIANTS)}); limit zones "
                      + ', '.join(f"{v} {100 * stats[(arm, v)][0]['limit'][0]:.1f} %"
                                  for v in VARIANTS) + ' of the steps.')
    runaway = [f"{label(a)} {v} {s['runaway']} of {s['seeds']}"
               for (a, v), (s, _) in stats.items() if s['runaway']]
    same = []
    for v in VARIANTS:
        a, b = stats[(PLANAR, v)][0], stats[(PLANAR_URDF, v)][0]
        g = max(gap(a['p_close'], b['p_close']), gap(a['p_new'], b['p_new']))
        paper = PAPER_RESULTS[v]
        same.append(f"{v}: planar P_close {pm(*a['p_close'])}, through urdf/arm.urdf "
                    f"{pm(*b['p_close'])}; P_new {pm(*a['p_new'])} and {pm(*b['p_new'])} "
                    f"({g:.1f} combined standard errors apart at most; paper "
                    f"{paper['p_close']:.2f} / {paper['p_new']:.2f})")
    moved = [f"{label(a)} {v}" for (a, v), (s, s2) in stats.items()
             if max(gap(s['p_close'], s2['p_close']), gap(s['p_new'], s2['p_new'])) > Z]
    md = ['## Any serial arm: the planar arm, SO-101, UR5, Panda, xArm7', '',
          f'{len(seeds)} seeds per arm and variant, {seconds:g} s each (explicit Euler at the '
          'preset\'s dt, and at dt / 2 over the same time), n = 3, M-PV in each arm\'s '
          'disc (docs/CHOICES.md, "Workspace"). Mean ± standard error of the mean: the larger '
          f'of the seeds\' (sd / sqrt(seeds)) and the batch means\' ({BATCH_S:g} s batches, '
          '`stats.py`; none in --quick, whose runs are one batch long). Episodes per 1000 s '
          'with the seeds\' error; "limits" is the share of steps that start with a joint '
          'within 2 joint_margin of a limit or the hand within floor_margin of the table '
          '(core/arms/chain.py). "dt/2 gap": the larger of the P_close and P_new distances '
          'between dt and dt / 2, in combined standard errors. Files: `arms.png` (the hand in '
          '3D, two views), `arms.csv` (every run), `arms.json`.', '',
          table(['arm', 'variant', 'joints', 'P_close', 'P_new', 'episodes / 1000 s',
                 'limits (%)', 'P_close dt/2', 'P_new dt/2', 'dt/2 gap', 'runaway'],
                stats_rows(stats)), '',
          '**Claims (computed from the table):**', '',
          *[f'- {c}' for c in claims],
          '- The paper\'s arm through the chain path against the planar path: ' +
          '; '.join(same) + '.',
          f'- P_close or P_new moves by more than {Z:g} standard errors from dt to dt / 2 in: '
          + (', '.join(moved) if moved else 'none') + '.',
          '- Runaway runs at the preset\'s dt (f below the scheme\'s stability limit at some '
          'step, `core/stability.py`; their numbers after it are the integrator\'s, not the '
          'model\'s): ' + ('; '.join(runaway) if runaway else 'none') + '.']
    if quick:
        md += ['', '*--quick: two seeds of 200 s; the claims above are about these runs only.*']
    return md


def stats_rows(stats: dict) -> list[list[str]]:
    """The table's rows, one per arm and variant."""
    rows = []
    for (arm, v), (s, s2) in stats.items():
        rows.append([label(arm), v, str(s['joints']), pm(*s['p_close']), pm(*s['p_new']),
                     pm(*s['episodes'], digits=1), f"{100 * s['limit'][0]:.1f}",
                     pm(*s2['p_close']), pm(*s2['p_new']),
                     f"{max(gap(s['p_close'], s2['p_close']), gap(s['p_new'], s2['p_new'])):.1f}",
                     str(s['runaway'])])
    return rows
