"""``arm_selforg info``: what a bag holds (topics, types, counts, when each was first seen) and,
with ``--check``, every damaged byte range (the checks of ``recover``, writing nothing)."""
from __future__ import annotations

HELP = 'show a bag\'s topics, counts and first-seen times; --check verifies every record'


def add_arguments(p) -> None:
    p.add_argument('bag', help='bag directory (or a single .mcap file)')
    p.add_argument('--check', action='store_true',
                   help='read every record and report damage (as recover would, writing nothing)')


def run(args) -> int:
    from ..bag.metadata import first_seen_lines
    from ..bag.reader import BagError, BagReader
    from ..bag.recover import recover
    from ..cli import UserError
    try:
        reader = BagReader(args.bag, strict_metadata=False)
        topics = reader.topics()
        report = recover(args.bag, check_only=True) if args.check else None
    except BagError as exc:
        raise UserError(str(exc)) from None
    start = reader.start_time()
    print(f'bag {reader.path}: {len(reader.files)} files, '
          f'{"closed" if reader.complete else "not closed (cut by a crash?) or damaged"}, '
          f'{sum(t.message_count for t in topics.values())} messages'
          + (f', first at {start * 1e-9:.3f} s since the epoch' if start else ''))
    for name, t in sorted(topics.items()):
        print(f'  {name} [{t.type or "unknown type"}]: {t.message_count}')
    for line in first_seen_lines(topics.values()):
        print(line)
    if report is not None:
        print('\n'.join(report.lines()))
        return 1 if any(f.damaged or f.dropped for f in report.files) else 0
    for line in reader.problems:
        print(f'warning: {line}')
    return 0
