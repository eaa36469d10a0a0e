"""The compiled cache on disk: where it is, what it holds, a check of its symbols, clearing it.

Each cached entry point and equation (:mod:`.jit`) is one numba library
(``<function>-<key digest>.<n>.nbc`` beside its ``.nbi`` index, in the cache folder of its
source folder: :func:`cache_dirs`) holding the object code of the function and of every
compiled function it calls,
with the LLVM bitcode numba keeps for linking. Loaded into one process, libraries that define
one symbol share one definition: the JIT links every call to the first one loaded. That is
harmless only when the symbol names one code (docs/CHOICES.md, "compiled closures"), which
:func:`conflicts` checks over a filled cache.
"""
from __future__ import annotations

import glob
import os
import pickle
import re
from dataclasses import dataclass

_FILE = re.compile(r'^(?P<entry>.+)-(?P<key>[0-9a-f]{16})\.\d+\.nbc$')


def cache_dir() -> str:
    """The folder numba writes the core's compiled code to (``NUMBA_CACHE_DIR`` or the
    package's ``core/__pycache__``, as numba's locator decides)."""
    from .mathfn import restore
    cache = getattr(restore, '_cache', None)
    path = getattr(cache, '_cache_path', None)
    if path is None:
        raise RuntimeError('no compiled cache: NUMBA_DISABLE_JIT is set')
    return path


def cache_dirs() -> list[str]:
    """The folders numba writes the core's compiled code to, one per source folder of the
    core (``core``, ``core/arms``, ``core/variants``: numba keeps a function's cache by the
    folder of its file), as :func:`cache_dir` is the core's."""
    from . import jit
    from .mathfn import restore
    cache_dir()                                         # the error when there is none
    locator = type(restore._cache._impl.locator)
    out = []
    for folder, _dirs, files in sorted(os.walk(jit.CORE_DIR)):
        if any(f.endswith('.py') for f in files):       # not the __pycache__ folders
            path = locator(restore.py_func, os.path.join(folder, '__init__.py'))
            out.append(path.get_cache_path())
    return out


def cache_files(*folders: str) -> list[str]:
    """The cache's files in ``folders``: ``.nbi`` indexes, ``.nbc`` libraries and the empty
    ``.lock`` files an entry's compile holds (:mod:`.jit`)."""
    out = []
    for folder in folders:
        folder = glob.escape(folder)
        out += glob.glob(os.path.join(folder, '*.nb[ic]')) + \
            glob.glob(os.path.join(folder, '*.lock'))
    return sorted(out)


def clear(*folders: str) -> tuple[int, int]:
    """Remove the cache's files from ``folders`` (nothing else): (files, bytes) removed."""
    count = size = 0
    for path in cache_files(*folders):
        try:
            n = os.path.getsize(path)
            os.remove(path)
        except FileNotFoundError:
            continue
        count, size = count + 1, size + n
    return count, size


def symbol_path(symbol: str) -> tuple[str, ...]:
    """The names of a numba symbol's path (``_ZN<len><name>...``), as mangled: '<' and '>'
    stay ``_3c`` and ``_3e`` (numba leaves '_' alone, so the escapes cannot be undone):
    ('arm_selforg', 'core', 'kernels', 'build', '_3clocals_3e', 'rates_block')."""
    m = re.match(r'(?:cpython\.|cfunc\.)?_ZN', symbol)
    if not m:
        return (symbol,)
    parts, i = [], m.end()
    while i < len(symbol) and symbol[i].isdigit():
        j = i
        while symbol[j].isdigit():
            j += 1
        n = int(symbol[i:j])
        parts.append(symbol[j:j + n])
        i = j + n
    return tuple(parts)


def from_template(symbol: str) -> bool:
    """A function of ours numba names only by the code that built it: a closure
    (``<locals>``) or a function made by exec (``<dynamic>``). Not numba's own closures (the
    implementation of ``np.zeros``, ``numba.np.arrayobj.ol_np_zeros.<locals>.impl``): their
    code is set by the argument types the symbol carries, the same in every library that
    defines it (a cache of the step entries of two families held one under two keys)."""
    path = symbol_path(symbol)
    return path[:1] != ('numba',) and bool({'_3clocals_3e', '_3cdynamic_3e'} & set(path))


@dataclass
class Library:
    """One cached library: its file, the digest of the key it was compiled under, and the
    symbols of the functions it defines."""

    path: str
    key: str
    symbols: frozenset


def libraries(*folders: str) -> list[Library]:
    """Every cached library in ``folders`` (files of other numba versions are skipped)."""
    import llvmlite.binding as llvm
    out = []
    for path in cache_files(*folders):
        m = _FILE.match(os.path.basename(path))
        if not m:
            continue
        try:
            with open(path, 'rb') as fh:
                reduced = pickle.load(fh)
            _name, kind, data = reduced[0]
        except Exception:       # noqa: BLE001 -- another numba's format: not ours to read
            continue
        if kind != 'object':
            continue
        module = llvm.parse_bitcode(data[1])
        defined = frozenset(f.name for f in module.functions if not f.is_declaration)
        out.append(Library(path, m.group('key'), defined))
    return out


def conflicts(*folders: str) -> dict[str, list[str]]:
    """Symbols whose definitions in the cache can hold different code: a function built from
    a template (:func:`from_template`) defined by libraries compiled under different keys, i.e. from
    different sources. symbol -> the files defining it. (A module-level function of the core
    appears in many libraries, each under a key that contains the core's source hash: one
    source, optimised per library.)"""
    by_symbol: dict[str, list[Library]] = {}
    for lib in libraries(*folders):
        for s in lib.symbols:
            by_symbol.setdefault(s, []).append(lib)
    return {s: sorted(os.path.basename(lib.path) for lib in libs)
            for s, libs in sorted(by_symbol.items())
            if from_template(s) and len({lib.key for lib in libs}) > 1}
