"""``arm_selforg simulate``: headless runs of the model, printing P_close, P_new, episodes."""
from __future__ import annotations

import json
import math
import os
import statistics
import sys
import time

HELP = 'run the model headless (no ROS) and print P_close, P_new and the episode count'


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
    p.add_argument('--dt', type=float, help='override the time step (s)')
    p.add_argument('--set', action='append', default=[], metavar='NAME=VALUE',
                   help='override any parameter, e.g. --set U_m=20.0 (repeatable)')
    p.add_argument('--json', metavar='FILE', help='write the results as JSON')
    p.add_argument('--no-progress', action='store_true', help='no progress bar')


def build_params(args, extra=None):
    """The validated parameters of --config/--variant/--set and the named flags; the notes
    of the resolution go to stderr, one line each."""
    from ..core.config import command_line
    from ..graph.parameters import ALL_SETTINGS
    flags = {k: getattr(args, k, None) for k in ('seed', 'integrator', 'dt')}
    res = command_line(args.config, args.variant, args.set, flags,
                       extra=ALL_SETTINGS if extra is None else extra)
    for note in res.notes:
        print(f'note: {note}', file=sys.stderr)
    return res.params


def run(args) -> int:
    from ..cli import UserError
    from ..core.engine import run_many
    if args.steps < 1:
        raise UserError(f'--steps {args.steps}: allowed 1 or more')
    if args.runs < 1:
        raise UserError(f'--runs {args.runs}: allowed 1 or more')
    if args.json and not os.path.isdir(os.path.dirname(os.path.abspath(args.json))):
        raise UserError(f'--json {args.json}: folder '
                        f'{os.path.dirname(os.path.abspath(args.json))} does not exist')
    params = build_params(args)
    plist = [params.replace(seed=params.seed + i) for i in range(args.runs)]
    total = args.steps * args.runs
    bar = None
    if not args.no_progress and total >= 2_000_000 and sys.stderr.isatty():
        from tqdm import tqdm
        bar = tqdm(total=total, unit='step', unit_scale=True, desc='simulate', file=sys.stderr)
    t0 = time.perf_counter()
    results = run_many(plist, args.steps, progress=bar, episode_capacity=0)
    wall = time.perf_counter() - t0
    if bar is not None:
        bar.close()
    rows = [r.summary() for r in results]
    for r in rows:
        print(f"variant {r['variant']}  seed {r['seed']}  steps {r['steps']}  "
              f"P_close {r['p_close']:.4f}  P_new {r['p_new']:.4f}  episodes {r['episodes']}")
    out = {'params': params.public(), 'steps': args.steps, 'runs': args.runs,
           'wall_time_s': wall}
    if args.runs == 1:
        out.update({k: rows[0][k] for k in ('p_close', 'p_new', 'episodes')})
    else:
        for key in ('p_close', 'p_new', 'episodes'):
            vals = [r[key] for r in rows if not (isinstance(r[key], float) and math.isnan(r[key]))]
            out[key] = {'mean': statistics.fmean(vals) if vals else float('nan'),
                        'std': statistics.stdev(vals) if len(vals) > 1 else 0.0,
                        'per_run': [r[key] for r in rows]}
        print(f"mean over {args.runs} runs: P_close {out['p_close']['mean']:.4f} "
              f"+- {out['p_close']['std']:.4f}  P_new {out['p_new']['mean']:.4f} "
              f"+- {out['p_new']['std']:.4f}  episodes {out['episodes']['mean']:.1f}")
    out['seeds'] = [r['seed'] for r in rows]
    if args.json:
        with open(args.json, 'w', encoding='utf-8') as fh:
            json.dump(out, fh, indent=2, default=float)
    return 0
