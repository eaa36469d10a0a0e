"""``arm_selforg recover``: rebuild summary, index and metadata.yaml of a crashed bag."""
from __future__ import annotations

HELP = ('repair a bag cut by a crash or damaged (rebuilds each file\'s summary, index and '
        'metadata.yaml; says what was lost)')


def add_arguments(p) -> None:
    p.add_argument('bag', help='bag directory (or a single .mcap file)')
    p.add_argument('--no-backup', action='store_true',
                   help='do not keep damaged originals as <file>.orig')


def run(args) -> int:
    from ..bag.reader import BagError
    from ..bag.recover import recover
    from ..cli import UserError
    try:
        report = recover(args.bag, backup=not args.no_backup)
    except BagError as exc:
        raise UserError(str(exc)) from None
    print('\n'.join(report.lines()))
    return 0
