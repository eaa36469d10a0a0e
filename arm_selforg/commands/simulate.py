"""``arm_selforg simulate``: headless runs of the model, printing P_close, P_new, episodes."""
from __future__ import annotations

import json
import os
import sys
import time
from ..cli import finite

HELP = 'run the model headless (no ROS) and print P_close, P_new and the episode count'

BATCHES = 20
"""Batches per run for the batch-means standard errors (arm_selforg.stats)."""


def add_arguments(p) -> None:
    p.add_argument('--config', action='append', default=[], metavar='YAML',
                   help='ROS 2 parameter file (repeatable; default: config/model.yaml and the '
                        'preset of the variant)')
    p.add_argument('--variant', help='switch to this variant (ED, TP, AT, DT or the import '
                   'path of a variant module) with its preset values')
    p.add_argument('--steps', type=int, default=1_000_000, help='steps per run (default 1e6)')
    p.add_argument('--runs', type=int, default=1, help='independent runs, seeds S, S+1, ...')
    p.add_argument('--seed', type=int, help='seed of the first run (default: the file\'s)')
    p.add_argument('--integrator', help='override the integrator (checked like the YAML: '
                   'the error names the allowed values)')
    p.add_argument('--dt', type=finite, help='override the time step (s)')
    p.add_argument('--set', action='append', default=[], metavar='NAME=VALUE',
                   help='override any parameter, e.g. --set U_m=20.0 (repeatable)')
    p.add_argument('--json', metavar='FILE', help='write the results as JSON')
    p.add_argument('--no-progress', action='store_true', help='no progress bar')


def build_params(args, extra=None):
    """The validated parameters of --config/--variant/--set and the named flags; the notes
    of the resolution go to stderr, one line each."""
    return resolve_args(args, extra).params


def resolve_args(args, extra=None):
    """:func:`build_params`'s resolution (``.params`` and the settings in ``.extra``)."""
    from ..core.config import command_line
    from ..graph.parameters import ALL_SETTINGS
    flags = {k: getattr(args, k, None) for k in ('seed', 'integrator', 'dt')}
    res = command_line(args.config, args.variant, args.set, flags,
                       extra=ALL_SETTINGS if extra is None else extra)
    for note in res.notes:
        print(f'note: {note}', file=sys.stderr)
    return res


def check_memory(runs: int, per_run: int) -> None:
    """Refuse, in one line, a run that cannot fit in this machine's memory."""
    from ..cli import UserError
    need = runs * per_run
    total = os.sysconf('SC_PAGE_SIZE') * os.sysconf('SC_PHYS_PAGES')
    if need > 0.8 * total:
        raise UserError(f'--runs {runs}: needs about {need / 2**30:.3g} GiB '
                        f'({per_run / 1024:.0f} KiB per run), this machine has '
                        f'{total / 2**30:.3g} GiB: run fewer at a time')


def plant_results(params, plist, steps, extra):
    """``simulate --set plant=mujoco``: each run on the physical arm (arm_selforg.plant), one
    after another; summaries as the engine's (no batch means: NaN)."""
    from ..graph.parameters import HEADLESS_SETTINGS
    from ..plant.loop import run_plant
    from ..plant.mujoco_arm import PlantConfig, PlantError
    from ..cli import UserError
    cfg = PlantConfig.from_settings({k: extra.get(k) if extra.get(k) is not None else s.default
                                     for k, s in HEADLESS_SETTINGS.items()})
    rows = []
    for p in plist:
        try:
            r = run_plant(p, cfg, steps)
        except PlantError as exc:
            raise UserError(str(exc)) from None
        if r['plant_failure']:
            print(f"warning: seed {p.seed}: the plant stopped after {r['steps']} steps: "
                  f"{r['plant_failure']}", file=sys.stderr)
        rows.append(r)
    wall = sum(r['wall_s'] for r in rows)
    print(f"plant mujoco: {sum(r['steps'] for r in rows) / wall:.3g} steps/s", file=sys.stderr)
    return rows, cfg, wall


def run(args) -> int:
    from ..cli import UserError, check_output
    from ..core.engine import bytes_per_arm, run_many
    if args.steps < 1:
        raise UserError(f'--steps {args.steps}: allowed 1 or more')
    if args.runs < 1:
        raise UserError(f'--runs {args.runs}: allowed 1 or more')
    if args.json:
        check_output(args.json, '--json')       # before the run, not after it
    res = resolve_args(args)
    params = res.params
    check_memory(args.runs, bytes_per_arm(params.n_targets, 0, batches=BATCHES))
    plist = [params.replace(seed=params.seed + i) for i in range(args.runs)]
    if (res.extra.get('plant') or 'kinematic') == 'mujoco':
        rows, cfg, wall = plant_results(params, plist, args.steps, res.extra)
        return report(args, params, rows, None, wall,
                      {'plant': dict(vars(cfg), kind='mujoco'),
                       'plant_failures': [r['plant_failure'] for r in rows]})
    total = args.steps * args.runs
    bar = None
    if not args.no_progress and total >= 2_000_000 and sys.stderr.isatty():
        from tqdm import tqdm
        bar = tqdm(total=total, unit='step', unit_scale=True, desc='simulate', file=sys.stderr)
    t0 = time.perf_counter()
    results = run_many(plist, args.steps, progress=bar, episode_capacity=0, batches=BATCHES)
    wall = time.perf_counter() - t0
    if bar is not None:
        bar.close()
    return report(args, params, [r.summary() for r in results],
                  [r.batch_stats for r in results], wall)


def num(v) -> str:
    """A P value as printed: 'undefined' where there is none (NaN: P_new of fewer than two
    episodes, the batch error of one batch), never 'nan'."""
    return 'undefined' if v is None or v != v else f'{v:.4f}'


def report(args, params, rows, batch_stats, wall, more=None) -> int:
    """Print the runs and their means, write --json (``batch_stats`` None: no batch means;
    ``more``: further JSON fields). Exit status 1 when a run's numbers went non-finite: its
    P_close and P_new are no results (printed as such, null in the JSON, left out of the
    means)."""
    from ..stats import batch_means, seed_spread
    bad = [r for r in rows if r.get('nonfinite')]
    for r in bad:
        r['p_close'] = r['p_new'] = float('nan')
    for r in rows:
        if r.get('nonfinite'):
            print(f"variant {r['variant']}  seed {r['seed']}  steps {r['steps']}  NON-FINITE: "
                  'the state overflowed (no P_close, P_new)')
            print(f"error: seed {r['seed']}: the numbers went non-finite (inf or NaN) during "
                  'the run: no result; the parameters lie in their ranges but this '
                  'combination overflows (docs/CHOICES.md, "Meaningful ranges")',
                  file=sys.stderr)
            continue
        print(f"variant {r['variant']}  seed {r['seed']}  steps {r['steps']}  "
              f"P_close {num(r['p_close'])}  P_new {num(r['p_new'])}  episodes "
              f"{r['episodes']}" +
              (f"  RUNAWAY from t = {r['runaway_t']:.1f} s" if r['runaway'] else ''))
        if r['runaway']:
            print(f"warning: seed {r['seed']}: runaway from t = {r['runaway_t']:.1f} s, "
                  f"{100 * r['runaway_share']:.1f} % of the steps: f fell below the stability "
                  f"limit {r['f_limit']:.4g} 1/s of {params.integrator} dt = {params.dt} s and "
                  'the arm jitters; the numbers after that are an artefact of the scheme '
                  '(docs/CHOICES.md, "Runaway")', file=sys.stderr)
    good = [i for i, r in enumerate(rows) if not r.get('nonfinite')]
    if batch_stats and len(good) < len(rows):
        batch_stats = [batch_stats[i] for i in good]
    bm = batch_means(batch_stats, params.dt) if batch_stats else \
        {'batches': 0, 'batch_s': 0.0, 'p_close': float('nan'), 'p_new': float('nan'),
         'p_close_se': float('nan'), 'p_new_se': float('nan')}
    out = {'params': params.public(), 'steps': args.steps, 'runs': args.runs,
           'wall_time_s': wall, 'runaway_runs': sum(r['runaway'] for r in rows),
           'nonfinite_runs': len(bad),
           'batches': {'count': bm['batches'], 'batch_s': bm['batch_s'],
                       'p_close': bm['p_close'], 'p_close_se': bm['p_close_se'],
                       'p_new': bm['p_new'], 'p_new_se': bm['p_new_se']}, **(more or {})}
    for key in ('runaway', 'runaway_t', 'runaway_share', 'nonfinite'):
        out[key] = [r.get(key, False) for r in rows] if args.runs > 1 else \
            rows[0].get(key, False)
    if args.runs == 1:
        out.update({k: rows[0][k] for k in ('p_close', 'p_new', 'episodes')})
        if batch_stats:
            print(f"batch means ({bm['batches']} batches of {bm['batch_s']:.0f} s): "
                  f"P_close {num(rows[0]['p_close'])} +- {num(bm['p_close_se'])}  "
                  f"P_new {num(rows[0]['p_new'])} +- {num(bm['p_new_se'])} (standard errors)")
    else:
        for key in ('p_close', 'p_new', 'episodes'):
            sp = seed_spread([rows[i][key] for i in good]) if good else \
                {'mean': float('nan'), 'sd': float('nan'), 'se': float('nan')}
            out[key] = {'mean': sp['mean'], 'std': sp['sd'], 'se_seeds': sp['se'],
                        'per_run': [r[key] for r in rows]}
        out['p_close']['se_batches'] = bm['p_close_se']
        out['p_new']['se_batches'] = bm['p_new_se']
        pc, pn = out['p_close'], out['p_new']
        left = f' ({len(bad)} non-finite runs left out)' if bad else ''
        if good:
            print(f"mean over {len(good)} runs{left}: P_close {num(pc['mean'])} +- "
                  f"{num(pc['std'])}  P_new {num(pn['mean'])} +- {num(pn['std'])} (seed sd)  "
                  f"episodes {out['episodes']['mean']:.1f}")
        if batch_stats:
            print(f"standard error of the mean: P_close {num(pc['se_seeds'])} (seeds), "
                  f"{num(pc['se_batches'])} (batch means)  P_new {num(pn['se_seeds'])} "
                  f"(seeds), {num(pn['se_batches'])} (batch means; {bm['batches']} batches of "
                  f"{bm['batch_s']:.0f} s)")
    if out['runaway_runs']:
        print(f"runaway runs: {out['runaway_runs']} of {args.runs}")
    if bad:
        print(f'non-finite runs: {len(bad)} of {args.runs} (no result; exit status 1)')
    out['seeds'] = [r['seed'] for r in rows]
    if args.json:
        try:
            with open(args.json, 'w', encoding='utf-8') as fh:
                json.dump(_null_nan(out), fh, indent=2, default=float)
        except OSError as exc:      # checked before the run; a full disk now
            print(f'arm_selforg simulate: error: --json {args.json} not written '
                  f'({exc.strerror or exc}): the results above are all that was kept',
                  file=sys.stderr)
            return 1
    return 1 if bad else 0


def _null_nan(v):
    """NaN (undefined: P_new of one episode, an error of short batches) as JSON null."""
    if isinstance(v, dict):
        return {k: _null_nan(x) for k, x in v.items()}
    if isinstance(v, list):
        return [_null_nan(x) for x in v]
    return None if isinstance(v, float) and v != v else v
