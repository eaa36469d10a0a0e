"""``sweep-global``: P_close and P_new against U_m, s_R, kappa_v and s_v, one at a time around
the ED reference U_m = 17, s_R = 1, kappa_v = 2.8, s_v = 1 (Fig. 4)."""
from __future__ import annotations

from ..core.config import preset
from .machinery.sweep import Sweep, run_sweeps

NAME = 'sweep-global'
TITLE = 'Global parameters U_m, s_R, kappa_v, s_v (Fig. 4)'


def sweeps() -> list[Sweep]:
    ref = preset('ED')                       # the references: the ED preset's values
    e_t, mu = ref.E_t, ref.mu_U_m / ref.U_m  # held fixed in absolute terms by the dashed series
    return [
        Sweep('U_m', '$U_m$ (J)', [5.0, 8.0, 11.0, 14.0, 17.0, 20.0, 25.0, 30.0, 40.0], ref.U_m,
              lambda v: preset('ED', U_m=v),
              alt=('E_t, mu fixed', lambda v: preset('ED', U_m=v, E_t_over_U_m=e_t / v,
                                                     mu_U_m=mu * v)), claims=('up', 'down')),
        Sweep('s_R', '$s_R$ (m)', [0.4, 0.6, 0.8, 1.0, 1.2, 1.4, 1.7, 2.0], ref.s_R,
              lambda v: preset('ED', s_R=v), claims=('down', 'up')),
        Sweep('kappa_v', r'$\kappa_v$ (rad/s)', [1.0, 1.5, 2.0, 2.8, 3.5, 4.5, 6.0], ref.kappa_v,
              lambda v: preset('ED', kappa_v=v), claims=('flat', 'flat')),
        Sweep('s_v', '$s_v$ (rad/s)', [0.25, 0.5, 0.75, 1.0, 1.5, 2.0, 3.0, 4.0], ref.s_v,
              lambda v: preset('ED', s_v=v), claims=('flat', 'flat')),
    ]


def run(ctx) -> str:
    sw = sweeps()
    _, (md_table, steps, seeds, res, trend_md) = run_sweeps(ctx, 'sweep-global', sw, 'ED, n = 3')
    um = res[(0, 'main')]
    um_alt = res[(0, 'alt')]
    mono = all(b[1][0] >= a[1][0] - 0.02 for a, b in zip(um, um[1:]))
    mono_alt = all(b[1][0] >= a[1][0] - 0.02 for a, b in zip(um_alt, um_alt[1:]))
    return '\n'.join([
        '## Global parameter sweep (Fig. 4)', '',
        f'ED, n = 3; one parameter changed at a time, {len(seeds)} seeds x {steps:.0e} steps '
        'per point. Files: `sweep-global.png`, `sweep-global.csv`.', '',
        'Swept ranges (ours: the paper\'s axes are not legible in the text we have; we cover '
        'a factor of about 2-3 on either side of each reference value): U_m 5-40 J, s_R '
        '0.4-2 m, kappa_v 1-6 rad/s, s_v 0.25-4 rad/s.', '',
        '**U_m scaling.** Our YAML (like the paper\'s Table 1 and its "E_t = 0.05 U_m") gives '
        'E_t and mu relative to U_m, so `U_m=...` alone scales E_t and mu with it (solid '
        'lines: E_t = 0.05 U_m, mu = 25/U_m). The dashed series keeps E_t = 0.85 J and '
        'mu = 1.47/J fixed, the absolute values of Fig. 5\'s caption. '
        f'Over {um[0][0]:g}-{um[-1][0]:g} J P_close changes by {um[-1][1][0] - um[0][1][0]:+.2f} '
        f'and P_new by {um[-1][2][0] - um[0][2][0]:+.2f} with scaled E_t and mu '
        f'(monotone within 0.02: {"yes" if mono else "no"}), and by '
        f'{um_alt[-1][1][0] - um_alt[0][1][0]:+.2f} / {um_alt[-1][2][0] - um_alt[0][2][0]:+.2f} '
        f'with them fixed (monotone: {"yes" if mono_alt else "no"}). The paper\'s '
        '"P_close increases monotonically with U_m, P_new decreases" describes '
        + ('the fixed series, so its Fig. 4 most likely held E_t and mu fixed.' if
           (um_alt[-1][1][0] - um_alt[0][1][0]) > 0.1 > (um[-1][1][0] - um[0][1][0]) else
           'the series above as shown.'), '',
        md_table, '',
        'Paper (text, no numbers): P_close increases monotonically with U_m while P_new '
        'decreases; a larger s_R decreases P_close "dramatically" while P_new increases; '
        'kappa_v and s_v can be changed considerably without affecting either. Compare the '
        'first -> last columns above and the figure.', '',
        '**Where we disagree**: ' +
        '; '.join(flat_claim(sw[k], res[(k, 'main')], seeds) for k in (2, 3)) + '.'] +
        scheme_part(ctx, trend_md, 'Fig. 4'))


def scheme_part(ctx, trend_md: str, figure: str) -> list[str]:
    """The report's lines on the scheme: which of the paper's trends survive (when the sweeps
    ran with another scheme than the paper's, beside it)."""
    from .machinery.sweep import scheme_label
    here = scheme_label(*ctx.scheme)
    if not trend_md:
        return ['', f'Scheme: {here} (the paper\'s).']
    return ['', f'### {figure}: which trends survive with {here}', '',
            f'The sweeps above and the figure are {here}; the paper\'s scheme (Euler dt = 0.01, '
            'grey in the figure) is run beside it over the same physical time and the same '
            'seeds. A trend is the change from the first to the last swept value with 2 '
            'standard errors of the two points combined (batch means, 20 batches per run; '
            'the seed spread where the batches are shorter than 200 s); "flat" and "moderate" '
            'as in the paragraph above. ✓: the paper\'s trend holds.', '', trend_md]


def flat_claim(sweep, data, seeds) -> str:
    """The paper's "without affecting" tested: the range of the point means against the 95 %
    range of as many means with no effect (:func:`~arm_selforg.stats.
    range_quantile` standard errors; s.e. = the largest seed s.d. / sqrt(seeds))."""
    from ..stats import range_quantile
    q = range_quantile(len(data))
    parts = []
    for j, name in ((1, 'P_close'), (2, 'P_new')):
        means = [d[j][0] for d in data]
        se = max(d[j][1] for d in data) / len(seeds) ** 0.5
        change = max(means) - min(means)
        verdict = 'affected' if change > q * se else 'not affected'
        parts.append(f'{name} {min(means):.2f}-{max(means):.2f} ({verdict}: range {change:.2f} '
                     f'vs {q:.2f} s.e. = {q * se:.3f})')
    return f'{sweep.key} {sweep.values[0]:g}-{sweep.values[-1]:g}: ' + ', '.join(parts)
