"""How the core is compiled: numba decorators and a compilation cache keyed on the source.

Three kinds of compiled functions:

* :func:`equation` -- a small scalar function (one equation of the paper). Inlined into every
  caller at numba's IR level, so the readable per-arm loop and the SIMD loop over the lanes of
  a block run the very same operations; never called from Python in the hot path, never cached
  on its own.
* :func:`helper` -- a piece of a kernel's loops (a stage, a step of one arm): compiled once
  per kernel and called;
* :func:`entry` -- a loop called from Python (a kernel, a single step for the nodes). Cached
  on disk under a key that is the SHA-256 of every source file of ``arm_selforg/core`` (plus,
  for a variant's kernels, the variant's own module): an edit anywhere in the core, or in a
  variant defined outside the package, can never run stale compiled code. numba's own cache
  checks only the time stamp of the file that defines the entry point.

``NUMBA_DISABLE_JIT=1`` runs all of it as plain Python (the transcendentals of
:mod:`.mathfn` included), bit for bit the same arithmetic except that subnormals are not
flushed to zero there (no FTZ/DAZ), only slower; caching is then off.
"""
from __future__ import annotations

import glob
import hashlib
import os
import re

import numba
from numba.core.caching import FunctionCache, IndexDataCacheFile

OPTIONS = dict(error_model='numpy')
"""IEEE semantics for division (inf/nan instead of ZeroDivisionError checks), as numpy."""

DISABLED = bool(numba.config.DISABLE_JIT)
CORE_DIR = os.path.dirname(os.path.abspath(__file__))


def source_hash(paths) -> str:
    """SHA-256 over the contents of ``paths`` (sorted), hex."""
    h = hashlib.sha256()
    for path in sorted(paths):
        h.update(os.path.basename(path).encode())
        with open(path, 'rb') as fh:
            h.update(fh.read())
    return h.hexdigest()


def _core_sources() -> list[str]:
    out = []
    for folder, _dirs, files in os.walk(CORE_DIR):
        out += [os.path.join(folder, f) for f in files if f.endswith('.py')]
    return out


CORE_KEY = source_hash(_core_sources())
"""Hash of the core's source: part of every cache key."""


class _KeyedCache(FunctionCache):
    """numba's FunctionCache keyed on ``key`` instead of the file's time stamp and bytecode.

    The key is part of the file names (``<function>-<tag>-<key>.nbi/.nbc``): two processes
    compiling the same entry from different sources (an edit while a run goes on) can never
    pair one's index with the other's code, a race numba's shared file names allow. ``tag``
    separates entry points built from one template (one per variant). When one is saved, the
    same entry's files under other keys (or from another line of its file) are removed."""

    def __init__(self, py_func, key: str, tag: str):
        self._key = key
        super().__init__(py_func)
        self._prefix = self._impl.filename_base + (f'-{tag}' if tag else '')
        self._digest = hashlib.sha256(key.encode()).hexdigest()[:16]
        self._cache_file = IndexDataCacheFile(cache_path=self._cache_path,
                                              filename_base=f'{self._prefix}-{self._digest}',
                                              source_stamp=key)

    def _index_key(self, sig, codegen):
        return (sig, codegen.magic_tuple(), self._key)

    def save_overload(self, sig, data):
        super().save_overload(sig, data)
        # the same entry under other keys, or at another line of its file: stale
        mine = f'{self._prefix}-{self._digest}.'
        pattern = re.sub(r'-\d+(\.py\d+)', r'-*\1', glob.escape(self._prefix), count=1)
        for path in glob.glob(os.path.join(glob.escape(self._cache_path),
                                           pattern + '-' + '[0-9a-f]' * 16 + '.*nb[ic]')):
            if not os.path.basename(path).startswith(mine):
                try:
                    os.remove(path)
                except OSError:
                    pass


def equation(fn):
    """Decorator: a scalar equation, inlined into its callers (numba IR)."""
    return numba.njit(inline='always', **OPTIONS)(fn)


def helper(fn):
    """Decorator: a compiled piece of a kernel's loops, compiled once and called (LLVM
    inlines the small ones); inlining these at numba's IR level multiplied compile times
    by ten (each RK4 stage copies the right-hand side)."""
    return numba.njit(**OPTIONS)(fn)


def entry(fn=None, *, parallel: bool = False, key: str = CORE_KEY, tag: str = ''):
    """Decorator: a compiled entry point, cached under ``key`` (default: the core's hash); it
    releases the GIL, so serial entries can run side by side in Python threads."""
    def wrap(f):
        disp = numba.njit(parallel=parallel, nogil=True, **OPTIONS)(f)
        if not DISABLED:
            disp._cache = _KeyedCache(disp.py_func, key, tag)
        return disp
    return wrap(fn) if fn is not None else wrap
