"""``arm_selforg cache``: the compiled cache (numba) -- where it is, a check, clearing it."""
from __future__ import annotations

HELP = 'show, check (--check) or empty (--clear) the cache of compiled kernels'


def add_arguments(p) -> None:
    p.add_argument('--clear', action='store_true',
                   help='remove every compiled file (they are compiled again on next use)')
    p.add_argument('--check', action='store_true',
                   help='exit 1 if two cached libraries define one symbol from different '
                        'sources (docs/CHOICES.md, "compiled closures")')


def run(args) -> int:
    import os

    from ..cli import UserError
    from ..core import jitcache
    try:
        folders = jitcache.cache_dirs()
    except RuntimeError as exc:
        raise UserError(str(exc)) from None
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
