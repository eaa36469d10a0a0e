"""``arm_selforg play``: replay a bag into the graph with its original timing."""
from __future__ import annotations

from ..cli import finite

HELP = 'replay a bag (original timing, --rate, --loop, --start-offset, /clock, recorded QoS)'


def add_arguments(p) -> None:
    p.add_argument('bag', help='bag directory (or a single .mcap file)')
    p.add_argument('topics', nargs='*', metavar='TOPIC', help='play only these topics')
    p.add_argument('-r', '--rate', type=finite, default=1.0, help='speed factor (default 1)')
    p.add_argument('-l', '--loop', action='store_true', help='play again and again')
    p.add_argument('--start-offset', type=finite, default=0.0, metavar='S',
                   help='start S seconds into the bag')
    p.add_argument('-e', '--regex', default='', metavar='REGEX',
                   help='play topics whose full name matches REGEX')
    p.add_argument('-x', '--exclude', default='', metavar='REGEX',
                   help='leave out topics whose full name matches REGEX')
    p.add_argument('--no-clock', action='store_true',
                   help='do not publish a /clock of the log times (a recorded /clock is then '
                        'replayed as is)')
    p.add_argument('--log-clock', action='store_true',
                   help="publish /clock with the messages' log (receive) times at "
                        "--clock-rate even when the bag recorded its own /clock (default: "
                        'replay the recorded one, whose time the stamps carry)')
    p.add_argument('--clock-rate', type=finite, default=100.0, metavar='HZ',
                   help='/clock publishing rate (default 100)')
    p.add_argument('--wait-for-subscribers', type=int, default=0, metavar='N',
                   help='start once every topic has N subscribers (at most --wait-timeout s)')
    p.add_argument('--wait-timeout', type=finite, default=10.0, metavar='S')
    p.add_argument('--delay', type=finite, default=0.0, metavar='S',
                   help='sleep S seconds before playing, after any wait for subscribers')


def run(args) -> int:
    from ..bag.reader import BagError, BagReader
    from ..cli import UserError
    from ..nodes.player import main
    if not args.rate > 0:
        raise UserError(f'--rate {args.rate}: must be > 0')
    if args.start_offset < 0:
        raise UserError(f'--start-offset {args.start_offset}: must be >= 0')
    if not args.clock_rate > 0:
        raise UserError(f'--clock-rate {args.clock_rate}: must be > 0')
    try:
        reader = BagReader(args.bag)     # bad input: one clear line before ROS starts
    except BagError as exc:
        raise UserError(str(exc)) from None
    md = reader.metadata or {}
    if md.get('message_count') and 'duration' in md:
        length = int(md['duration']['nanoseconds']) * 1e-9
        if args.start_offset > length:
            raise UserError(f'--start-offset {args.start_offset}: beyond the end of the bag '
                            f'({length:.1f} s long)')
    return main(['arm_selforg-play'], bag=args.bag, rate=float(args.rate), loop=args.loop,
                start_offset=float(args.start_offset), topics=list(args.topics) or [''],
                regex=args.regex, exclude=args.exclude, clock=not args.no_clock,
                log_clock=bool(args.log_clock),
                clock_rate=float(args.clock_rate),
                wait_for_subscribers=int(args.wait_for_subscribers),
                wait_timeout=float(args.wait_timeout), delay=float(args.delay))
