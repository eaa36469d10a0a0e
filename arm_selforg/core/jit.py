"""How the core is compiled: numba decorators and a compilation cache keyed on the source.

Three kinds of compiled functions:

* :func:`equation` -- a small scalar function (one equation of the paper). Compiled once per
  argument types and inlined into every caller by LLVM (numba's ``forceinline``: LLVM's
  ``alwaysinline``), so the readable per-arm loop and the SIMD loop over the lanes of a block
  run the very same operations; never called from Python in the hot path.
* :func:`helper` -- a piece of a kernel's loops (a stage, a step of one arm): compiled once
  per kernel and called; its optimised code is linked into each caller's and never made
  machine code of its own (:class:`_LinkedLibrary`: no caller runs it);
* :func:`entry` -- a loop called from Python (a kernel, a single step for the nodes). Cached
  on disk under a key that is the SHA-256 of every source file of ``arm_selforg/core`` (plus,
  for a variant's kernels, the variant's own module): an edit anywhere in the core, or in a
  variant defined outside the package, can never run stale compiled code. numba's own cache
  checks only the time stamp of the file that defines the entry point.

Compiled closures (a kernel family: the kernels of one variant, built by ``kernels.build``)
are named by :class:`Family`: every function compiled from a closure carries the family's
label and the digest of its key in its symbol, so that two families never define one symbol
with different code, whichever process compiled them and in whichever order
(docs/CHOICES.md, "compiled closures"). The decorators refuse a closure without a family.

``ARM_SELFORG_COMPILE_LOG=FILE`` appends a line to FILE for each function numba compiles (a
cache miss) in any process that imports the core: where a cold run's time goes.

``NUMBA_DISABLE_JIT=1`` runs all of it as plain Python (the transcendentals of
:mod:`.mathfn` included), bit for bit the same arithmetic except that subnormals are not
flushed to zero there (no FTZ/DAZ), only slower; caching is then off.
"""
from __future__ import annotations

import fcntl
import glob
import hashlib
import os
import re
import sys
import threading
import time

import numba
import numba.core.event
from numba.core import types
from numba.core.caching import FunctionCache, IndexDataCacheFile
from numba.core.codegen import JITCodeLibrary
from numba.core.compiler import Compiler
from numba.core.compiler_lock import global_compiler_lock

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

    The key is part of the file names (``<function>-<key digest>.nbi/.nbc``): two processes
    compiling the same entry from different sources (an edit while a run goes on) can never
    pair one's index with the other's code, a race numba's shared file names allow. When one
    is saved, the files matching ``stale`` (a glob: the same entry under other keys, or from
    another line of its file) other than its own are removed."""

    def __init__(self, py_func, key: str, mark: str = ''):
        self._key = key
        super().__init__(py_func)
        self._prefix = self._impl.filename_base
        self._digest = digest(key)
        self._stale = _stale_glob(self._prefix, mark)
        self._cache_file = IndexDataCacheFile(cache_path=self._cache_path,
                                              filename_base=f'{self._prefix}-{self._digest}',
                                              source_stamp=key)
        self.lock_path = os.path.join(self._cache_path, f'{self._prefix}-{self._digest}.lock')

    def _index_key(self, sig, codegen):
        return (sig, codegen.magic_tuple(), self._key)

    def save_overload(self, sig, data):
        super().save_overload(sig, data)
        mine = f'{self._prefix}-{self._digest}.'
        for path in glob.glob(os.path.join(glob.escape(self._cache_path), self._stale)):
            if not os.path.basename(path).startswith(mine):
                try:
                    os.remove(path)
                except OSError:
                    pass


def digest(key: str) -> str:
    """The first 16 hex digits of SHA-256(key): a key's mark in file and symbol names."""
    return hashlib.sha256(key.encode()).hexdigest()[:16]


def _stale_glob(filename_base: str, mark: str = '') -> str:
    """The glob of an entry's cache files under any key and line: ``filename_base`` is
    ``<module>.<qualname>-<line>.py<ver>``; ``mark`` (a family's digest inside the qualname)
    and the line become wildcards."""
    base = glob.escape(filename_base)      # a mark is hex digits: escaping leaves it alone
    if mark:
        base = base.replace(mark, '*')
    return re.sub(r'-\d+(\.py\d+)$', r'-*\1', base) + '-' + '[0-9a-f]' * 16 + '.*nb[ic]'


def _unnamed_closure(fn) -> bool:
    """A function numba cannot tell apart from another built by the same code: a closure
    (``<locals>`` in its qualified name) or one made by exec (no module)."""
    return '<locals>' in fn.__qualname__ or getattr(fn, '__module__', None) is None


def _refuse_unnamed(fn):
    if _unnamed_closure(fn) and not getattr(fn, '_family', None):
        raise TypeError(
            f'{fn.__qualname__}: a compiled closure needs a jit.Family (numba names compiled '
            'functions by module, name and a per-process counter, so two closures of one '
            'template would share a symbol in the cache)')


def equation(fn, *, key: str | None = None):
    """Decorator: a scalar equation, compiled once per argument types (constants typed as
    plain int64/bool, as :func:`helper` with ``literals=False``) and always inlined into its
    callers by LLVM, which then vectorises the lane loops around it as if it were written
    there. numba's own inlining (``inline='always'``) copies and retypes the equation's IR at
    every call site: a kernel family took 1.2-1.4x as long to compile (docs/CHOICES.md,
    "compiled kernel"). Whether for a caller or for a call from Python (a node's checks at
    start, a test), it is compiled on its own and, when its source is a file of the core,
    cached on disk under ``key`` (a family's; default the core's hash), so that a process
    loads it instead of compiling it (0.5-1 s each). Not cached: one made by exec (numba
    caches only functions of a file) or defined outside the core (a variant outside the
    package: its file is not in the core's hash)."""
    _refuse_unnamed(fn)
    disp = _unliteral(numba.njit(forceinline=True, **OPTIONS)(fn))
    path = fn.__code__.co_filename
    if os.path.isfile(path) and os.path.abspath(path).startswith(CORE_DIR + os.sep):
        _on_disk(disp, key or CORE_KEY)
    return disp


def python(fn):
    """The Python function of a compiled one (itself under ``NUMBA_DISABLE_JIT``): for a call
    from Python where compiling it per argument type would cost more than it saves."""
    return getattr(fn, 'py_func', fn)


def helper(fn, *, literals: bool = True):
    """Decorator: a compiled piece of a kernel's loops, compiled once and called (LLVM
    inlines the small ones); inlining these at numba's IR level multiplied compile times
    by ten (each RK4 stage copies the right-hand side).

    ``literals``: numba compiles a helper once per constant value its callers pass (a
    block's row offsets are constants of the closure, typed as literals): that is what lets
    LLVM vectorise the loops over a block's lanes (the offsets of the rows it reads and
    writes known, no alias checks: without them the block loop ran at a quarter of the
    speed), at one compile per distinct set of constants (so RK4's later stages share one
    row set, :mod:`.integrators`). ``literals=False`` types the calls with the constants'
    plain types (int64, bool): one compile per argument types, for code without vector
    loops (a block of one lane, where it runs as fast)."""
    _refuse_unnamed(fn)
    if DISABLED:
        return numba.njit(**OPTIONS)(fn)
    # no wrappers for a call from Python or C: only compiled callers call it (a test's call
    # from Python runs the twin, _linked_only)
    disp = numba.njit(pipeline_class=_LinkedCompiler, no_cpython_wrapper=True,
                      no_cfunc_wrapper=True, **OPTIONS)(fn)
    _linked_only(disp, fn)
    return disp if literals else _unliteral(disp)


class _LinkedLibrary(JITCodeLibrary):
    """A helper's code library: optimised function by function, linked into each caller, and
    never made machine code of its own: no caller runs it (numba links the callee's module
    into the caller's, and an entry's cached object code holds all it calls)."""

    def _optimize_final_module(self):
        """No module passes of its own: each caller's module passes optimise it again once
        linked, so a helper n calls deep went through them n times. Its function passes
        stay: without them the entries ran 1.2-1.3x slower (docs/CHOICES.md)."""

    def _finalize_final_module(self):
        self._finalize_dynamic_globals()
        self._verify_declare_only_symbols()
        self._finalized = True

    def get_pointer_to_function(self, name):
        self._ensure_finalized()
        return 0                # no machine code: the executable numba makes is never run

    @property
    def codegen(self):
        return _EnvlessCodegen(self._codegen)


class _EnvlessCodegen:
    """The code generator as numba's ``get_executable`` sees it for a helper: the helper's
    environment (a global of its machine code) is not set, as there is none."""

    def __init__(self, codegen):
        self._codegen = codegen

    def set_env(self, env_name, env):
        pass

    def __getattr__(self, name):
        return getattr(self._codegen, name)


class _LinkedCompiler(Compiler):
    """numba's compiler with a helper's code library (:class:`_LinkedLibrary`)."""

    def compile_extra(self, func):
        if self.state.library is None:
            self.state.library = _LinkedLibrary(self.state.targetctx.codegen(),
                                                func.__qualname__)
        return super().compile_extra(func)


def _linked_only(disp, fn):
    """``disp`` (a helper) keeps its compiled overloads for its callers only; a call from
    Python (a test) runs a twin of it compiled with machine code, on the first such call."""
    twin = []

    def add_overload(cres):
        disp.overloads[tuple(cres.signature.args)] = cres     # none for Python calls

    def compile_for_args(*args, **kws):
        if not twin:
            twin.append(numba.njit(**OPTIONS)(fn))
        return twin[0]          # numba's dispatcher calls what this returns with the args

    disp.add_overload, disp._compile_for_args = add_overload, compile_for_args


def _unliteral(disp):
    """``disp`` typed at its calls with the plain types of constant arguments (int64, bool),
    not their values: one compile per argument types."""
    if not DISABLED:
        typed = disp.get_call_template

        def get_call_template(args, kws):
            return typed(tuple(types.unliteral(a) for a in args),
                         {k: types.unliteral(v) for k, v in kws.items()})
        disp.get_call_template = get_call_template
    return disp


def entry(fn=None, *, parallel: bool = False, key: str = CORE_KEY):
    """Decorator: a compiled entry point, cached under ``key`` (default: the core's hash); it
    releases the GIL, so serial entries can run side by side in Python threads."""
    def wrap(f):
        _refuse_unnamed(f)
        return _on_disk(numba.njit(parallel=parallel, nogil=True, **OPTIONS)(f), key)
    return wrap(fn) if fn is not None else wrap


def _on_disk(disp, key: str):
    """``disp`` cached under ``key`` (:class:`_KeyedCache`), its compile run holding the
    lock of :func:`_compiled_once`."""
    if not DISABLED:
        fam = getattr(disp.py_func, '_family', None)
        disp._cache = _KeyedCache(disp.py_func, key, fam.mark if fam else '')
        disp.compile = _compiled_once(disp.compile, disp._cache.lock_path)
    return disp


def _compiled_once(compile_, lock_path: str):
    """A cached function's ``compile`` run holding ``lock_path`` (an exclusive ``flock``,
    which the system releases when a process dies): of the processes that share a cache and
    want the function at once, one compiles it and the others wait, then load it from the
    cache (numba's compile looks there first). Taken inside numba's compiler lock
    (re-entrant), so that a thread never holds the file while it waits for numba's lock;
    entries call entries only down the call graph, so two processes never wait for each
    other's files."""
    def compile(sig):
        with global_compiler_lock:
            try:
                fd = os.open(lock_path, os.O_RDWR | os.O_CREAT, 0o644)
            except OSError:         # a cache folder we cannot write: compile unlocked
                return compile_(sig)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX)
                return compile_(sig)
            finally:
                os.close(fd)
    return compile


class Family:
    """The compiled closures of one kernel family (one variant's kernels), named apart.

    numba names a compiled function by its module, qualified name, argument types and a
    counter of the process that compiled it (``build.<locals>.rates_block`` + ``v67``). The
    closures that one template builds for two families share all of that but the counter, and
    two processes' counters coincide: a cached TP kernel and a cached ED kernel then both
    define and call ``rates_block v67``, and once both are loaded into one process the JIT
    links every call to the first definition loaded (issue 19: TP stepped with ED's
    equations). So every closure of a family gets ``__<label>_<digest of key>`` appended to
    its qualified name before it is compiled: a symbol is then unique to the code it holds
    whenever ``key`` is (``Variant.key``: the core's source and the variant module's).
    The decorators mirror the module's: ``fam.equation``, ``fam.helper``, ``fam.entry``;
    ``literals`` is the family's helpers' (:func:`helper`)."""

    def __init__(self, label: str, key: str, literals: bool = True):
        self.key, self.literals = key, literals
        self.mark = digest(key)
        self.suffix = f"__{re.sub(r'[^0-9A-Za-z]', '_', label)}_{self.mark}"

    def name(self, fn):
        """``fn`` renamed into this family (its qualified name carries the suffix)."""
        if not fn.__qualname__.endswith(self.suffix):
            fn.__qualname__ += self.suffix
            fn.__name__ += self.suffix
        fn._family = self
        return fn

    def equation(self, fn):
        return equation(self.name(fn), key=self.key)

    def helper(self, fn):
        return helper(self.name(fn), literals=self.literals)

    def entry(self, fn=None, *, parallel: bool = False):
        def wrap(f):
            return entry(self.name(f), parallel=parallel, key=self.key)
        return wrap(fn) if fn is not None else wrap


class CompileLog(numba.core.event.Listener):
    """Appends one tab-separated line per function numba compiles to ``path``: the wall time
    at its end (s since the epoch), the process id, its compile time (s, including the
    functions it compiled on the way), its nesting depth (0: compiled for a call from Python),
    its qualified name, the process's command and the test it compiled for (pytest's
    ``PYTEST_CURRENT_TEST``, which the processes a test starts inherit; empty outside
    pytest). One write per line to a file opened for appending, so that the processes of a
    run can share one file."""

    def __init__(self, path: str):
        self.path = path
        self._starts = threading.local()
        self.command = ' '.join(os.path.basename(a) for a in sys.argv[:3])[:120]

    def on_start(self, event):
        stack = self._starts.__dict__.setdefault('stack', [])
        stack.append(time.perf_counter())

    def on_end(self, event):
        stack = self._starts.__dict__.setdefault('stack', [])
        if not stack:
            return
        seconds = time.perf_counter() - stack.pop()
        name = getattr(getattr(event.data.get('dispatcher'), 'py_func', None), '__qualname__',
                       '?')
        test = os.environ.get('PYTEST_CURRENT_TEST', '').rsplit(' ', 1)[0]
        line = f'{time.time():.3f}\t{os.getpid()}\t{seconds:.2f}\t{len(stack)}\t{name}\t' \
               f'{self.command}\t{test}\n'
        fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        try:
            os.write(fd, line.encode())
        finally:
            os.close(fd)


if os.environ.get('ARM_SELFORG_COMPILE_LOG') and not DISABLED:
    numba.core.event.register('numba:compile',
                              CompileLog(os.environ['ARM_SELFORG_COMPILE_LOG']))
