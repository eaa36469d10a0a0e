"""``arm_selforg params``: the complete parameter set a configuration resolves to."""
from __future__ import annotations

HELP = 'print the complete, validated parameter file of a configuration (what the nodes get)'


def add_arguments(p) -> None:
    p.add_argument('--config', action='append', default=[], metavar='YAML',
                   help='ROS 2 parameter file (repeatable: later files overlay earlier ones)')
    p.add_argument('--variant', help='switch to this variant (ED, TP, AT, DT or an import '
                   'path) with its preset')
    p.add_argument('--set', action='append', default=[], metavar='NAME=VALUE',
                   help='override a parameter, e.g. --set U_m=20.0 (repeatable)')
    p.add_argument('--output', metavar='FILE', help='write the file here instead of stdout')


def resolved_file(args) -> tuple[str, list]:
    """(the parameter file text, the notes) of --config/--variant/--set."""
    from ..core.config import as_parameter_file, command_line
    from ..graph.parameters import ALL_SETTINGS
    res = command_line(args.config, args.variant, args.set, extra=ALL_SETTINGS)
    values = {**res.params.public(), **res.extra}
    header = ('# Resolved by `arm_selforg params` from config/model.yaml, the '
              f'{res.params.variant} preset' + ''.join(f', {c}' for c in args.config) +
              (', --set ' + ' '.join(args.set) if args.set else '') + '.')
    return as_parameter_file(values, header), res.notes


def run(args) -> int:
    import sys
    text, notes = resolved_file(args)
    for note in notes:
        print(f'note: {note}', file=sys.stderr)
    if args.output:
        with open(args.output, 'w', encoding='utf-8') as fh:
            fh.write(text)
    else:
        sys.stdout.write(text)
    return 0
