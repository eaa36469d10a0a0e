"""Reproduce the paper's figures and numbers: one module per experiment here, run through the
machinery of :mod:`.machinery` (one executor interface for local processes or Dask, a disk
cache, the report), reported in DIR/REPORT.md.

``run_experiments`` is what ``arm_selforg experiments`` calls.
"""
from __future__ import annotations

import importlib
import os
import time

EXPERIMENTS = {
    'table': 'table',
    'distance': 'distance',
    'timeseries': 'timeseries',
    'sweep-global': 'sweep_global',
    'sweep-ed': 'sweep_ed',
    'targets': 'many_targets',
    'fixed': 'fixed',
    'convergence': 'convergence',
    'criterion': 'criterion',
    'residence': 'residence',
    'trap': 'trap',
    'distinguishable': 'distinguishable',
    'plant': 'plant',
    'noise': 'noise',
    'lyapunov': 'lyapunov',
    'order': 'order',
    'arms': 'arms',
}
"""Experiment name -> module in this package, in report order."""


def load(name: str):
    return importlib.import_module(f'{__name__}.{EXPERIMENTS[name]}')


def run_experiments(out: str, names: list[str] | None = None, *, quick: bool = False,
                    scheduler: str | None = None, workers: int | None = None,
                    scale: float = 1.0, progress: bool = True, cache_dir: str | None = None,
                    log=print, integrator: str | None = None, dt: float | None = None,
                    configs=()) -> dict:
    """Run the experiments ``names`` (default: all), write their files and DIR/REPORT.md;
    ``integrator``, ``dt``: the scheme of the sweeps (Figs. 4-5), default the paper's;
    ``configs``: parameter files of more arms for the ``arms`` experiment (a robot preset).

    Returns a summary: per experiment wall time, tasks computed/cached, arm-steps, and totals.
    """
    from .machinery.context import Context
    from .machinery.executor import Cache, Runner, code_version, make_executor
    from .machinery.report import assemble, write_section
    names = list(names or EXPERIMENTS)
    os.makedirs(out, exist_ok=True)
    cache = Cache(cache_dir or os.path.join(out, 'cache'))
    runner = Runner(make_executor(scheduler, workers), cache, progress=progress)
    ctx = Context(out=out, runner=runner, quick=quick, scale=scale, integrator=integrator,
                  configs=tuple(configs),
                  dt=dt)
    summary = {'experiments': {}, 'mode': 'quick' if quick else 'full', 'scale': scale,
               'sweep_scheme': list(ctx.scheme),
               'executor': runner.executor.name, 'workers': runner.executor.workers,
               'code_version': code_version()}
    t_all = time.perf_counter()
    try:
        for name in names:
            mod = load(name)
            before = (runner.computed, runner.cached, runner.arm_steps, runner.runs,
                      runner.runaway)
            runner.codes = set()
            t0 = time.perf_counter()
            md = mod.run(ctx)
            wall = time.perf_counter() - t0
            write_section(out, list(EXPERIMENTS).index(name), name, md)
            info = {'wall_s': wall, 'tasks_computed': runner.computed - before[0],
                    'tasks_cached': runner.cached - before[1],
                    'arm_steps': runner.arm_steps - before[2],
                    'runs': runner.runs - before[3], 'runaway_runs': runner.runaway - before[4],
                    'code': sorted(runner.codes)}
            summary['experiments'][name] = info
            log(f'{name}: {wall:.1f} s, {info["tasks_computed"]} tasks computed, '
                f'{info["tasks_cached"]} from the cache, {info["arm_steps"]:.3g} arm-steps' +
                (f', {info["runaway_runs"]} of {info["runs"]} runs runaway'
                 if info['runaway_runs'] else ''))
    finally:
        runner.close()
    wall = time.perf_counter() - t_all
    summary.update({'wall_s': wall, 'arm_steps': runner.arm_steps,
                    'tasks_computed': runner.computed, 'tasks_cached': runner.cached,
                    'arm_steps_per_s': runner.arm_steps / wall if wall > 0 else 0.0})
    header = [
        f'Mode: **{summary["mode"]}**' + (f' (step scale {scale:g})' if scale != 1 else '') +
        f'; sweeps (Figs. 4-5) with {ctx.scheme[0]} dt = {ctx.scheme[1]:g} s' +
        f'; executor {summary["executor"]} with {summary["workers"]} workers; code version '
        f'`{summary["code_version"]}`.',
        f'This invocation ({", ".join(names)}): wall time {wall:.1f} s, '
        f'{runner.computed} tasks computed and {runner.cached} taken from the cache, '
        f'{runner.arm_steps:.3g} arm-steps computed, '
        f'{summary["arm_steps_per_s"]:.3g} arm-steps/s over the wall time.',
        'Runaway runs (f below the scheme\'s stability limit, `core/stability.py`), per '
        'experiment: ' + '; '.join(f'{n} {i["runaway_runs"]} of {i["runs"]}'
                                   for n, i in summary['experiments'].items()) + '.',
        'Compiled code that ran the tasks (variant and digest of its key, checked per task; '
        'benchmark.json lists it per experiment): ' +
        ', '.join(f'`{c}`' for c in sorted({c for i in summary['experiments'].values()
                                            for c in i['code']})) + '.']
    assemble(out, header)
    import json
    with open(os.path.join(out, 'benchmark.json'), 'w', encoding='utf-8') as fh:
        json.dump(summary, fh, indent=1)
    return summary
