"""``sweep-ed``: P_close and P_new against E_t, mu and tau_f of Eq. (6), and against the number
of objects n = 1..8 with s_R = sqrt(3/n) L/2 (Fig. 5)."""
from __future__ import annotations

from ..core.config import preset
from .machinery.sweep import Sweep, run_sweeps
from .sweep_global import scheme_part

NAME = 'sweep-ed'
TITLE = 'ED parameters E_t, mu, tau_f and the number of objects (Fig. 5)'


def sweeps() -> list[Sweep]:
    ref = preset('ED')                       # the references: the ED preset's values
    return [
        Sweep('E_t', '$E_t / U_m$', [0.01, 0.02, 0.03, 0.05, 0.07, 0.1, 0.15, 0.2],
              ref.E_t_over_U_m, lambda v: preset('ED', E_t_over_U_m=v),
              claims=('moderate', 'moderate')),
        Sweep('mu', r'$\mu U_m$', [5.0, 10.0, 15.0, 20.0, 25.0, 30.0, 40.0, 50.0], ref.mu_U_m,
              lambda v: preset('ED', mu_U_m=v),
              claims=('moderate', 'moderate')),
        Sweep('tau_f', r'$\tau_f$ (s)', [0.3, 0.6, 0.9, 1.2, 1.8, 2.4, 3.6, 5.0], ref.tau_f,
              lambda v: preset('ED', tau_f=v),
              claims=('moderate', 'moderate')),
        Sweep('n', 'n (objects), $s_R = \\sqrt{3/n}\\,L/2$', [1, 2, 3, 4, 5, 6, 7, 8],
              ref.n_targets, lambda v: preset('ED', n_targets=int(v)), claims=('flat', 'up')),
    ]


def run(ctx) -> str:
    sw = sweeps()
    _, (md_table, steps, seeds, res, trend_md) = run_sweeps(ctx, 'sweep-ed', sw, 'ED')
    n_data = res[(3, 'main')]
    p_new_n1 = n_data[0][2][0]
    return '\n'.join([
        '## ED parameter and object-number sweep (Fig. 5)', '',
        f'ED, n = 3 unless n is swept; {len(seeds)} seeds x {steps:.0e} steps per point. '
        'Files: `sweep-ed.png`, `sweep-ed.csv`.', '',
        'Swept ranges (ours, around the caption\'s references E_t = 0.05 U_m = 0.85, '
        'mu = 25/U_m = 1.47, tau_f = 1.2): E_t/U_m 0.01-0.2, mu U_m 5-50, tau_f 0.3-5 s, '
        'n = 1..8 with s_R = sqrt(3/n) L/2 (and E_t, mu at their references).', '',
        md_table, '',
        'Paper: the dependence on E_t, mu and tau_f is "moderate"; P_close stays flat in n; '
        f'P_new vanishes for n = 1 "as it must" (ours: {p_new_n1:.3f}) and becomes substantial '
        'for large n.', '',
        '**Where we disagree** ("moderate" read as less than a factor 1.5 between the '
        'smallest and the largest mean over the range): ' + '; '.join(
            spread_text(sw[k], res[(k, 'main')]) for k in range(3)) + '. Runaway points '
        '(table) are included in these means.'] + scheme_part(ctx, trend_md, 'Fig. 5'))


def spread_text(sweep, data) -> str:
    """The largest / smallest mean of P_close and P_new over a sweep."""
    out = []
    for j, name in ((1, 'P_close'), (2, 'P_new')):
        means = [d[j][0] for d in data]
        ratio = max(means) / min(means) if min(means) > 0 else float('inf')
        out.append(f'{name} {min(means):.2f}-{max(means):.2f} (x{ratio:.1f}, '
                   f'{"moderate" if ratio < 1.5 else "not moderate"})')
    name = sweep.label.replace('$', '').replace('\\', '')      # plain text of the axis label
    return f'{name} {sweep.values[0]:g}-{sweep.values[-1]:g}: ' + ', '.join(out)
