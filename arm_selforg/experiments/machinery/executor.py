"""One executor interface for independent tasks: local processes or a dask.distributed cluster,
with an on-disk cache of finished tasks and a progress bar.

``Runner.map(tasks, desc)`` returns the results of :func:`tasks.compute` in task order. A task
whose result is in the cache is not computed again, so an interrupted sweep resumes where it
stopped. Cache key: SHA-256 of the task (complete parameter dict, steps, seeds, options) and of
the *code version* -- the hash of the sources of ``arm_selforg/core`` (:data:`arm_selforg.core.
jit.CORE_KEY`) and of ``tasks.py`` -- so that a change of the model or of the engine
invalidates old numbers.
"""
from __future__ import annotations

import concurrent.futures as cf
import hashlib
import json
import multiprocessing as mp
import os
import pickle
import sys
import time

from . import tasks as task_module

_CODE_VERSION: str | None = None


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


def task_key(task: dict) -> str:
    """Cache key of a task (includes the code version)."""
    blob = json.dumps({'task': task, 'code': code_version()}, sort_keys=True, default=float)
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

    def submit_all(self, tasks: list[dict]):
        """Yield (index, result) as tasks finish."""
        pool = self._get_pool()
        futs = {pool.submit(task_module.compute, t): i for i, t in enumerate(tasks)}
        try:
            for fut in cf.as_completed(futs):
                yield futs[fut], fut.result()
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

    def submit_all(self, tasks: list[dict]):
        from distributed import as_completed
        futs = [self.client.submit(task_module.compute, t, pure=False) for t in tasks]
        index = {f.key: i for i, f in enumerate(futs)}
        try:
            for fut in as_completed(futs):
                yield index[fut.key], fut.result()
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
        self.busy_s = 0.0          # wall time spent waiting for computed tasks

    def map(self, tasks: list[dict], desc: str = 'tasks') -> list[dict]:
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
        try:
            for j, res in self.executor.submit_all([tasks[i] for i in todo]):
                i = todo[j]
                self.cache.put(keys[i], res)
                results[i] = res
                self.computed += 1
                self.arm_steps += int(res['arm_steps'])
                if bar is not None:
                    bar.update(1)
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


def make_executor(scheduler: str | None, workers: int | None):
    """A DaskExecutor for ``scheduler``, else a LocalExecutor on ``workers`` (all cores)."""
    if scheduler:
        return DaskExecutor(scheduler, workers)
    return LocalExecutor(workers)
