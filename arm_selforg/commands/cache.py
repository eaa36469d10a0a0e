"""``arm_selforg cache``: the compiled cache (numba) -- where it is, a check, clearing it, and
compiling ahead of time what a configuration needs (``--warm``)."""
from __future__ import annotations

HELP = ('show, check (--check), empty (--clear) or fill (--warm) the cache of compiled '
        'kernels')

WARM = ('nodes', 'engine', 'all')
"""What ``--warm`` compiles: the nodes' code (the controller's single step, the targets'
motion, the metrics' criterion: what a node compiles at start), the engine's loops
(``simulate``, ``experiments``: the per-arm loop, the block loop of one thread and of all
cores), or both."""


def add_arguments(p) -> None:
    p.add_argument('--clear', action='store_true',
                   help='remove every compiled file (they are compiled again on next use)')
    p.add_argument('--check', action='store_true',
                   help='exit 1 if two cached libraries define one symbol from different '
                        'sources (docs/CHOICES.md, "compiled closures")')
    p.add_argument('--warm', nargs='?', const='nodes', choices=WARM,
                   help='compile now (or load) what a run of the configuration needs, so that '
                        'no node or command spends its start compiling: nodes (default), '
                        'engine or all')
    p.add_argument('--config', action='append', default=[], metavar='YAML',
                   help='with --warm: the parameter files of the run, as for simulate and up '
                        '(default: each built-in variant\'s preset on the paper\'s arm)')
    p.add_argument('--variant', help='with --warm: switch to this variant with its preset')
    p.add_argument('--set', action='append', default=[], metavar='NAME=VALUE',
                   help='with --warm: override a parameter (repeatable)')


def warm_configurations(args) -> list:
    """The validated parameters ``--warm`` compiles for: the one configuration of
    --config/--variant/--set, or without them every built-in variant's preset."""
    from ..core import config
    from ..core.variants import builtin_names
    if args.config or args.variant or args.set:
        from .simulate import build_params
        return [build_params(args)]
    return [config.preset(name) for name in builtin_names()]


def warm(params, what: str) -> list[tuple[str, float, int]]:
    """Call each piece of code ``what`` (one of :data:`WARM`) names once, on throw-away
    state: [(piece, seconds, functions numba compiled for it)]; 0 compiled: the piece was
    loaded from the cache, or this process had it already."""
    import time

    from ..core.engine import Ensemble
    from ..core.kernels import BLOCK
    from ..core.objects import ObjectStream
    from ..core.stepper import Stepper
    from ..graph.monitor import warm_up as monitor_warm_up
    from numba.core.event import install_recorder

    pieces = []
    if what in ('nodes', 'all'):
        pieces += [('controller step', lambda: Stepper(params).warm_up()),
                   ('targets motion', lambda: ObjectStream(params).warm_up()),
                   ('metrics criterion', monitor_warm_up)]
    if what in ('engine', 'all'):
        for label, arms, kernel in (('per-arm loop', 1, 'reference'),
                                    ('block loop', 2, 'fast'),
                                    ('block loop, all cores', BLOCK + 1, 'fast')):
            pieces.append((label, lambda arms=arms, kernel=kernel: Ensemble(
                [params.replace(seed=params.seed + i) for i in range(arms)],
                kernel=kernel).advance(1)))
    out = []
    for label, call in pieces:
        start = time.perf_counter()
        with install_recorder('numba:compile') as events:
            call()
        compiled = sum(1 for _, e in events.buffer if e.is_end)
        out.append((label, time.perf_counter() - start, compiled))
    return out


def run(args) -> int:
    import os

    from ..cli import UserError
    from ..core import jitcache
    try:
        folders = jitcache.cache_dirs()
    except RuntimeError as exc:
        raise UserError(str(exc)) from None
    if args.warm is None and (args.config or args.variant or args.set):
        raise UserError('--config, --variant and --set go with --warm')
    if args.warm:
        from ..core.arms import of
        from ..core.kernels import code_name
        for params in warm_configurations(args):
            code = code_name(params.variant_module, of(params))
            for label, seconds, compiled in warm(params, args.warm):
                how = f'compiled {compiled} functions' if compiled else 'nothing to compile'
                print(f'warm: {code}: {label}: {how}, {seconds:.1f} s', flush=True)
    files = jitcache.cache_files(*folders)
    size = sum(os.path.getsize(f) for f in files if os.path.exists(f))
    print(f'compiled cache: {", ".join(folders)}: {sum(f.endswith(".nbc") for f in files)} '
          f'libraries, {size / 1e6:.1f} MB')
    status = 0
    if args.check:
        bad = jitcache.conflicts(*folders)
        for symbol, where in bad.items():
            print(f'conflict: {symbol} defined from different sources in {", ".join(where)}')
        print(f'check: {len(bad)} conflicting symbols in '
              f'{len(jitcache.libraries(*folders))} libraries')
        status = 1 if bad else 0
    if args.clear:
        count, removed = jitcache.clear(*folders)
        print(f'cleared: {count} files ({removed / 1e6:.1f} MB) removed')
    return status
