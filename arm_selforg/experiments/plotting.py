"""Matplotlib helpers shared by the experiments (headless Agg backend)."""
from __future__ import annotations

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .tasks import COL, distances  # noqa: E402

RED, GREEN, BLUE, GREY = '#c0392b', '#27ae60', '#2c6fbb', '#7f8c8d'
TARGET_COLOURS = ['#e67e22', '#8e44ad', '#16a085', '#d35400', '#2980b9', '#c0392b',
                  '#7f8c8d', '#27ae60']


def figure(rows: int = 1, cols: int = 1, size=(8, 5), **kw):
    fig, axes = plt.subplots(rows, cols, figsize=size, squeeze=False, **kw)
    return fig, axes


def save(fig, path: str) -> str:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def shade_following(ax, t: np.ndarray, following: np.ndarray, colour='#f1c40f', alpha=0.3):
    """Shade the spans of t where ``following`` (Eq. (9)) holds."""
    f = np.asarray(following) > 0.5
    if not f.any():
        return
    d = np.diff(np.concatenate([[0], f.astype(np.int8), [0]]))
    dt = t[1] - t[0] if len(t) > 1 else 1.0
    for a, b in zip(np.nonzero(d == 1)[0], np.nonzero(d == -1)[0]):
        ax.axvspan(t[a], t[b - 1] + dt, color=colour, alpha=alpha, lw=0)


def plot_f_and_U(ax, trace: np.ndarray, shade: bool = True, legend: bool = True):
    """f (red, left axis) and U (blue, right axis) against t, Eq. (9) phases shaded."""
    t = trace[:, COL['t']]
    if shade:
        shade_following(ax, t, trace[:, COL['following']])
    ax.plot(t, trace[:, COL['f']], color=RED, lw=0.8, label='f')
    ax.axhline(0.0, color='k', lw=0.5)
    ax.set_ylabel('f (1/s)', color=RED)
    ax2 = ax.twinx()
    ax2.plot(t, trace[:, COL['U']], color=BLUE, lw=0.8, label='U')
    ax2.set_ylabel('U (J)', color=BLUE)
    ax.set_xlim(t[0], t[-1])
    if legend:
        h1, l1 = ax.get_legend_handles_labels()
        h2, l2 = ax2.get_legend_handles_labels()
        ax.legend(h1 + h2, l1 + l2, loc='upper right', fontsize=8)
    return ax2


def plot_timeseries(axes, trace: np.ndarray, n: int, shade: bool = True):
    """The four panels of Fig. 3: v_alpha/v_beta, |v_arm|, f and U, R_i."""
    t = trace[:, COL['t']]
    foll = trace[:, COL['following']]
    ax = axes[0]
    if shade:
        shade_following(ax, t, foll)
    ax.plot(t, trace[:, COL['v_alpha']], lw=0.7, label=r'$v_\alpha$')
    ax.plot(t, trace[:, COL['v_beta']], lw=0.7, label=r'$v_\beta$')
    ax.set_ylabel('v (rad/s)')
    ax.legend(loc='upper right', fontsize=8)
    ax = axes[1]
    if shade:
        shade_following(ax, t, foll)
    ax.plot(t, trace[:, COL['v_arm']], color='k', lw=0.7)
    ax.set_ylabel(r'$|v_{arm}|$ (m/s)')
    plot_f_and_U(axes[2], trace, shade=shade)
    ax = axes[3]
    if shade:
        shade_following(ax, t, foll)
    R = distances(trace, n)
    for i in range(n):
        ax.plot(t, R[:, i], lw=0.8, color=TARGET_COLOURS[i % len(TARGET_COLOURS)],
                label=f'$R_{i + 1}$')
    ax.set_ylabel('R_i (m)')
    ax.set_xlabel('t (s)')
    ax.legend(loc='upper right', fontsize=8, ncol=min(n, 4))
    for a in axes:
        a.set_xlim(t[0], t[-1])


def sweep_panel(ax, x, pc, pc_sd, pn, pn_sd, xlabel: str, ref: float | None = None,
                paper_pc: float | None = None, paper_pn: float | None = None):
    """P_close (red circles) and P_new (green triangles) with seed standard deviations."""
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
