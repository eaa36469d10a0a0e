#!/usr/bin/env python3
"""What one compiled family for ED, TP and AT would cost (issue 24, goal 5): figures, no test.

    .venv/bin/python benchmarks/bench_variant_switch.py [--rounds 2] [--ur5] [--arms 10000]

A fresh clone's test run spends about half its CPU compiling, one family per variant and arm
kind (core/kernels.py). This measures the alternative before anyone builds it: a variant
module written outside the package (:data:`SWITCH`, the plugin interface of
core/variants) whose equations are ED's Eq. (6), TP's Eq. (7) and AT's Eq. (8), picked at run
time by a parameter ``which`` (0, 1, 2), its state the longer of theirs (two rows; ED and AT
leave the second at rest). Prints

* the CPU time (s) to compile one family's loop into an empty cache, each in a process of its
  own, the four variants in turn for ``--rounds`` rounds (the order rotated each round): the
  block loop of 8 lanes (``fast_serial``) and the per-arm loop (``reference``) on the planar
  arm, and with ``--ur5`` the block loop on the UR5;
* whether the switch gives each variant's bits: the arms' state, the variant's own state
  (the switch's first rows), the run statistics, the per-object counts and the episodes
  after 2,000 steps of 16 arms (seeds 0-15, both loops);
* the speed of both on ``--arms`` arms (arm-steps/s, medians of 5 x 200 steps, the two run
  alternately in one process).
"""
from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import textwrap
import time

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
VARIANTS = ('ED', 'TP', 'AT')

SWITCH = textwrap.dedent('''
    """SW: ED (Eq. 6), TP (Eq. 7) or AT (Eq. 8), picked at run time by ``which``."""
    from arm_selforg.core.jit import equation
    from arm_selforg.core.mathfn import exp
    from arm_selforg.core.params import MU_U_M, TIME_CONSTANT, Spec, mu

    NAME = 'SW'
    STATE = (('s_a', '', 'ED f0, TP f, AT U_theta'), ('s_b', 'J', 'TP U_T'))
    PARAMETERS = (
        MU_U_M,
        Spec('which', '', '0 ED, 1 TP, 2 AT', 'bench', lo=0.0, hi=2.0),
        Spec('tau_f', 's', 'ED, TP', 'Table 1', **TIME_CONSTANT),
        Spec('tau_T', 's', 'TP', 'Table 1', **TIME_CONSTANT),
        Spec('tau_theta', 's', 'AT', 'Table 1', **TIME_CONSTANT),
        Spec('f_0', '1/(J s)', 'AT', 'Table 1', lo=-1e3, hi=1e3),
    )
    DERIVED = ('mu',)
    derived = mu


    def initial_state(params):
        return ((0.0, 0.0), (0.0, params.U_m), (params.E_t, 0.0))[int(params.which)]


    @equation
    def dissipation(s, U, p):
        if p.which < 0.5:
            return s[0] * exp(-p.mu * U)
        if p.which < 1.5:
            return s[0]
        return p.f_0 * (s[0] - U) * exp(-p.mu * U)


    @equation
    def rates(s, U, p):
        if p.which < 0.5:
            return ((p.E_t - U) / p.tau_f, 0.0)
        if p.which < 1.5:
            return ((p.E_t - s[1]) / p.tau_f, (U - s[1]) / p.tau_T)
        return ((p.E_t - U) / p.tau_theta, 0.0)
''')

NAMES = ('kappa_v', 's_v', 'mu_U_m', 'tau_f', 'tau_T', 'tau_theta', 'f_0')
"""The parameters the switch takes from the built-in variants' presets (config/*.yaml)."""


def preset_text() -> str:
    """The switch's preset, ``sw_variant.yaml``: the built-in presets' values (TP's where two
    share a name), ``which`` TP's index; no number written here twice."""
    from arm_selforg.core import config
    values = {}
    for v in ('ED', 'AT', 'TP'):
        own = config.preset(v)
        values.update({k: getattr(own, k) for k in NAMES if hasattr(own, k)})
    values['which'] = float(VARIANTS.index('TP'))
    rows = ''.join(f'    {k}: {float(x)!r}\n' for k, x in values.items())
    return '/**:\n  ros__parameters:\n    variant: sw_variant\n' + rows


COMPILE = '''
import os, sys, tempfile, time
os.environ['NUMBA_CACHE_DIR'] = tempfile.mkdtemp()
from arm_selforg.core import config
from arm_selforg.core.engine import Ensemble
from arm_selforg.core.paths import robot_preset
variant, loop, arm = sys.argv[1:4]
files = [robot_preset(arm)] if arm != 'planar' else []
prm = config.command_line(files, variant=variant).params
t0 = time.process_time()
Ensemble([prm.replace(seed=s) for s in range(8 if loop == 'fast' else 1)],
         kernel=loop).advance(20)
print(time.process_time() - t0)
'''


def switch_params(variant: str, folder: str):
    """``variant``'s preset on the planar arm, and the switch standing for it: the same values,
    ``which`` its index."""
    from arm_selforg.core import config
    own = config.preset(variant)
    values = {k: getattr(own, k) for k in NAMES if hasattr(own, k)}
    values['which'] = float(VARIANTS.index(variant))
    sw = config.resolve([config.file_layer(os.path.join(folder, 'sw_variant.yaml')),
                         config.Layer('the variant\'s values', values)]).params
    return own, sw


def compile_cpu(env, variant: str, loop: str, arm: str) -> float:
    out = subprocess.run([sys.executable, '-c', COMPILE, variant, loop, arm], env=env,
                         capture_output=True, text=True, check=True, timeout=900)
    return float(out.stdout.strip().splitlines()[-1])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--rounds', type=int, default=2, help='compile rounds (default 2)')
    ap.add_argument('--no-compile', action='store_true', help='only the bits and the speed')
    ap.add_argument('--ur5', action='store_true', help='also the UR5 block loop (slow)')
    ap.add_argument('--arms', type=int, default=10_000, help='arms of the speed rows')
    args = ap.parse_args()
    folder = tempfile.mkdtemp(prefix='bench_switch.')
    with open(os.path.join(folder, 'sw_variant.py'), 'w') as fh:
        fh.write(SWITCH)
    with open(os.path.join(folder, 'sw_variant.yaml'), 'w') as fh:
        fh.write(preset_text())
    sys.path.insert(0, folder)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        [folder, REPO] + [p for p in os.environ.get('PYTHONPATH', '').split(os.pathsep) if p]))
    print(f'machine: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f}')

    cases = [('fast', 'planar'), ('reference', 'planar')]
    if args.ur5:
        cases.append(('fast', 'ur5'))
    names = VARIANTS + ('sw_variant',)
    for loop, arm in ([] if args.no_compile else cases):
        cpu = {v: [] for v in names}
        for r in range(args.rounds):
            for v in names[r % 4:] + names[:r % 4]:
                cpu[v].append(compile_cpu(env, v, loop, arm))
        med = {v: statistics.median(c) for v, c in cpu.items()}
        three = sum(med[v] for v in VARIANTS)
        row = ', '.join(f'{v} {med[v]:.1f}' for v in VARIANTS)
        print(f'[compile {loop} {arm}] CPU s, median of {args.rounds}: {row} (sum {three:.1f}); '
              f'the switch {med["sw_variant"]:.1f} ({med["sw_variant"] / three:.2f} of the sum, '
              f'{med["sw_variant"] / (three / 3):.2f} of one)', flush=True)

    import numpy as np
    from arm_selforg.core.engine import Ensemble
    for v in VARIANTS:
        own, sw = switch_params(v, folder)
        same, ns = True, len(own.variant_module.state)
        for kernel in ('fast', 'reference'):
            runs = []
            for prm in (own, sw):
                ens = Ensemble([prm.replace(seed=s) for s in range(16)], kernel=kernel)
                ens.advance(2000)
                runs.append((ens.arm, ens.state[:, :ns], ens.stats, ens.counts, ens.episodes))
            same &= all(np.array_equal(a, b) for a, b in zip(*runs))
        speed = {0: [], 1: []}
        ens = [Ensemble([prm.replace(seed=s) for s in range(args.arms)], kernel='fast',
                        episode_capacity=100) for prm in (own, sw)]
        for e in ens:
            e.advance(20)                   # threads started, pages touched
        for _ in range(5):
            for i, e in enumerate(ens):
                t0 = time.perf_counter()
                e.advance(200)
                speed[i].append(args.arms * 200 / (time.perf_counter() - t0))
        a, b = statistics.median(speed[0]), statistics.median(speed[1])
        print(f'[{v}] the switch gives its bits: {same} (16 arms x 2,000 steps, both loops); '
              f'{args.arms} arms {a:.3g} against the switch {b:.3g} arm-steps/s '
              f'({b / a:.2f})', flush=True)
    print(f'load average at the end {os.getloadavg()[0]:.2f}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
