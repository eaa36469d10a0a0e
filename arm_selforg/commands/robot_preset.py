"""``arm_selforg robot-preset``: a robot preset (the parameter file config/ur5.yaml is) for any
URDF, its workspace and scales derived by the presets' rule (:mod:`arm_selforg.core.arms.
workspace`; docs/CHOICES.md, "Workspace")."""
from __future__ import annotations

from . import add_chain_arguments

HELP = "write a robot preset (the arm, its workspace and scales) for a URDF's chain"


def add_arguments(p) -> None:
    add_chain_arguments(p)
    p.add_argument('--tool-offset', nargs=3, type=float, metavar=('X', 'Y', 'Z'),
                   help='the hand as a point of the tip frame (m)')
    p.add_argument('--joint-limits', default='', metavar='YAML',
                   help="a ros2_control joint_limits YAML (each limit the tighter of it and "
                        "the URDF's)")
    p.add_argument('--out', metavar='FILE', help='write the preset here (default: print it)')


def preset_text(values: dict, rho: float, chain, source: str) -> str:
    """The preset file of ``values`` (:func:`~arm_selforg.core.arms.workspace.derive`)."""
    from ..core.config import as_parameter_file
    header = '\n'.join([
        f'# {chain.base_link} -> {chain.tip_link} of {source} as the model\'s arm (arm: chain): '
        f'{chain.n} joints ({", ".join(chain.names)}), rho = {rho:.4f} m.',
        '# Written by `arm_selforg robot-preset` with the presets\' rule (docs/CHOICES.md, '
        '"Workspace"): the robot stands',
        '# on a table (z = 0), the objects move in a disc 0.1 rho above it, 0.55 rho in front, '
        'radius 0.3 rho;',
        '# s_R follows the reach as the paper\'s (L / 2), v_max the disc. Compose with a '
        'variant:',
        '#   arm_selforg up --config THIS.yaml --config config/tp.yaml'])
    return as_parameter_file(values, header)


def run(args) -> int:
    import os

    from ..cli import UserError, check_output
    from ..core.arms.chain import chain_of
    from ..core.arms.workspace import derive
    from ..core.params import ParameterError
    values = {'robot_description': os.path.abspath(args.urdf) if os.path.isfile(args.urdf)
              else args.urdf, 'base_link': args.base_link, 'tip_link': args.tip_link,
              'tool_offset': list(args.tool_offset or []), 'joint_limits': args.joint_limits}
    if args.out:
        check_output(args.out, '--out')
    try:
        out, rho = derive(values)
        chain = chain_of(values)
    except ParameterError as exc:
        raise UserError(f'--urdf {args.urdf}: {exc}') from None
    text = preset_text(out, rho, chain, args.urdf)
    if not args.out:
        print(text, end='')
        return 0
    with open(args.out, 'w', encoding='utf-8') as fh:
        fh.write(text)
    print(f'wrote {args.out} ({chain.n} joints, rho = {rho:.4f} m)')
    return 0
