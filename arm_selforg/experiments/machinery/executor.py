"""One executor interface for independent tasks: local processes or a dask.distributed cluster,
with an on-disk cache of finished tasks and a progress bar.

``Runner.map(tasks, desc)`` returns the results of :func:`tasks.compute` in task order. A task
whose result is in the cache is not computed again, so an interrupted sweep resumes where it
stopped. Tasks that can share an ensemble (:func:`tasks.pack_key`) are sent together, up to
:data:`PACK_ARMS` arms (one SIMD block), so that 2-seed tasks fill the engine's lanes; an arm's
numbers do not depend on its neighbours, so packing changes only the speed. The first pack of
each compiled-code family goes first and the family's other packs once it is done
(:func:`compile_order`), so that a cold numba cache compiles each family once, not once in
every worker that picks one of its packs up at the same time.

Cache key: SHA-256 of the task (complete parameter dict, steps, seeds, options), of the *code
version* -- the hash of the sources of ``arm_selforg/core`` (:data:`arm_selforg.core.jit.
CORE_KEY`) and of ``tasks.py`` -- and of the variant's module (a variant outside the package
has its own source) and of the arm kind (its key: for a chain, the URDF's content), so that a
change of the model, the engine or the robot invalidates old numbers.
"""
from __future__ import annotations

import concurrent.futures as cf
import glob
import hashlib
import json
import multiprocessing as mp
import os
import pickle
import sys
import time

from . import tasks as task_module

_CODE_VERSION: str | None = None

PACK_ARMS = 8
"""Most arms per packed unit of work: one block of the ensemble engine (core.kernels.BLOCK)."""


class ExecutorError(RuntimeError):
    """The executor cannot run the tasks (e.g. no scheduler at the address)."""


def code_version() -> str:
    """Hash of the model/engine sources and of the task function (first 16 hex digits)."""
    global _CODE_VERSION
    if _CODE_VERSION is None:
        from ...core.jit import CORE_KEY, source_hash
        tasks = source_hash([os.path.join(os.path.dirname(os.path.abspath(__file__)),
                                          'tasks.py')])
        _CODE_VERSION = hashlib.sha256((CORE_KEY + tasks).encode()).hexdigest()[:16]
    return _CODE_VERSION


def plant_version() -> str:
    """Hash of what a ``plant`` task depends on beyond the core: arm_selforg/plant, the joint
    conventions (graph/topics.py, graph/joints.py), the URDFs and the MuJoCo version."""
    import mujoco

    from ...core.jit import source_hash
    from ...plant.mujoco_arm import default_urdf
    pkg = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    files = [os.path.join(pkg, 'plant', f) for f in sorted(os.listdir(os.path.join(pkg, 'plant')))
             if f.endswith('.py')] + [os.path.join(pkg, 'graph', f) for f in (
                 'topics.py', 'joints.py')] + [default_urdf()] + sorted(glob.glob(os.path.join(
                     os.path.dirname(default_urdf()), 'robots', '*.urdf')))
    return source_hash(files) + '-' + mujoco.__version__


def expected_code(task: dict) -> str:
    """The name of the compiled code that must run ``task`` (its variant's on its arm,
    kernels.code_name)."""
    from ...core.kernels import code_name
    from ...core.variants import load
    return code_name(load(task['params']['variant']), task_module.task_arm(task))


def task_key(task: dict) -> str:
    """Cache key of a task (includes the code version and the arm's key)."""
    from ...core.variants import load
    key = {'task': task, 'code': code_version(), 'variant': load(task['params']['variant']).key,
           'arm': task_module.task_arm(task).key}
    if task.get('options', {}).get('plant'):
        key['plant'] = plant_version()
    blob = json.dumps(key, sort_keys=True, default=float)
    return hashlib.sha256(blob.encode()).hexdigest()[:32]


class Cache:
    """Finished task results as one pickle file per key under ``folder``."""

    def __init__(self, folder: str | None):
        self.folder = folder
        if folder:
            os.makedirs(folder, exist_ok=True)

    def _path(self, key: str) -> str:
        return os.path.join(self.folder, key[:2], key + '.pkl')

    def get(self, key: str):
        if not self.folder:
            return None
        try:
            with open(self._path(key), 'rb') as fh:
                return pickle.load(fh)
        except (FileNotFoundError, EOFError, pickle.UnpicklingError):
            return None

    def put(self, key: str, value) -> None:
        if not self.folder:
            return
        path = self._path(key)
        os.makedirs(os.path.dirname(path), exist_ok=True)
        tmp = f'{path}.{os.getpid()}.tmp'
        with open(tmp, 'wb') as fh:
            pickle.dump(value, fh, protocol=pickle.HIGHEST_PROTOCOL)
        os.replace(tmp, path)       # atomic: an interrupted write leaves no broken entry


def _init_worker() -> None:
    """Local worker: one numba thread (the pool itself uses the cores)."""
    import numba
    numba.set_num_threads(1)


class LocalExecutor:
    """Tasks on local worker processes (ProcessPoolExecutor, ``workers`` processes)."""

    name = 'local'

    def __init__(self, workers: int | None = None):
        self.workers = max(1, int(workers or os.cpu_count() or 1))
        self._pool = None

    def _get_pool(self):
        if self._pool is None:
            self._pool = cf.ProcessPoolExecutor(self.workers, mp_context=mp.get_context('spawn'),
                                                initializer=_init_worker)
        return self._pool

    def submit_all(self, packs: list[list[dict]], after: dict[int, list[int]] | None = None):
        """Yield (index, results) as packs of tasks finish (:func:`tasks.compute_pack`); the
        packs ``after[i]`` are sent once pack i is done (:func:`compile_order`)."""
        pool = self._get_pool()
        after = after or {}
        futs: dict = {}

        def send(i):
            fut = pool.submit(task_module.compute_pack, packs[i])
            futs[fut] = i
            return fut
        pending = {send(i) for i in first_sent(len(packs), after)}
        try:
            while pending:
                done, pending = cf.wait(pending, return_when=cf.FIRST_COMPLETED)
                for fut in done:
                    i, res = futs[fut], fut.result()
                    pending |= {send(j) for j in after.get(i, ())}
                    yield i, res
        except BaseException:
            for fut in futs:
                fut.cancel()
            raise

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None


class DaskExecutor:
    """Tasks on a dask.distributed cluster reached at ``address`` (tcp://host:port)."""

    name = 'dask'

    def __init__(self, address: str, workers: int | None = None):
        from distributed import Client
        self.address = address
        try:
            self.client = Client(address, timeout='20s')
        except (OSError, TimeoutError, ValueError) as exc:   # ValueError: malformed address
            raise ExecutorError(f'--scheduler {address}: cannot connect ({exc})') from None
        self.workers = workers or max(1, sum(self.client.nthreads().values()))

    def submit_all(self, packs: list[list[dict]], after: dict[int, list[int]] | None = None):
        """As :meth:`LocalExecutor.submit_all`, on the cluster."""
        from distributed import as_completed
        after = after or {}
        futs, index = [], {}

        def send(i):
            fut = self.client.submit(task_module.compute_pack, packs[i], pure=False)
            futs.append(fut)
            index[fut.key] = i
            return fut
        done = as_completed([send(i) for i in first_sent(len(packs), after)])
        try:
            for fut in done:
                i, res = index[fut.key], fut.result()
                for j in after.get(i, ()):
                    done.add(send(j))
                yield i, res
        except BaseException:
            self.client.cancel(futs)
            raise

    def close(self) -> None:
        self.client.close()


class Runner:
    """Runs lists of tasks through an executor and a cache; counts what it computed."""

    def __init__(self, executor, cache: Cache, progress: bool = True):
        self.executor = executor
        self.cache = cache
        self.progress = progress
        self.computed = 0          # tasks computed (not from the cache)
        self.cached = 0            # tasks taken from the cache
        self.arm_steps = 0         # arm-steps computed
        self.runs = 0              # runs returned (computed or cached)
        self.runaway = 0           # of those, runs flagged runaway (core.stability)
        self.busy_s = 0.0          # wall time spent waiting for computed tasks
        self.codes: set[str] = set()   # the compiled code of every result returned

    def map(self, tasks: list[dict], desc: str = 'tasks') -> list[dict]:
        out = self._map(tasks, desc)
        for task, res in zip(tasks, out):
            if res.get('code') != [expected_code(task)]:
                raise ExecutorError(f"a task of variant {task['params']['variant']} was "
                                    f"computed by code {res.get('code')}, not "
                                    f"{expected_code(task)} (arm_selforg cache --check)")
            self.codes.update(res['code'])
            self.runs += len(res['runs'])
            self.runaway += sum(1 for r in res['runs'] if r.get('runaway'))
        return out

    def _map(self, tasks: list[dict], desc: str) -> list[dict]:
        keys = [task_key(t) for t in tasks]
        results: list = [self.cache.get(k) for k in keys]
        first: dict[str, int] = {}          # equal tasks (same key) are computed once
        for i, k in enumerate(keys):
            first.setdefault(k, i)
        todo = [i for i, r in enumerate(results) if r is None and first[keys[i]] == i]
        self.cached += sum(1 for r in results if r is not None)
        if not todo:
            return self._fill_duplicates(keys, results, first)
        bar = None
        if self.progress:
            from tqdm import tqdm
            bar = tqdm(total=len(set(keys)), initial=len(set(keys)) - len(todo), desc=desc,
                       unit='point', file=sys.stderr, dynamic_ncols=True,
                       bar_format='{desc}: {n_fmt}/{total_fmt} points |{bar}| '
                                  '[{elapsed}<{remaining}]')
        t0 = time.perf_counter()
        packs = pack([tasks[i] for i in todo])
        jobs = [[tasks[todo[i]] for i in p] for p in packs]
        try:
            for j, res_list in self.executor.submit_all(jobs, compile_order(jobs)):
                for i, res in zip(packs[j], res_list):
                    i = todo[i]
                    self.cache.put(keys[i], res)
                    results[i] = res
                    self.computed += 1
                    self.arm_steps += int(res['arm_steps'])
                if bar is not None:
                    bar.update(len(packs[j]))
        finally:
            self.busy_s += time.perf_counter() - t0
            if bar is not None:
                bar.close()
        return self._fill_duplicates(keys, results, first)

    @staticmethod
    def _fill_duplicates(keys, results, first):
        return [r if r is not None else results[first[k]] for k, r in zip(keys, results)]

    def close(self) -> None:
        self.executor.close()


def pack(tasks: list[dict], arms: int = PACK_ARMS) -> list[list[int]]:
    """Indices of ``tasks`` in packs: tasks of one :func:`tasks.pack_key`, in order, up to
    ``arms`` seeds together (a task with more seeds is a pack of its own)."""
    groups: dict[str, list[list[int]]] = {}
    for i, t in enumerate(tasks):
        if t.get('options', {}).get('plant'):       # no ensemble: a pack of its own
            groups[f'plant {i}'] = [[i]]
            continue
        packs = groups.setdefault(task_module.pack_key(t), [[]])
        size = sum(len(tasks[j]['seeds']) for j in packs[-1])
        if packs[-1] and size + len(t['seeds']) > arms:
            packs.append([])
        packs[-1].append(i)
    return [p for packs in groups.values() for p in packs]


def compile_order(packs: list[list[dict]]) -> dict[int, list[int]]:
    """{index of the first pack of each compiled-code family (:func:`expected_code`): the
    indices of the family's other packs}. An executor sends those once the first is done: it
    compiles the family's kernels into numba's cache and the others load them. Sent all at
    once, every worker that took one of a family's packs compiled the same kernels at the same
    time (the ``arms`` experiment's 9 families, each on both workers of this 2-core machine).
    With a warm cache the cost is idle workers while every queued pack waits for a first one
    still running: at most one pack's time, and only with fewer families than workers or at
    the end of the first packs."""
    first: dict[str, int] = {}
    after: dict[int, list[int]] = {}
    for i, p in enumerate(packs):
        lead = first.setdefault(expected_code(p[0]), i)
        if lead != i:
            after.setdefault(lead, []).append(i)
    return after


def first_sent(n: int, after: dict[int, list[int]] | None) -> list[int]:
    """The packs of ``n`` that are not waiting for another (:func:`compile_order`)."""
    held = {j for js in (after or {}).values() for j in js}
    return [i for i in range(n) if i not in held]


def make_executor(scheduler: str | None, workers: int | None):
    """A DaskExecutor for ``scheduler``, else a LocalExecutor on ``workers`` (all cores)."""
    if scheduler:
        return DaskExecutor(scheduler, workers)
    return LocalExecutor(workers)
