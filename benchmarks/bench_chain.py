#!/usr/bin/env python3
"""Speed of a chain's kinematics (issue 21): prints a table, asserts nothing.

    .venv/bin/python benchmarks/bench_chain.py [--n 10000] [--repeats 7]

For UR5, Panda, xArm7, SO-101 and the paper's planar arm (urdf/arm.urdf), all in this one run,
medians of ``--repeats`` after a warm-up (compiling included in the warm-up only):

* compiled: the generated ``kin(q)`` (core/chain_kinematics.py) in a numba loop over n
  configurations in the kernels' SIMD layout (blocks of W = 8 lanes in one flat row, the
  lanes innermost; core/kernels.py), the 3 + 3N outputs stored the same way: the
  kinematics of n arm-steps (checked against numpy to 1e-12 first);
* numpy: ``fk_jacobian`` on the same n configurations (one batch);
* for the planar arm also ``planar.hand`` in the same loop (the engine's kinematics today).

"SIMD" says whether LLVM turned the compiled loop into packed arithmetic on 256/512-bit
registers (ymm/zmm in its assembly). The machine is shared: compare rows of one run (ratios).
"""
from __future__ import annotations

import argparse
import math
import os
import statistics
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from arm_selforg.core.arms import planar as planar_arm  # noqa: E402
from arm_selforg.core.chain_kinematics import compiled_kinematics, fk_jacobian  # noqa: E402
from arm_selforg.core.jit import Family  # noqa: E402
from arm_selforg.core.paths import robot_urdf, urdf_file  # noqa: E402
from arm_selforg.core.urdf import read_chain  # noqa: E402

ROBOTS = [('ur5', 'tool0'), ('panda', 'panda_hand_tcp'), ('xarm7', None),
          ('so101', 'gripper_frame_link'), ('planar', None)]


W = 8
"""Configurations per block: the engine's BLOCK of arms in its SIMD loop (core/kernels.py)."""


def loop_over(fn, n_in: int, n_out: int, family: Family, name: str, packed: bool = True):
    """``loop(B)``: for block b and lane j < W, B[b, (n_in + m) W + j] = output m of
    fn((B[b, j], B[b, W + j], ..., B[b, (n_in - 1) W + j])) (or fn(B[b, j], ...) when not
    ``packed``): the kernels' layout, one flat row per block at compile-time offsets, the
    lanes innermost; compiled as a helper of ``family``."""
    args = ', '.join(f'B[b, {k * W} + j]' for k in range(n_in))
    args = f'({args},)' if packed else args
    stores = '\n'.join(f'            B[b, {(n_in + m) * W} + j] = v[{m}]' for m in range(n_out))
    src = (f'def {name}(B):\n    for b in range(B.shape[0]):\n        for j in range({W}):\n'
           f'            v = fn({args})\n{stores}\n')
    scope = {'fn': fn, '__name__': __name__}
    exec(src, scope)     # noqa: S102 -- a fixed template, the only inputs are two counts
    return family.helper(scope[name])


def blocks(Q, n_out: int) -> np.ndarray:
    """Q (n, N), n a multiple of W, laid out as loop_over's B (outputs zero)."""
    n, N = Q.shape
    B = np.zeros((n // W, (N + n_out) * W))
    B[:, :N * W] = Q.reshape(n // W, W, N).transpose(0, 2, 1).reshape(n // W, N * W)
    return B


def median_rate(call, n: int, repeats: int) -> float:
    """Configurations per second: n / the median wall time of ``call()``."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        call()
        times.append(time.perf_counter() - t0)
    return n / statistics.median(times)


def simd(dispatcher) -> bool:
    """Whether the compiled loop does its arithmetic on packed doubles in 256- or 512-bit
    registers (vmulpd %zmm..., vfmadd...pd %ymm...)."""
    asm = next(iter(dispatcher.inspect_asm().values()))
    return sum(1 for line in asm.splitlines() if line.split() and
               line.split()[0].endswith('pd') and ('%ymm' in line or '%zmm' in line)) > 20


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--n', type=int, default=10000, help='configurations per call')
    ap.add_argument('--repeats', type=int, default=7)
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    rows = []
    for name, tip in ROBOTS:
        chain = read_chain(urdf_file() if name == 'planar' else robot_urdf(name), tip_link=tip)
        fam = Family('bench_chain', chain.key)
        lo = [-math.pi if j.lower is None else j.lower for j in chain.joints]
        hi = [math.pi if j.upper is None else j.upper for j in chain.joints]
        Qb = rng.uniform(lo, hi, (args.n // W * W, chain.n))
        kin = compiled_kinematics(chain, fam)
        B = blocks(Qb, 3 + 3 * chain.n)
        loop = loop_over(kin, chain.n, 3 + 3 * chain.n, fam, 'kin_loop')
        loop(B)
        r, J = fk_jacobian(chain, Qb)
        got = B[:, chain.n * W:].reshape(len(B), 3 + 3 * chain.n, W).transpose(0, 2, 1)
        want = np.concatenate([r, J.transpose(0, 2, 1).reshape(len(Qb), -1)], axis=1)
        assert np.abs(got.reshape(len(Qb), -1) - want).max() < 1e-12     # the same numbers
        compiled = median_rate(lambda: loop(B), len(Qb), args.repeats)
        batch = median_rate(lambda: fk_jacobian(chain, Qb), len(Qb), args.repeats)
        rows.append((name, chain.n, compiled, batch, simd(loop)))
        if name == 'planar':
            AB = np.stack([Qb[:, 0], math.pi - Qb[:, 1], np.ones(len(Qb)), np.ones(len(Qb))],
                          axis=1)
            B2 = blocks(AB, 6)
            hand_loop = loop_over(planar_arm.hand, 4, 6, fam, 'hand_loop', packed=False)
            hand_loop(B2)
            rate = median_rate(lambda: hand_loop(B2), len(Qb), args.repeats)
            rows.append(('planar (planar.hand)', 2, rate, float('nan'), simd(hand_loop)))
    planar = next(r[2] for r in rows if r[0] == 'planar (planar.hand)')
    print(f'kinematics (r and J) of {args.n} configurations, medians of {args.repeats}; '
          'rates in configurations/s')
    print(f'{"arm":26s} {"N":>2s} {"compiled":>10s} {"numpy":>10s} {"x numpy":>8s} '
          f'{"x hand":>7s} SIMD')
    for name, n, c, b, vec in rows:
        print(f'{name:26s} {n:2d} {c:10.3g} {b:10.3g} {c / b:8.1f} {c / planar:7.2f} '
              f'{"yes" if vec else "no"}')


if __name__ == '__main__':
    main()
