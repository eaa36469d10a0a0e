"""``arm_selforg analyze``: P_close, P_new, episodes and figures from a recorded run."""
from __future__ import annotations

HELP = 'compute P_close, P_new and episodes from a bag (no graph needed) and plot Figs. 2, 3'


def add_arguments(p) -> None:
    p.add_argument('bag', help='bag directory (or a single .mcap file)')
    p.add_argument('--json', metavar='FILE', help='write the results as JSON')
    p.add_argument('--plots', metavar='DIR', help='write fig3_timeseries.png and fig2_rho_R.png')
    p.add_argument('--set', action='append', default=[], metavar='NAME=VALUE',
                   help='the following criterion instead of the recorded one: criterion '
                        '(eq9, hysteresis, gap), criterion_band, tau_gap, dt (repeatable)')


def run(args) -> int:
    import json
    import math
    import sys

    from ..analysis import analyze, json_summary, plot, stored_variant
    from ..bag.metadata import first_seen_lines
    from ..bag.reader import BagError, BagReader
    from ..cli import UserError
    from ..core.params import ParameterError
    try:
        reader = BagReader(args.bag)
        summary = analyze(reader, keep_series=bool(args.plots), sets=args.set)
    except (BagError, ParameterError) as exc:
        raise UserError(str(exc)) from None
    for line in summary['problems']:
        print(f'warning: {line}', file=sys.stderr)
    if summary['rejected']:
        print(f"warning: {summary['rejected']} internals rows rejected, the last because: "
              f"{summary['reject_reason']}", file=sys.stderr)

    def num(v):
        return 'undefined' if isinstance(v, float) and math.isnan(v) else f'{v:.4f}'
    print(f'Eq. (9) thresholds from the rows: E_t {num(summary["E_t"])} J, v_tar_max '
          f'{num(summary["v_tar_max"])} m/s')
    c = summary['criterion']
    print(f"criterion {c['criterion']}" + (f", criterion_band {c['criterion_band']}"
                                           if c['criterion'] == 'hysteresis' else '') +
          (f", tau_gap {c['tau_gap']} s = {summary['gap_steps']} steps of {c['dt']} s"
           if c['criterion'] == 'gap' else ''))
    print(f'steps {summary["steps"]}  P_close {num(summary["p_close"])}  '
          f'P_new {num(summary["p_new"])}  episodes {summary["episodes"]}  '
          f'missed steps {summary["missed_steps"]}')
    for line in first_seen_lines(reader.topics().values()):
        print(line)
    try:
        if args.plots:
            for p in plot(summary, args.plots):
                print(f'wrote {p}')
        if args.json:
            out = json_summary(summary)
            stored = reader.custom_data().get('arm_selforg.params')
            if stored:
                out['params_file'] = stored          # the resolved file the nodes ran with
                out['variant'] = stored_variant(stored)
            with open(args.json, 'w', encoding='utf-8') as fh:
                json.dump(out, fh, indent=2, default=float)
    except OSError as exc:      # e.g. --plots names a file, --json a directory
        raise UserError(f'cannot write {exc.filename or "output"}: '
                        f'{exc.strerror or exc}') from None
    if summary['steps'] == 0:
        why = f" (the last rejected because: {summary['reject_reason']})" \
            if summary['rejected'] else ''
        raise UserError(f'{args.bag}: controller/internals holds no usable message{why}')
    return 0
