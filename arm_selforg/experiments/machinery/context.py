"""What every experiment shares: the run context (output folder, runner, statistics level) and
turning parameter points into tasks and back."""
from __future__ import annotations

import json
import os
from dataclasses import dataclass, field

import numpy as np

from .tasks import mean_sd

SEEDS_PER_TASK = 2
"""Seeds run together in one task (a small ensemble through engine.run_many)."""
REFERENCE_SCHEME = ('euler', 0.01)
"""The paper's scheme (section "Parameters"): the experiments' default."""


def setting_label(method: str, dt: float) -> str:
    """An integration setting as the tables and figures name it, e.g. 'Euler 0.01' (dt in s)."""
    return f'{"RK4" if method == "rk4" else "Euler"} {dt:g}'


@dataclass
class Context:
    """Where outputs go, how tasks run and how much statistics to use.

    ``quick`` selects the reduced statistics; ``scale`` multiplies every step count on top of
    that (1 normally; the tests use a smaller one). ``integrator`` / ``dt``: the scheme of the
    sweeps (Figs. 4-5) when given (``experiments --integrator --dt``); the others keep theirs.
    """

    out: str
    runner: object
    quick: bool = False
    scale: float = 1.0
    notes: dict = field(default_factory=dict)
    integrator: str | None = None
    dt: float | None = None
    configs: tuple = ()
    """Parameter files of more arms for the ``arms`` experiment (``experiments --config``)."""

    @property
    def scheme(self) -> tuple[str, float]:
        """(integrator, dt) of the sweeps: the given ones, else the paper's."""
        return (self.integrator or REFERENCE_SCHEME[0], self.dt or REFERENCE_SCHEME[1])

    def steps(self, full: int, quick: int) -> int:
        return max(500, int(round((quick if self.quick else full) * self.scale)))

    def seeds(self, full: int, quick: int) -> list[int]:
        return list(range(quick if self.quick else full))

    def path(self, name: str) -> str:
        os.makedirs(self.out, exist_ok=True)
        return os.path.join(self.out, name)

    def write_json(self, name: str, data) -> str:
        path = self.path(name)
        with open(path, 'w', encoding='utf-8') as fh:
            json.dump(data, fh, indent=1, default=_jsonable)
        return path

    def write_csv(self, name: str, header: list[str], rows: list[list]) -> str:
        path = self.path(name)
        with open(path, 'w', encoding='utf-8') as fh:
            fh.write(','.join(header) + '\n')
            for row in rows:
                fh.write(','.join(_fmt(v) for v in row) + '\n')
        return path


def _jsonable(v):
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, (np.floating, np.integer)):
        return v.item()
    return str(v)


def _fmt(v) -> str:
    if isinstance(v, float):
        return f'{v:.6g}'
    return str(v)


def point_tasks(params, steps: int, seeds: list[int], options: dict | None = None) -> list[dict]:
    """Tasks for one parameter point: its seeds in groups of SEEDS_PER_TASK."""
    base = params.public()
    base.pop('seed', None)
    out = []
    for k in range(0, len(seeds), SEEDS_PER_TASK):
        out.append({'params': dict(base), 'steps': int(steps),
                    'seeds': [int(s) for s in seeds[k:k + SEEDS_PER_TASK]],
                    'options': dict(options or {})})
    return out


def run_points(ctx: Context, points: list[tuple], desc: str) -> list[list[dict]]:
    """``points``: (params, steps, seeds, options) tuples. Returns each point's per-seed runs."""
    tasks, owner = [], []
    for j, (params, steps, seeds, options) in enumerate(points):
        for t in point_tasks(params, steps, seeds, options):
            tasks.append(t)
            owner.append(j)
    results = ctx.runner.map(tasks, desc)
    runs: list[list[dict]] = [[] for _ in points]
    for j, res in zip(owner, results):
        runs[j].extend(res['runs'])
    return runs


def stat(runs: list[dict], key: str, sub: str | None = None) -> tuple[float, float]:
    """Mean and seed standard deviation of ``key`` (or ``run[sub][key]``) over runs."""
    return mean_sd([(r[sub] if sub else r)[key] for r in runs])


def pm(mean: float, sd: float, digits: int = 3) -> str:
    """'0.439 ± 0.012' (or 'n/a')."""
    if not np.isfinite(mean):
        return 'n/a'
    return f'{mean:.{digits}f} ± {sd:.{digits}f}'
