"""The figures, one plotter each, for every caller: ``analyze`` (bags), ``animate`` and the
experiments (engine traces). Plotters take plain arrays; headless (Agg backend).

* :func:`timeseries` -- Fig. 3: joint velocities, |v_arm|, f and U, the distances R_i, the
  following phases of Eq. (9) shaded;
* :func:`distance` -- Fig. 2: rho(R_i);
* :func:`f_and_U` -- f and U against time (Figs. 3, 6, 7; ``animate`` draws its own
  growing f and U panels frame by frame, in the colours defined here);
* :func:`sweep_panel` -- Figs. 4-5: P_close and P_new against a parameter;
* :func:`settings_panels` -- P_close and P_new of each variant against the integration
  settings (``convergence``, ``criterion``).
"""
from __future__ import annotations

from dataclasses import dataclass

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

RED, GREEN, BLUE, GREY = '#c0392b', '#27ae60', '#2c6fbb', '#7f8c8d'
SHADE = '#f1c40f'
TARGET_COLOURS = ['#e67e22', '#8e44ad', '#16a085', '#d35400', '#2980b9', '#c0392b',
                  '#7f8c8d', '#27ae60']


def target_colour(i: int) -> str:
    return TARGET_COLOURS[i % len(TARGET_COLOURS)]


def figure(rows: int = 1, cols: int = 1, size=(8, 5), **kw):
    fig, axes = plt.subplots(rows, cols, figsize=size, squeeze=False, **kw)
    return fig, axes


def save(fig, path: str, dpi: int = 110) -> str:
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path


def spans(t: np.ndarray, mask: np.ndarray) -> list[tuple[float, float]]:
    """(start, end) times of the runs of True in ``mask`` (sampled at ``t``)."""
    m = np.asarray(mask) > 0.5
    if not m.any():
        return []
    d = np.diff(np.concatenate([[0], m.astype(np.int8), [0]]))
    dt = t[1] - t[0] if len(t) > 1 else 1.0
    return [(t[a], t[b - 1] + dt) for a, b in zip(np.nonzero(d == 1)[0], np.nonzero(d == -1)[0])]


def shade_following(ax, t: np.ndarray, following: np.ndarray, alpha=0.3):
    """Shade the spans of t where Eq. (9) holds."""
    for a, b in spans(t, following):
        ax.axvspan(a, b, color=SHADE, alpha=alpha, lw=0)


def f_and_U(ax, t, f, U, following=None, E_t: float | None = None, legend: bool = True):
    """f (red, left axis) and U (blue, right axis) against t; returns the right axis."""
    if following is not None:
        shade_following(ax, t, following)
    ax.plot(t, f, color=RED, lw=0.8, label='f')
    ax.axhline(0.0, color='k', lw=0.5)
    ax.set_ylabel('f (1/s)', color=RED)
    ax2 = ax.twinx()
    ax2.plot(t, U, color=BLUE, lw=0.8, label='U')
    if E_t is not None:
        ax2.axhline(E_t, color=GREY, ls='--', lw=0.8, label='$E_t$')
    ax2.set_ylabel('U (J)', color=BLUE)
    if len(t):
        ax.set_xlim(t[0], t[-1])
    if legend:
        h1, l1 = ax.get_legend_handles_labels()
        h2, l2 = ax2.get_legend_handles_labels()
        ax.legend(h1 + h2, l1 + l2, loc='upper right', fontsize=8)
    return ax2


@dataclass
class Series:
    """What Fig. 3 shows, on one time axis t (s)."""

    t: np.ndarray
    v_arm: np.ndarray
    U: np.ndarray
    f: np.ndarray
    following: np.ndarray
    R: np.ndarray                   # (samples, n)
    velocities: tuple | None = None  # (t, [(v, label), ...]) per joint: own time axis
    E_t: float | None = None


def timeseries(s: Series, title: str, path: str) -> str:
    """Fig. 3 as a file: :func:`timeseries_panels` in a figure of its own."""
    fig, axes = figure(4, 1, size=(10, 9), sharex=True)
    timeseries_panels(axes[:, 0], s)
    fig.suptitle(title, fontsize=10)
    return save(fig, path)


def timeseries_panels(axes, s: Series) -> None:
    """Fig. 3's four panels over ``s.t`` in ``axes``, the following phases shaded."""
    for ax in (axes[0], axes[1], axes[3]):
        shade_following(ax, s.t, s.following)
    if s.velocities is not None:
        tv, joints = s.velocities
        for v, label in joints:
            axes[0].plot(tv, v, lw=0.7, label=label)
        axes[0].legend(loc='upper right', fontsize=8, ncol=1 + (len(joints) - 1) // 4)
    axes[0].set_ylabel('rad/s')
    axes[0].set_title('joint angular velocities', fontsize=9, loc='left')
    axes[1].plot(s.t, s.v_arm, color='k', lw=0.7)
    axes[1].set_ylabel(r'$|v_{arm}|$ (m/s)')
    f_and_U(axes[2], s.t, s.f, s.U, s.following, s.E_t)
    n = s.R.shape[1] if s.R.ndim == 2 else 0
    for i in range(n):
        axes[3].plot(s.t, s.R[:, i], lw=0.8, color=target_colour(i), label=f'$R_{i}$')
    axes[3].set_ylabel('$R_i$ (m)')
    axes[3].set_xlabel('t (s)')
    if n:
        axes[3].legend(loc='upper right', fontsize=8, ncol=min(n, 4))
    if len(s.t):
        for ax in axes:
            ax.set_xlim(s.t[0], s.t[-1])


def distance(ax, edges: np.ndarray, densities: list, labels: list, band=None, r_c=None):
    """Fig. 2: rho(R) (1/m) over the bins ``edges``; ``band``: (lo, hi) of the first curve."""
    centres = 0.5 * (edges[1:] + edges[:-1])
    if band is not None:
        ax.fill_between(centres, band[0], band[1], color=BLUE, alpha=0.3, lw=0,
                        label='± seed s.d.')
    for k, (dens, lab) in enumerate(zip(densities, labels)):
        ax.plot(centres, dens, lw=1.2, color=BLUE if k == 0 else target_colour(k), label=lab)
    if r_c is not None:
        ax.axvline(r_c, color=GREY, ls=':', lw=1, label=f'$r_c$ = {r_c:.2f} m')
    ax.set_xlabel('$R_i$ (m)')
    ax.set_ylabel(r'$\rho(R_i)$ (1/m)')
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)


def sweep_panel(ax, x, pc, pc_sd, pn, pn_sd, xlabel: str, ref: float | None = None,
                paper_pc: float | None = None, paper_pn: float | None = None):
    """Figs. 4-5: P_close (red circles) and P_new (green triangles) with error bars."""
    ax.errorbar(x, pc, yerr=pc_sd, fmt='o-', color=RED, ms=5, capsize=2, label='$P_{close}$')
    ax.errorbar(x, pn, yerr=pn_sd, fmt='^-', color=GREEN, ms=5, capsize=2, label='$P_{new}$')
    if ref is not None:
        ax.axvline(ref, color=GREY, ls=':', lw=1)
    if paper_pc is not None and ref is not None:
        ax.plot([ref], [paper_pc], marker='*', color=RED, ms=11, mec='k', ls='none',
                label='paper (reference)')
        ax.plot([ref], [paper_pn], marker='*', color=GREEN, ms=11, mec='k', ls='none')
    ax.set_xlabel(xlabel)
    ax.set_ylim(-0.02, 1.02)
    ax.grid(alpha=0.3)


def settings_panels(variants, labels, draw, title: str, path: str) -> str:
    """P_close (top row) and P_new (bottom row) of each variant (a column) against the
    integration settings ``labels`` (x = 0, 1, ...); ``draw(ax, variant, key)`` plots the
    values of ``key`` ('p_close' or 'p_new'), with labels for the legend of the first panel."""
    fig, axes = figure(2, len(variants), size=(13, 7))
    for j, v in enumerate(variants):
        for row, key in enumerate(('p_close', 'p_new')):
            ax = axes[row, j]
            draw(ax, v, key)
            ax.set_xticks(range(len(labels)), labels, fontsize=7, rotation=20)
            ax.set_title(f'{v}: {"$P_{close}$" if key == "p_close" else "$P_{new}$"}',
                         fontsize=10)
            ax.grid(alpha=0.3)
            if j == 0 and row == 0:
                ax.legend(fontsize=8)
    fig.suptitle(title, fontsize=10)
    return save(fig, path)
