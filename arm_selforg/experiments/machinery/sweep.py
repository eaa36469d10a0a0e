"""One-at-a-time parameter sweeps around the ED reference (used by ``sweep-global`` and
``sweep-ed``): every point is an independent task (a few seeds each)."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from ..paper import PAPER_RESULTS
from ... import figures as pl
from .context import run_points, stat
from .report import table


@dataclass
class Sweep:
    key: str                      # column name in the CSV
    label: str                    # axis label
    values: list                  # swept values
    ref: float                    # reference value (the paper's)
    build: Callable               # value -> Params
    alt: tuple | None = None      # (legend, build) for a second series in the same panel


def run_sweeps(ctx, name: str, sweeps: list[Sweep], title: str) -> tuple[list, list]:
    """Run and plot the sweeps; returns (csv rows, markdown table rows)."""
    steps = ctx.steps(1_000_000, 100_000)
    seeds = ctx.seeds(4, 2)
    points, where = [], []
    for j, sw in enumerate(sweeps):
        for series, build in [('main', sw.build)] + ([('alt', sw.alt[1])] if sw.alt else []):
            for v in sw.values:
                points.append((build(v), steps, seeds, {}))
                where.append((j, series, v))
    runs = run_points(ctx, points, name)
    res: dict = {}
    runaway: dict = {}
    csv = []
    for (j, series, v), rr, (params, *_rest) in zip(where, runs, points):
        pc, pn = stat(rr, 'p_close'), stat(rr, 'p_new')
        res.setdefault((j, series), []).append((v, pc, pn))
        bad = sum(1 for r in rr if r['runaway'])
        if bad:
            runaway.setdefault((j, series), []).append(f'{v:g}: {bad} of {len(rr)}')
        csv.append([sweeps[j].key, series, v, pc[0], pc[1], pn[0], pn[1],
                    stat(rr, 'episodes')[0], len(rr), steps, bad])
    cols = 2
    rows_n = -(-len(sweeps) // cols)
    fig, axes = pl.figure(rows_n, cols, size=(10, 3.6 * rows_n))
    paper = PAPER_RESULTS['ED']
    md_rows = []
    for j, sw in enumerate(sweeps):
        ax = axes[j // cols, j % cols]
        data = res[(j, 'main')]
        x = [d[0] for d in data]
        pl.sweep_panel(ax, x, [d[1][0] for d in data], [d[1][1] for d in data],
                       [d[2][0] for d in data], [d[2][1] for d in data], sw.label, sw.ref,
                       paper['p_close'], paper['p_new'])
        if sw.alt:
            alt = res[(j, 'alt')]
            ax.plot(x, [d[1][0] for d in alt], 'o--', mfc='none', color=pl.RED, ms=5,
                    label=f'$P_{{close}}$, {sw.alt[0]}')
            ax.plot(x, [d[2][0] for d in alt], '^--', mfc='none', color=pl.GREEN, ms=5,
                    label=f'$P_{{new}}$, {sw.alt[0]}')
        ax.legend(fontsize=7, loc='best')
        lo, hi = data[0], data[-1]
        md_rows.append([sw.label, f'{sw.values[0]:g} ... {sw.values[-1]:g} ({len(sw.values)})',
                        f'{sw.ref:g}',
                        f'{lo[1][0]:.2f} → {hi[1][0]:.2f}', f'{lo[2][0]:.2f} → {hi[2][0]:.2f}',
                        f'{max(d[1][1] for d in data):.3f} / {max(d[2][1] for d in data):.3f}',
                        ', '.join(runaway.get((j, 'main'), [])) or 'none'])
        if sw.alt:
            alt = res[(j, 'alt')]
            md_rows.append([f'{sw.label}, {sw.alt[0]}', '(same values)', f'{sw.ref:g}',
                            f'{alt[0][1][0]:.2f} → {alt[-1][1][0]:.2f}',
                            f'{alt[0][2][0]:.2f} → {alt[-1][2][0]:.2f}',
                            f'{max(d[1][1] for d in alt):.3f} / '
                            f'{max(d[2][1] for d in alt):.3f}',
                            ', '.join(runaway.get((j, 'alt'), [])) or 'none'])
    for k in range(len(sweeps), rows_n * cols):
        axes[k // cols, k % cols].axis('off')
    fig.suptitle(f'{title}; {len(seeds)} seeds x {steps:.0e} steps per point, bars: seed s.d.; '
                 'stars: paper at the reference', fontsize=10)
    pl.save(fig, ctx.path(f'{name}.png'))
    ctx.write_csv(f'{name}.csv', ['parameter', 'series', 'value', 'p_close', 'p_close_sd',
                                  'p_new', 'p_new_sd', 'episodes_mean', 'seeds', 'steps',
                                  'runaway_runs'], csv)
    header = ['parameter', 'swept range (points)', 'reference', 'P_close first → last',
              'P_new first → last', 'largest seed s.d. P_close / P_new',
              'runaway runs (value: runs)']
    return csv, [table(header, md_rows), steps, seeds, res]
