"""``distance``: rho(R_i), the time-averaged distribution of the distance between the hand and
an object, for ED, TP, AT (Fig. 2; n = 3, v_max = 0.1)."""
from __future__ import annotations

import numpy as np

from .. import figures as pl
from .machinery.context import run_points
from .machinery.report import table
from .table import paper_points
from .machinery.tasks import close_radius

NAME = 'distance'
TITLE = 'rho(R_i) for ED, TP, AT (Fig. 2)'


def run(ctx) -> str:
    points = paper_points(ctx)           # the very tasks of ``table`` (cached once)
    runs = run_points(ctx, points, 'distance')
    fig, axes = pl.figure(3, 1, size=(7, 8), sharex=True)
    rows, data = [], {}
    for k, ((params, steps, seeds, _), rr) in enumerate(zip(points, runs)):
        edges = np.asarray(rr[0]['hist_edges'])
        width = np.diff(edges)
        centres = 0.5 * (edges[1:] + edges[:-1])
        dens = np.array([np.asarray(r['hist']) / (np.sum(r['hist']) * width) for r in rr])
        mean, sd = dens.mean(axis=0), dens.std(axis=0, ddof=1) if len(dens) > 1 else 0 * dens[0]
        ax = axes[k, 0]
        ax.fill_between(centres, mean - sd, mean + sd, color=pl.BLUE, alpha=0.3, lw=0,
                        label='± seed s.d.')
        ax.plot(centres, mean, color=pl.BLUE, lw=1.2, label=r'$\rho(R_i)$')
        rc = close_radius(params)
        ax.axvline(rc, color=pl.GREY, ls=':', lw=1, label=f'$r_c$ = {rc:.2f} m')
        ax.set_ylabel(r'$\rho(R_i)$ (1/m)')
        ax.set_title(f'{params.variant}', loc='left', fontsize=10)
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
        near = [float(np.sum((np.asarray(r['hist']) / np.sum(r['hist']))[centres < rc]))
                for r in rr]
        peak = centres[np.argmax(mean[centres < 0.5])] if np.any(centres < 0.5) else float('nan')
        # the far part: mean distance of the samples beyond r_c
        far = mean * (centres >= rc)
        far_mean = float(np.sum(far * centres * width) / np.sum(far * width))
        rows.append([params.variant, f'{np.mean(near):.3f} ± {np.std(near, ddof=1):.3f}',
                     f'{peak:.3f}', f'{far_mean:.2f}'])
        data[params.variant] = {'edges': edges, 'density_mean': mean, 'density_sd': sd,
                                'weight_below_rc': near, 'seeds': seeds, 'steps': steps}
    axes[-1, 0].set_xlabel('$R_i$ (m)')
    fig.suptitle('Distance statistics (Fig. 2): n = 3, M-PV, v_max = 0.1 m/s')
    pl.save(fig, ctx.path('distance.png'))
    ctx.write_json('distance.json', data)
    return '\n'.join([
        '## Distance statistics rho(R_i) (Fig. 2)', '',
        f'Histogram of all R_i over every step, {len(points[0][2])} seeds x '
        f'{points[0][1]:.0e} steps per variant (the runs of `table`); band: seed standard '
        f'deviation. r_c = s_R artanh(sqrt(E_t/U_m) / kappa_R) = {close_radius(points[0][0]):.2f} '
        'm is where a lone well reaches E_t. '
        'Files: `distance.png`, `distance.json`.', '',
        table(['variant', 'weight of rho below r_c', 'near peak at R (m)',
               'mean R beyond r_c (m)'], rows), '',
        'The paper shows the figure only, no numbers. As in its Fig. 2 the distribution splits '
        'into a sharp peak at small R_i (the following phase, the hand on its object) and a '
        'broad part of medium to large distances (the exploration and the other objects); TP, '
        'with the largest P_close, has the largest near weight. The near weight is about '
        'P_close / n plus the close passes that Eq. (9) does not count.'])
