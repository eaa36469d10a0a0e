"""``arm_selforg record``: record a running graph into a rosbag2-compatible bag."""
from __future__ import annotations

from ..cli import finite

HELP = 'record topics of a running graph into a bag (default: the suite\'s topics)'


def add_arguments(p) -> None:
    p.add_argument('topics', nargs='*', metavar='TOPIC',
                   help='topics to record (default: the suite\'s, arm_selforg/graph/topics.py)')
    p.add_argument('-o', '--output', required=True, metavar='DIR',
                   help='bag directory to create (must not exist or be empty)')
    p.add_argument('-a', '--all', action='store_true', help='record every topic')
    p.add_argument('-e', '--include', default='', metavar='REGEX',
                   help='also record topics whose full name matches REGEX')
    p.add_argument('-x', '--exclude', default='', metavar='REGEX',
                   help='never record topics whose full name matches REGEX')
    p.add_argument('--compression', choices=['none', 'zstd', 'lz4'], default='none',
                   help='chunk compression (default none)')
    p.add_argument('--chunk-size', type=int, default=768 * 1024, metavar='BYTES',
                   help='chunk size before compression (default 786432)')
    p.add_argument('--chunk-interval', type=finite, default=1.0, metavar='S',
                   help='close a chunk at least this often: the most a crash loses (default 1)')
    p.add_argument('--max-bag-size', type=int, default=0, metavar='BYTES',
                   help='split into a new file at this size (0: never)')
    p.add_argument('--max-bag-duration', type=finite, default=0.0, metavar='S',
                   help='split into a new file after this much recorded time (0: never)')
    p.add_argument('--duration', type=finite, default=0.0, metavar='S',
                   help='stop after S seconds (default: until Ctrl-C / SIGTERM)')
    p.add_argument('--params-file', default='', metavar='YAML',
                   help='parameter file of the run, stored in the bag for analyze')


def run(args) -> int:
    import os

    from ..cli import UserError
    from ..nodes.recorder import SUITE_TOPICS, Selection, main
    if os.path.exists(args.output) and (not os.path.isdir(args.output) or
                                        os.listdir(args.output)):
        raise UserError(f'{args.output} already exists: choose a new bag directory')
    try:
        Selection((), args.include, args.exclude)
    except ValueError as exc:
        raise UserError(str(exc)) from None
    if args.params_file and not os.path.isfile(args.params_file):
        raise UserError(f'--params-file {args.params_file}: no such file')
    topics = list(args.topics) or ([] if args.all else list(SUITE_TOPICS))
    overrides = {'output': args.output, 'topics': topics or [''], 'all': args.all,
                 'include': args.include, 'exclude': args.exclude,
                 'compression': args.compression, 'chunk_size': args.chunk_size,
                 'chunk_interval': args.chunk_interval, 'max_bag_size': args.max_bag_size,
                 'max_bag_duration': float(args.max_bag_duration),
                 'duration': float(args.duration), 'params_file': args.params_file}
    return main(['arm_selforg-record'], **overrides)
