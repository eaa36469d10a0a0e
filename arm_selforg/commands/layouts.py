"""``arm_selforg layouts``: the Foxglove and PlotJuggler layouts for the arm of a parameter
file (:mod:`arm_selforg.graph.layouts`): its joints, its base frame, its size."""
from __future__ import annotations

import json
import os

HELP = 'write the Foxglove and PlotJuggler layouts for the arm of a parameter file'


def add_arguments(p) -> None:
    p.add_argument('--config', action='append', default=[],
                   help='ROS 2 parameter YAML giving the arm (repeatable), e.g. config/ur5.yaml')
    p.add_argument('--out', required=True, metavar='DIR',
                   help='write DIR/arm_selforg.json (Foxglove) and DIR/arm_selforg.xml '
                        '(PlotJuggler)')


def run(args) -> int:
    from ..cli import UserError, check_output
    from ..core.config import command_line
    from ..core.params import ParameterError
    from ..core.paths import config_dir
    from ..graph.joints import joints_of
    from ..graph.layouts import foxglove_layout, plotjuggler_layout
    try:
        params = command_line(args.config).params
        arm = joints_of(params)
    except ParameterError as exc:
        raise UserError(str(exc)) from None
    check_output(args.out, '--out', folder=True)
    with open(os.path.join(config_dir(), 'foxglove', 'arm_selforg.json'), encoding='utf-8') as fh:
        foxglove = foxglove_layout(json.load(fh), arm.base, params.L)
    with open(os.path.join(config_dir(), 'plotjuggler', 'arm_selforg.xml'),
              encoding='utf-8') as fh:
        plotjuggler = plotjuggler_layout(fh.read(), arm.names)
    os.makedirs(args.out, exist_ok=True)
    for name, text in (('arm_selforg.json', json.dumps(foxglove, indent=2) + '\n'),
                       ('arm_selforg.xml', plotjuggler)):
        with open(os.path.join(args.out, name), 'w', encoding='utf-8') as fh:
            fh.write(text)
        print(f'wrote {os.path.join(args.out, name)}')
    return 0
