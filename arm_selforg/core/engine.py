"""The ensemble engine: many independent arms advanced together by one compiled kernel.

A single run is an ensemble of one; the numbers of an arm do not depend on which other arms
run beside it, nor on the kernel (``test/test_core_kernels.py``). Arms are split over the
machine's cores; each arm's random numbers come, in order, from its own
``numpy.random.Generator(PCG64(seed))``, buffered so that the kernel never calls Python.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import arms
from . import following as fl
from .integrators import INTEGRATOR_CODE
from .jit import python
from .kernels import BLOCK, N_MAX, build, trace_columns
from .names import MOTIONS
from .objects import initial_objects
from .params import Params, kernel_vector
from .stability import limit_of

RAND_BLOCK = 4096
"""Random numbers buffered per arm between returns to Python."""

KERNELS = ('auto', 'fast', 'reference')
"""``fast``: the SIMD block loop (blocks spread over the cores); ``reference``: the readable
per-arm loop (arms spread over the cores); ``auto`` (the default): ``reference`` for a single
arm (which would fill only one of a block's lanes), else ``fast``. Both loops call the same
equations and give the same bits, so the choice changes only the speed (bench_core.py)."""


@dataclass
class RunResult:
    """What one run gives: the Eq. (9) statistics, its episodes and optional histogram/trace."""

    params: Params
    steps: int
    stats: np.ndarray
    episodes: np.ndarray          # rows (start step, end step exclusive, target)
    hist: np.ndarray | None = None        # counts of R_i over bins of [0, span] (arms)
    hist_edges: np.ndarray | None = None  # bin edges (m)
    trace: np.ndarray | None = None       # rows of trace_columns
    final_arm: np.ndarray = field(default_factory=lambda: np.zeros(4))
    final_state: np.ndarray = field(default_factory=lambda: np.zeros(0))
    batch_stats: np.ndarray | None = None  # stats rows at the end of each batch (cumulative)
    code: str = ''                # the compiled code that ran it (kernels.code_name)

    @property
    def p_close(self) -> float:
        return fl.p_close(self.stats)

    @property
    def p_new(self) -> float:
        return fl.p_new(self.stats)

    @property
    def n_episodes(self) -> int:
        return int(self.stats[fl.N_EPISODES])

    @property
    def episodes_truncated(self) -> bool:
        return bool(self.stats[fl.OVERFLOW])

    @property
    def runaway(self) -> bool:
        """f went below the scheme's stability limit f_limit (:mod:`.stability`)."""
        return bool(self.stats[fl.RUNAWAY_AT])

    @property
    def runaway_t(self) -> float:
        """Time (s) of the first step past f_limit; NaN when never."""
        at = int(self.stats[fl.RUNAWAY_AT])
        return (at - 1) * self.params.dt if at else float('nan')

    @property
    def runaway_share(self) -> float:
        """Fraction of the steps with f below f_limit."""
        return float(self.stats[fl.RUNAWAY_STEPS]) / self.steps if self.steps else 0.0

    @property
    def limit_share(self) -> float:
        """Fraction of the steps that started in a limit's zone (a joint within twice its
        joint_margin of a limit, or the hand near the floor: core/arms/chain.py); 0 for the
        paper's arm, which has none."""
        return float(self.stats[fl.LIMIT_STEPS]) / self.steps if self.steps else 0.0

    @property
    def f_limit(self) -> float:
        return limit_of(self.params)

    @property
    def nonfinite(self) -> bool:
        """The state went non-finite (an overflow to inf, then NaN): a NaN never turns finite
        again, so the final state shows it. Its P_close and P_new are no results then."""
        return not (np.isfinite(self.final_arm).all() and np.isfinite(self.final_state).all())

    @property
    def columns(self) -> dict[str, int]:
        """Trace column name -> index (:func:`.kernels.trace_columns`)."""
        return {c: i for i, c in enumerate(trace_columns(
            self.params.variant_module, self.params.n_targets, arms.of(self.params)))}

    def summary(self) -> dict:
        return {'p_close': self.p_close, 'p_new': self.p_new, 'episodes': self.n_episodes,
                'steps': self.steps, 'seed': self.params.seed, 'variant': self.params.variant,
                'runaway': self.runaway, 'runaway_t': self.runaway_t,
                'runaway_share': self.runaway_share, 'f_limit': self.f_limit,
                'limit_share': self.limit_share,
                'nonfinite': self.nonfinite}


class Ensemble:
    """Independent arms sharing variant, n_targets and integrator, advanced together.

    ``params_list``: one validated :class:`Params` per arm (seeds and parameter values may
    differ). ``hist_bins`` > 0 accumulates rho(R_i); ``trace_every`` > 0 keeps every k-th
    step of each arm (``trace_rows`` rows at most); ``episode_capacity`` episodes are kept per
    arm (counts stay exact beyond it). ``kernel``: one of :data:`KERNELS`.
    """

    def __init__(self, params_list: list[Params], *, hist_bins: int = 0, trace_every: int = 0,
                 trace_rows: int = 0, episode_capacity: int = 10_000, kernel: str = 'auto'):
        if not params_list:
            raise ValueError('an ensemble needs at least one parameter set')
        first = params_list[0]
        n, method, variant = first.n_targets, first.integrator, first.variant_module
        kind = arms.of(first)
        for prm in params_list:
            if (prm.n_targets, prm.integrator, prm.variant_module, arms.of(prm)) != \
                    (n, method, variant, kind):
                raise ValueError('all arms of an ensemble need the same variant, n_targets, '
                                 'integrator and arm (run_many groups them)')
        if kernel not in KERNELS:
            raise ValueError(f'kernel {kernel!r}: allowed one of {", ".join(KERNELS)}')
        if n > N_MAX:
            raise ValueError(f'n_targets {n} > {N_MAX}')
        self.kernels = build(variant, kind)
        self.kernel = kernel
        R = len(params_list)
        self.params_list = list(params_list)
        self.n = n
        self.method = INTEGRATOR_CODE[method]
        self.P = np.array([kernel_vector(prm) for prm in params_list], dtype=float)
        self.motion = np.array([MOTIONS.index(prm.target_motion) for prm in params_list],
                               np.int64)
        starts = [kind.initial(prm) for prm in params_list]
        self.arm = np.array([list(q) + list(v) for q, v in starts], dtype=float)
        self.state = np.array([variant.initial_state(prm) for prm in params_list],
                              dtype=float).reshape(R, len(variant.state))
        self.generators = [np.random.Generator(np.random.PCG64(prm.seed))
                           for prm in params_list]
        objs = [initial_objects(prm, g) for prm, g in zip(params_list, self.generators)]
        self.tx, self.ty, self.vx, self.vy, self.left = (
            np.stack([o[j] for o in objs]) for j in range(5))
        self.bias = np.zeros((R, n))
        self.weights = np.array([variant.weights(prm) for prm in params_list], dtype=float)
        self.rand = np.stack([g.random(RAND_BLOCK) for g in self.generators])
        self.cursor = np.zeros(R, np.int64)
        self.done = np.zeros(R, np.int64)
        self.stats = np.zeros((R, fl.N_STATS), np.int64)
        self.counts = np.zeros((R, n), np.int64)
        self.episodes = np.zeros((R, episode_capacity, 3), np.int64)
        self.hist = np.zeros((R, hist_bins), np.int64)
        # the equation's Python (the same additions): called from Python it compiled once
        # per family's parameter type (49 compiles, 4.3 s, in a cold test run)
        self.hist_range = np.array([python(kind.span)(self.kernels.parameters(*row))
                                    for row in self.P])
        self.trace_every = max(int(trace_every), 1)
        rows = int(trace_rows) if trace_every > 0 else 0
        width = len(trace_columns(variant, n, kind))
        self.trace = np.zeros((R, rows, width)) if rows else np.zeros((R, 0, 0))

    @property
    def steps_done(self) -> int:
        return int(self.done.min())

    @property
    def serial(self) -> bool:
        """True when the kernel runs on the calling thread only (one block: ``fast_serial``),
        so that ensembles can run side by side in threads."""
        return self._kernel() is self.kernels.fast_serial

    def _kernel(self):
        R = self.arm.shape[0]
        if self.kernel == 'reference' or (self.kernel == 'auto' and R == 1):
            return self.kernels.reference
        return self.kernels.fast_serial if R <= BLOCK else self.kernels.fast

    def advance(self, steps: int) -> None:
        """Advance every arm by ``steps`` steps."""
        target = self.steps_done + int(steps)
        kernel = self._kernel()
        while True:
            kernel(target, self.done, self.motion, self.method, self.P, self.arm, self.state,
                   self.tx, self.ty, self.vx, self.vy, self.left, self.bias, self.weights,
                   self.rand, self.cursor, self.stats, self.counts, self.episodes, self.hist,
                   self.trace, self.trace_every)
            short = np.nonzero(self.done < target)[0]
            if short.size == 0:
                return
            for k in short:          # refill: keep the unread numbers, append fresh ones
                c = self.cursor[k]
                rest = RAND_BLOCK - c
                self.rand[k, :rest] = self.rand[k, c:]
                self.rand[k, rest:] = self.generators[k].random(c)
                self.cursor[k] = 0

    def results(self) -> list[RunResult]:
        """Per-arm results; an episode still open is closed at the last step."""
        out = []
        for k, prm in enumerate(self.params_list):
            stats, counts, eps = (a[k:k + 1].copy() for a in
                                  (self.stats, self.counts, self.episodes))
            fl.finish(stats, counts, eps, 0)
            kept = min(int(stats[0, fl.N_EPISODES]), eps.shape[1])
            hist = edges = None
            if self.hist.shape[1]:
                hist = self.hist[k].copy()
                edges = np.linspace(0.0, self.hist_range[k], self.hist.shape[1] + 1)
            trace = None
            if self.trace.shape[1]:
                rows = min(self.trace.shape[1], -(-int(self.done[k]) // self.trace_every))
                trace = self.trace[k, :rows].copy()
            out.append(RunResult(prm, int(self.done[k]), stats[0], eps[0, :kept].copy(), hist,
                                 edges, trace, self.arm[k].copy(), self.state[k].copy(),
                                 code=self.kernels.code))
        return out


def bytes_per_arm(n_targets: int, episode_capacity: int = 10_000, hist_bins: int = 0,
                  trace_rows: int = 0, trace_width: int = 0, batches: int = 0) -> int:
    """Memory (bytes) an :class:`Ensemble` and its result hold per arm, for refusing runs that
    cannot fit: the random buffer, the episode list, histogram, trace and the small rows."""
    return 8 * (RAND_BLOCK + 3 * episode_capacity + hist_bins + trace_rows * trace_width +
                (batches + 2) * fl.N_STATS + 8 * n_targets + 64)


def run(params: Params, steps: int, **options) -> RunResult:
    """One arm for ``steps`` steps (an ensemble of one); options as for :class:`Ensemble`."""
    ens = Ensemble([params], **options)
    ens.advance(steps)
    return ens.results()[0]


def run_many(params_list: list[Params], steps: int, *, chunk: int = 100_000, progress=None,
             batches: int = 0, **options) -> list[RunResult]:
    """Many arms, grouped into ensembles by (variant, n_targets, integrator, arm); results in
    input order. Ensembles whose kernel runs on one thread (at most one block of arms) run side
    by side in threads, one per core; larger ones one after another on all cores.
    ``progress``: an object with ``update(arm_steps)`` (e.g. tqdm). ``batches`` > 0: each
    result's ``batch_stats`` holds its stats row at the end of each of that many equal batches
    (lengths differing by at most one step), for batch means."""
    import threading
    from concurrent.futures import ThreadPoolExecutor

    import numba
    groups: dict[tuple, list[int]] = {}
    for i, prm in enumerate(params_list):
        groups.setdefault((prm.variant, prm.n_targets, prm.integrator, arms.of(prm)),
                          []).append(i)
    results: list[RunResult | None] = [None] * len(params_list)
    lock = threading.Lock()

    ends = [steps * (b + 1) // batches for b in range(batches)] if batches > 0 else [steps]

    def advance(idx, ens):
        snaps = []
        for end in ends:
            while ens.steps_done < end:
                k = min(chunk, end - ens.steps_done)
                ens.advance(k)
                if progress is not None:
                    with lock:
                        progress.update(k * len(idx))
            snaps.append(ens.stats.copy())
        for j, (i, res) in enumerate(zip(idx, ens.results())):
            if batches > 0:
                res.batch_stats = np.stack([s[j] for s in snaps])
            results[i] = res

    ensembles = [(idx, Ensemble([params_list[i] for i in idx], **options))
                 for idx in groups.values()]
    serial = [e for e in ensembles if e[1].serial]
    for e in ensembles:
        if not e[1].serial:
            advance(*e)
    workers = min(len(serial), numba.get_num_threads())
    if workers > 1:
        with ThreadPoolExecutor(workers) as pool:
            for f in [pool.submit(advance, *e) for e in serial]:
                f.result()
    else:
        for e in serial:
            advance(*e)
    return results  # type: ignore[return-value]
