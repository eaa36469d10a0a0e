"""``arm_selforg ros2-control``: the controllers YAML and the URDF's ``<ros2_control>`` block
for any serial chain (:mod:`arm_selforg.graph.ros2_control`), to paste into a bringup."""
from __future__ import annotations

import os

from . import add_chain_arguments

HELP = ('write the ros2_control controllers YAML and the URDF <ros2_control> block for a '
        'chain (velocity commands, position and velocity states)')


def add_arguments(p) -> None:
    add_chain_arguments(p)
    p.add_argument('--joints', nargs='+', metavar='NAME',
                   help='the command order (every joint of the chain once; default: the '
                        'chain\'s order from the base), e.g. your driver\'s')
    p.add_argument('--plugin', default='mock_components/GenericSystem',
                   help='the hardware plugin of the <ros2_control> block (default: '
                        'mock_components/GenericSystem; your driver\'s for a real arm)')
    p.add_argument('--update-rate', type=int, default=100, metavar='HZ',
                   help='the controller manager\'s update rate (default 100)')
    p.add_argument('--out', metavar='DIR',
                   help='write DIR/ros2_controllers.yaml and DIR/ros2_control.urdf.xml '
                        '(default: print both)')


def run(args) -> int:
    from ..cli import UserError, check_output
    from ..core.arms.chain import chain_of
    from ..core.params import ParameterError
    from ..graph.ros2_control import ControlError, controllers_yaml, ros2_control_block
    if not 1 <= args.update_rate <= 100_000:
        raise UserError(f'--update-rate {args.update_rate}: allowed 1 to 100000 Hz')
    try:
        chain = chain_of({'robot_description': args.urdf, 'base_link': args.base_link,
                          'tip_link': args.tip_link, 'tool_offset': [], 'joint_limits': ''})
        yaml_text = controllers_yaml(chain, args.joints, args.update_rate)
    except (ParameterError, ControlError) as exc:
        raise UserError(f'--urdf {args.urdf}: {exc}' if isinstance(exc, ParameterError)
                        else str(exc)) from None
    block = ros2_control_block(chain, plugin=args.plugin)
    if not args.out:
        print(yaml_text)
        print(block, end='')
        return 0
    check_output(args.out, '--out', folder=True)
    os.makedirs(args.out, exist_ok=True)
    for name, text in (('ros2_controllers.yaml', yaml_text), ('ros2_control.urdf.xml', block)):
        with open(os.path.join(args.out, name), 'w', encoding='utf-8') as fh:
            fh.write(text)
        print(f'wrote {os.path.join(args.out, name)}')
    return 0
