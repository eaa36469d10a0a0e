"""``arm_selforg analyze``: P_close, P_new, episodes and figures from a recorded run."""
from __future__ import annotations

HELP = 'compute P_close, P_new and episodes from a bag (no graph needed) and plot Figs. 2, 3'


def add_arguments(p) -> None:
    p.add_argument('bag', help='bag directory (or a single .mcap file)')
    p.add_argument('--json', metavar='FILE', help='write the results as JSON')
    p.add_argument('--plots', metavar='DIR', help='write fig3_timeseries.png and fig2_rho_R.png')
    p.add_argument('--config', help='parameter YAML of the run (default: the one stored in the '
                   'bag by the recorder, else the preset of --variant)')
    p.add_argument('--variant', choices=['ED', 'TP', 'AT', 'DT'],
                   help='variant (with its Table 1 row) when the bag carries no parameters')
    p.add_argument('--set', action='append', default=[], metavar='NAME=VALUE',
                   help='override a parameter, e.g. --set E_t_over_U_m=0.05 (repeatable)')


def params_for(reader, args):
    """Parameters: --config, else the YAML the recorder stored, else the variant's preset;
    then --set. Returns (params, where they came from)."""
    import os
    import tempfile

    from ..core.params import load_params
    from ..core.presets import preset_path, with_variant
    from .simulate import parse_assignments
    stored = reader.custom_data().get('arm_selforg.params')
    if args.config:
        params, source = load_params(args.config), args.config
    elif stored:
        fd, tmp = tempfile.mkstemp(suffix='.yaml')
        try:
            with os.fdopen(fd, 'w', encoding='utf-8') as fh:
                fh.write(stored)
            params, source = load_params(tmp), 'the parameters stored in the bag'
        finally:
            os.unlink(tmp)
    else:
        variant = args.variant or 'ED'
        params = load_params(preset_path(variant))
        source = f'the {variant} preset (the bag stores no parameters)'
    if args.variant and args.variant != params.variant:
        params = with_variant(params, args.variant)
    changes = parse_assignments(args.set)
    return (params.replace(**changes) if changes else params), source


def run(args) -> int:
    import json
    import math
    import sys

    from ..bag.analysis import analyze, json_summary, plot
    from ..bag.reader import BagError, BagReader
    from ..cli import UserError
    try:
        reader = BagReader(args.bag)
        params, source = params_for(reader, args)
        summary = analyze(reader, params, keep_series=bool(args.plots))
    except BagError as exc:
        raise UserError(str(exc)) from None
    for line in summary['problems']:
        print(f'warning: {line}', file=sys.stderr)

    def num(v):
        return 'undefined' if isinstance(v, float) and math.isnan(v) else f'{v:.4f}'
    print(f'parameters: {source} (variant {params.variant}, E_t {params.E_t:.4g} J, '
          f'v_tar_max {params.v_tar_max:.4g} m/s)')
    print(f'steps {summary["steps"]}  P_close {num(summary["p_close"])}  '
          f'P_new {num(summary["p_new"])}  episodes {summary["episodes"]}  '
          f'missed steps {summary["missed_steps"]}')
    try:
        if args.plots:
            for p in plot(summary, args.plots):
                print(f'wrote {p}')
        if args.json:
            out = json_summary(summary)
            out['params'] = params.public()
            with open(args.json, 'w', encoding='utf-8') as fh:
                json.dump(out, fh, indent=2, default=float)
    except OSError as exc:      # e.g. --plots names a file, --json a directory
        raise UserError(f'cannot write {exc.filename or "output"}: '
                        f'{exc.strerror or exc}') from None
    if summary['steps'] == 0:
        raise UserError(f'{args.bag}: controller/internals holds no usable message')
    return 0
