"""A child process for test_core_cache.py: run variants' compiled kernels and print their bits.

    python cache_probe.py fill ENTRY VARIANT [--unnamed]   one variant, counters forced
    python cache_probe.py run ENTRY VARIANT [VARIANT ...]   several, in this order

VARIANT is a variant on the planar arm (``ED``) or on a robot preset (``ED@ur5``).

ENTRY ``rhs`` evaluates the right-hand side at one state (``kernels.evaluate``, a cheap
compile); ``fast`` runs two seeds through the block loop (``fast_serial``). ``fill`` makes
numba's per-process function counter give one value to every function it compiles, so that the
processes filling one cache number their functions alike (by chance, some do); ``--unnamed``
compiles the helpers without :class:`arm_selforg.core.jit.Family` naming (their names before
issue 19; the entries keep theirs, so each variant still has its own files), the control that
shows the test can fail. Prints one JSON line: variant -> bits, and the entry's
cache hits and misses in this process.
"""
import itertools
import json
import sys

import numpy as np

STEPS = 3000
UID = 7
"""What numba's function counter gives every function in ``fill``."""


def bits(a) -> str:
    return np.ascontiguousarray(a, dtype=float).tobytes().hex()


def parameters(name: str):
    """``VARIANT`` on the planar arm, or ``VARIANT@ROBOT``: the variant on a robot preset."""
    from arm_selforg.core import config
    from arm_selforg.core.paths import robot_preset
    if '@' not in name:
        return config.preset(name)
    variant, robot = name.split('@')
    return config.command_line([robot_preset(robot)], variant=variant).params


def compute(entry: str, name: str):
    from arm_selforg.core import arms
    from arm_selforg.core.engine import run_many
    from arm_selforg.core.kernels import build, evaluate
    params = parameters(name)
    kernels = build(params.variant_module, arms.of(params))
    if entry == 'rhs':
        n_state = len(params.variant_module.state)
        q0, _ = arms.of(params).initial(params)
        arm = [0.4, -0.9, 0.3, -0.2] if params.arm == 'planar' else \
            [q + 0.1 for q in q0] + [0.3 - 0.1 * k for k in range(len(q0))]
        res = evaluate(params, arm, [0.05] * n_state, [0.06, 0.11, -0.04],
                       [0.08, -0.03, 0.05], bias=[0.0, 0.01, 0.0])
        out = [v.hex() if isinstance(v, float) else str(v) for k, v in sorted(res.items())
               if k != 'state_rates'] + [v.hex() for v in res['state_rates']]
        disp = kernels.rhs
    else:
        runs = run_many([params.replace(seed=s) for s in (0, 1)], STEPS)
        out = [bits(r.stats) + bits(r.final_arm) + bits(r.final_state) for r in runs]
        disp = kernels.fast_serial
    return out, disp


def main(argv) -> None:
    mode, entry, names = argv[0], argv[1], [a for a in argv[2:] if not a.startswith('--')]
    if mode == 'fill':
        from numba.core import bytecode
        from arm_selforg.core import jit
        if '--unnamed' in argv:     # helpers named as before issue 19 (entries still apart)
            def unnamed(self, fn):
                fn._family = self
                return jit.helper(fn, literals=self.literals)
            jit.Family.helper = unnamed
        bytecode.FunctionIdentity._unique_ids = itertools.repeat(UID)
    results, hits, misses = {}, 0, 0
    for name in names:
        results[name], disp = compute(entry, name)
        hits += sum(disp.stats.cache_hits.values())
        misses += sum(disp.stats.cache_misses.values())
    print(json.dumps({'results': results, 'cache_hits': hits, 'cache_misses': misses}))


if __name__ == '__main__':
    main(sys.argv[1:])
