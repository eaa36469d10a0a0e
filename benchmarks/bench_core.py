#!/usr/bin/env python3
"""Speed of the scientific core (issue 2): prints a table, asserts nothing.

    .venv/bin/python benchmarks/bench_core.py [--quick] [--no-repro]

Rows, all measured in this one run, each the median of several repeats after a warm-up (the
compiled kernels come from numba's cache or are compiled during the warm-up):

* single arm, steps/s, and ensembles of 100 and 10,000 arms, arm-steps/s, on all cores,
  through both loops of :mod:`arm_selforg.core.kernels`: the SIMD block loop (``fast``) and
  the per-arm loop (``reference``); they compute the same bits, and the engine's default
  (``auto``) takes the reference loop for a single arm and the block loop otherwise;
* a plain vectorised-numpy baseline (``numpy_baseline`` below) of 10,000 arms, for the ratio;
* a URDF chain (UR5, Panda; core/arms/chain.py) in an ensemble of 1,000 arms through the
  block loop, against ``numpy_chain`` (the same Euler step of the chain model as plain
  vectorised numpy, ``chain_kinematics.fk_jacobian`` for FK and J) and against the planar
  arm's ensemble of 10,000 (``--no-chains`` skips them: compiling a chain takes minutes);
* the wall time of the paper reproduction: ED, TP, AT, Euler, n = 3, M-PV, 8 seeds x 10^6
  steps each through ``engine.run_many`` (--quick: 10^5 steps), with P_close and P_new.

The machine is shared: compare rows of one run (ratios), re-run when figures look disturbed.
"""
from __future__ import annotations

import argparse
import math
import os
import statistics
import sys
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from arm_selforg.core.config import preset  # noqa: E402
from arm_selforg.core.engine import Ensemble, run_many  # noqa: E402
from arm_selforg.core.kernels import BLOCK  # noqa: E402
from arm_selforg.experiments.paper import PAPER_RESULTS  # noqa: E402


# --- BASELINE: the same Euler step as plain vectorised numpy (arrays over arms) -------------
def wells(d2, s_r: float, k_r: float, um: float):
    """Eq. (3) in numpy for squared hand-object distances d2 (R, n): the gradient weights w
    (dU/dr = U_m sum_i w_i (r - m_i)) and U (J), with the prefix and suffix products."""
    R = d2.shape[0]
    x = np.sqrt(d2) / s_r
    th = np.tanh(x)
    t2 = (k_r * th) ** 2
    pre = np.cumprod(np.concatenate([np.ones((R, 1)), t2[:, :-1]], axis=1), axis=1)
    suf = np.cumprod(np.concatenate([np.ones((R, 1)), t2[:, :0:-1]], axis=1), axis=1)[:, ::-1]
    tc = np.where(x < 1e-4, 1 - x * x / 3, th / np.maximum(x, 1e-300))
    w = 2 * k_r * k_r * (1 - th * th) * tc / (s_r * s_r) * pre * suf
    return w, um * pre[:, -1] * t2[:, -1]


def numpy_baseline(params, steps: int, seed: int = 0) -> float:
    """Plain numpy version of one ED Euler step of Eqs. (1)-(6) plus M-PV objects and the
    Eq. (9) test, vectorised over the arms (not the model's reference; only for the speed
    ratio). Returns arm-steps/s."""
    R = len(params)
    p = params[0]
    n = p.n_targets
    rng = np.random.default_rng(seed)
    l1, l2, s_r, k_r, um = p.l1, p.l2, p.s_R, p.kappa_R, p.U_m
    mu, e_t, tau_f, kv, sv, h = p.mu_U_m / p.U_m, p.E_t, p.tau_f, p.kappa_v, p.s_v, p.dt
    a, b = np.zeros(R), np.full(R, math.pi / 2)
    va, vb, f0 = np.zeros(R), np.zeros(R), np.zeros(R)
    r0 = p.r_area * np.sqrt(rng.random((R, n)))
    phi = 2 * math.pi * rng.random((R, n))
    tx, ty = r0 * np.cos(phi), r0 * np.sin(phi)
    spd, ang = p.v_max * rng.random((R, n)), 2 * math.pi * rng.random((R, n))
    vx, vy, left = spd * np.cos(ang), spd * np.sin(ang), p.t_max * rng.random((R, n))
    close = np.zeros(R, np.int64)
    t0 = time.perf_counter()
    for _ in range(steps):
        sa, ca, sba, cba = np.sin(a), np.cos(a), np.sin(b - a), np.cos(b - a)
        rx, ry = l1 * ca - l2 * cba, l1 * sa + l2 * sba
        dx, dy = rx[:, None] - tx, ry[:, None] - ty
        w, u = wells(dx * dx + dy * dy, s_r, k_r, um)
        gx, gy = (w * dx).sum(1), (w * dy).sum(1)
        j0, j1, j2, j3 = -l1 * sa - l2 * sba, l1 * ca - l2 * cba, l2 * sba, l2 * cba
        f = f0 * np.exp(-mu * u)
        ta, tb = kv * np.tanh(va / sv), kv * np.tanh(vb / sv)
        speed = np.hypot(j0 * ta + j2 * tb, j1 * ta + j3 * tb)
        close += (u < e_t) & (f < 0) & (speed < p.v_tar_max)
        a, b = a + h * ta, b + h * tb
        va, vb = va + h * (f * ta - um * (gx * j0 + gy * j1)), \
            vb + h * (f * tb - um * (gx * j2 + gy * j3))
        f0 = f0 + h * (e_t - u) / tau_f
        tx, ty, left = tx + h * vx, ty + h * vy, left - h
        r = np.hypot(tx, ty)
        out = r > p.r_area
        if out.any():
            nx, ny = tx[out] / r[out], ty[out] / r[out]
            vn = vx[out] * nx + vy[out] * ny
            vx[out] -= 2 * vn * nx
            vy[out] -= 2 * vn * ny
            back = 2 * p.r_area - r[out]
            tx[out], ty[out] = nx * back, ny * back
        new = left <= 0
        if new.any():
            k = int(new.sum())
            spd, ang = p.v_max * rng.random(k), 2 * math.pi * rng.random(k)
            vx[new], vy[new], left[new] = spd * np.cos(ang), spd * np.sin(ang), \
                p.t_max * rng.random(k)
    return R * steps / (time.perf_counter() - t0)


def numpy_chain(params, steps: int) -> float:
    """Plain numpy version of one ED Euler step of the chain model (core/arms/chain.py: Eq. (3)
    over 3D distances, dU/dq = J^T dU/dr, Eq. (5) per joint with the speed bounds and the
    position and floor gates, the reflection off the limits at the step's start), objects
    fixed in place (their motion is the planar baseline's), vectorised over the arms; only for
    the speed ratio. Returns arm-steps/s."""
    from arm_selforg.core.arms.chain import chain_of, disc_points
    from arm_selforg.core.chain_kinematics import fk_jacobian
    R, p = len(params), params[0]
    chain = chain_of(p)
    n = p.n_targets
    m = disc_points(p)[1:1 + n]                         # n points of the disc (fixed)
    lo = np.array([j.lower for j in chain.joints]) + p.joint_margin
    hi = np.array([j.upper for j in chain.joints]) - p.joint_margin
    kap = np.minimum(p.kappa_v, np.array([j.velocity for j in chain.joints]))
    q = np.tile(np.array(p.q0, float), (R, 1))
    v, f0 = np.zeros_like(q), np.zeros(R)
    mu, s_r, k_r, um, h = p.mu_U_m / p.U_m, p.s_R, p.kappa_R, p.U_m, p.dt
    close = np.zeros(R, np.int64)
    t0 = time.perf_counter()
    for _ in range(steps):
        r, J = fk_jacobian(chain, q)                    # (R, 3), (R, 3, N)
        low = (r[:, 2] < p.floor_z + p.floor_margin)[:, None]
        v = np.where(low & (J[:, 2] * v < 0), -v, v)   # reflect: the floor, then the joints
        v = np.where(((v > 0) & (q > hi - p.joint_margin)) |
                     ((v < 0) & (q < lo + p.joint_margin)), -v, v)
        d = r[:, None, :] - m[None]                     # (R, n, 3)
        w, u = wells((d * d).sum(-1), s_r, k_r, um)
        grad = (w[:, :, None] * d).sum(1)               # dU/dr / U_m
        dU = um * np.einsum('rc,rck->rk', grad, J)
        f = f0 * np.exp(-mu * u)
        t = kap * np.tanh(v / p.s_v)
        left = np.where(t > 0, hi - q, q - lo) / p.joint_margin
        dq = t * np.clip(left, 0, 1)
        g = np.clip((r[:, 2] - p.floor_z) / p.floor_margin, 0, 1)[:, None]
        dq = np.where(J[:, 2] * dq < 0, g * dq, dq)
        speed = np.sqrt((np.einsum('rck,rk->rc', J, dq) ** 2).sum(1))
        close += (u < p.E_t) & (f < 0) & (speed < p.v_tar_max)
        q, v = q + h * dq, v + h * (f[:, None] * t - dU)
        f0 = f0 + h * (p.E_t - u) / p.tau_f
    return R * steps / (time.perf_counter() - t0)


def chain_rate(name: str, R: int, steps: int, repeats: int) -> tuple[float, float]:
    """Median arm-steps/s (wall, CPU) of an ensemble of ``R`` arms of a robot preset."""
    from arm_selforg.core.config import command_line
    prm = command_line([os.path.join(ROOT, 'config', f'{name}.yaml')]).params
    ens = Ensemble([prm.replace(seed=s) for s in range(R)], kernel='fast',
                   episode_capacity=100)
    ens.advance(max(1, steps // 10))
    rates, cpu = [], []
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        ens.advance(steps)
        rates.append(R * steps / (time.perf_counter() - t0))
        cpu.append(R * steps / max(time.process_time() - c0, 1e-9))
    return statistics.median(rates), statistics.median(cpu)


# --- measurements ----------------------------------------------------------------------------
def ensemble_rate(R: int, steps: int, repeats: int, kernel: str) -> float:
    """Median arm-steps/s of ``Ensemble.advance(steps)`` over ``repeats`` after a warm-up."""
    ens = Ensemble([preset('ED', seed=s) for s in range(R)], kernel=kernel, episode_capacity=100)
    ens.advance(max(1, steps // 10))                    # warm-up (and compile if not cached)
    rates, cpu = [], []
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        ens.advance(steps)
        rates.append(R * steps / (time.perf_counter() - t0))
        cpu.append(R * steps / max(time.process_time() - c0, 1e-9))
    return statistics.median(rates), statistics.median(cpu)


def stepper_rate(steps: int, repeats: int) -> float:
    """Median steps per CPU-second of ``Stepper.advance`` (the nodes' path: one arm stepped from
    Python, objects given each step), after a warm-up."""
    from arm_selforg.core.stepper import Stepper
    arm = Stepper(preset('ED'))
    z, t = np.zeros(3), np.array([0.3, -0.2, 0.5])
    for _ in range(100):
        arm.advance(z, t, z, z)
    rates = []
    for _ in range(repeats):
        c0 = time.process_time()
        for _ in range(steps):
            arm.advance(z, t, z, z)
        rates.append(steps / max(time.process_time() - c0, 1e-9))
    return statistics.median(rates)


def reproduction(steps: int, seeds: int = 8):
    plist = [preset(v, seed=s) for v in ('ED', 'TP', 'AT') for s in range(seeds)]
    t0 = time.perf_counter()
    res = run_many(plist, steps)
    wall = time.perf_counter() - t0
    out = {}
    for i, v in enumerate(('ED', 'TP', 'AT')):
        chunk = res[i * seeds:(i + 1) * seeds]
        pc = np.array([r.p_close for r in chunk])
        pn = np.array([r.p_new for r in chunk])
        out[v] = (pc.mean(), pc.std(ddof=1), np.nanmean(pn), np.nanstd(pn, ddof=1))
    return wall, len(plist) * steps, out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--quick', action='store_true', help='fewer steps and repeats (~1 min)')
    ap.add_argument('--no-repro', action='store_true', help='skip the reproduction row')
    ap.add_argument('--no-chains', action='store_true', help='skip the UR5 and Panda rows')
    args = ap.parse_args(argv)
    q = args.quick
    reps = 3 if q else 5
    import numba
    print(f'numba {numba.__version__}, {numba.get_num_threads()} threads, '
          f'block {BLOCK} arms, os.cpu_count() = {os.cpu_count()}, '
          f'load average {os.getloadavg()[0]:.1f}')
    rows = []
    cases = [(1, 100_000 if q else 400_000), (100, 5_000 if q else 20_000),
             (10_000, 200 if q else 1_000)]
    fast = {}
    for R, steps in cases:
        fast[R] = ensemble_rate(R, steps, reps, 'fast')
        ref = ensemble_rate(R, max(steps // 4, 10), reps, 'reference')
        label = 'single arm (steps/s)' if R == 1 else f'ensemble {R:>6,} arms'
        rows.append((label, fast[R][0], ref[0], fast[R][1], ref[1]))
    base = statistics.median(numpy_baseline([preset('ED', seed=s) for s in range(10_000)],
                                            20 if q else 50) for _ in range(reps))
    w = max(len(r[0]) for r in rows) + 2
    print(f'\n{"case":<{w}}{"fast kernel":>14}{"reference":>14}{"fast/ref":>10}'
          f'{"fast /CPU-s":>14}{"ref /CPU-s":>14}')
    for label, f, r, fc, rc in rows:
        print(f'{label:<{w}}{f:>14.3g}{r:>14.3g}{f / r:>10.1f}{fc:>14.3g}{rc:>14.3g}')
    print(f'{"numpy baseline, 10,000 arms":<{w}}{base:>14.3g}{"":>14}'
          f'{"fast/np":>6} {fast[10_000][0] / base:.1f}')
    if not args.no_chains:
        planar = fast[10_000][0]
        for name in ('ur5', 'panda'):
            from arm_selforg.core.config import command_line
            prm = command_line([os.path.join(ROOT, 'config', f'{name}.yaml')]).params
            c, cc = chain_rate(name, 1_000, 100 if q else 500, reps)
            npy = statistics.median(numpy_chain([prm] * 1_000, 20 if q else 50)
                                    for _ in range(reps))
            print(f'{name + " ensemble  1,000 arms":<{w}}{c:>14.3g}{"":>14}{"":>10}{cc:>14.3g}'
                  f'   numpy {npy:.3g}: fast/np {c / npy:.1f}, /planar {c / planar:.2f}')
    sr = stepper_rate(5_000 if q else 20_000, reps)
    print(f'{"single arm from Python (Stepper)":<{w}}{"":>14}{"":>14}{"":>10}{sr:>14.3g}'
          f'   ({1e6 / sr:.1f} us per step)')
    print(f'  engine default (kernel="auto"): the reference loop for a single arm '
          f'({rows[0][2]:.3g} steps/s), the fast one for more')
    print('  (arm-steps/s of wall time; /CPU-s: per second of CPU time summed over threads,\n'
          '   which other jobs on the machine do not dilute; target >= 2e7 for a large\n'
          '   ensemble on 2 cores, >= 1e6 for a single arm)')
    if not args.no_repro:
        steps = 100_000 if q else 1_000_000
        wall, total, out = reproduction(steps)
        print(f'\nreproduction: ED, TP, AT x 8 seeds x {steps:,} steps (Euler, n=3, M-PV) via '
              f'run_many: {wall:.1f} s wall, {total / wall:.3g} arm-steps/s')
        for v, (pc, pcs, pn, pns) in out.items():
            ref = PAPER_RESULTS[v]
            print(f'  {v}: P_close {pc:.3f} +- {pcs:.3f} (paper {ref["p_close"]}), '
                  f'P_new {pn:.3f} +- {pns:.3f} (paper {ref["p_new"]})')
    return 0


if __name__ == '__main__':
    sys.exit(main())
