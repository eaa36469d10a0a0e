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
    p.add_argument('--config', help='ROS 2 parameter YAML (default: the preset of --variant)')
    p.add_argument('--variant', choices=['ED', 'TP', 'AT', 'DT'],
                   help='switch to this variant with its Table 1 row')
    p.add_argument('--steps', type=int, default=1_000_000, help='steps per run (default 1e6)')
    p.add_argument('--runs', type=int, default=1, help='independent runs, seeds S, S+1, ...')
    p.add_argument('--seed', type=int, help='seed of the first run (default: the file\'s)')
    p.add_argument('--integrator', choices=['euler', 'rk4'], help='override the integrator')
    p.add_argument('--dt', type=float, help='override the time step (s)')
    p.add_argument('--set', action='append', default=[], metavar='NAME=VALUE',
                   help='override any parameter, e.g. --set U_m=20.0 (repeatable)')
    p.add_argument('--json', metavar='FILE', help='write the results as JSON')
    p.add_argument('--no-progress', action='store_true', help='no progress bar')


def parse_assignments(items: list[str]) -> dict:
    """``['U_m=20', 'variant=TP']`` -> {'U_m': 20.0, 'variant': 'TP'} (YAML scalars)."""
    from ..cli import UserError
    from ..core.params import load_yaml
    out = {}
    for item in items:
        name, sep, value = item.partition('=')
        if not sep or not name:
            raise UserError(f'--set {item!r}: expected NAME=VALUE')
        out[name.strip()] = load_yaml(value)
    return out


def build_params(args):
    """The validated parameter set from --config/--variant and the overrides."""
    from ..core.params import load_params, make_params
    from ..core.presets import preset_path, with_variant
    if args.config:
        params = load_params(args.config)
        if args.variant and args.variant != params.variant:
            params = with_variant(params, args.variant)
    else:
        # every variant has its preset file; DT's (config/dt.yaml) carries its f_0 < 0
        params = load_params(preset_path(args.variant or 'ED'))
    changes = parse_assignments(args.set)
    for name in ('seed', 'integrator', 'dt'):
        if getattr(args, name) is not None:
            changes[name] = getattr(args, name)
    return params.replace(**changes) if changes else make_params(params.public())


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
