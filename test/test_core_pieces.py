"""The kernels' pieces on their own (issue 21 item 1): Eq. (3)'s U and gradient
(core/potential.py) against the paper's formula and central differences, and the integrators
(core/integrators.py) on a harmonic oscillator, where Euler's error is of first order in dt and
RK4's of fourth. Each piece is compiled here into a family of this test's own, with a toy
layout (one lane) and toy neighbours: what the kernels plug in is tested by test_core_kernels,
test_arms and the golden bits."""
import math
from collections import namedtuple
from functools import lru_cache

import numpy as np
import pytest

from arm_selforg.core.integrators import EULER, RK4, integrator_block
from arm_selforg.core.jit import CORE_KEY, Family, equation, source_hash
from arm_selforg.core.layout import Layout, loader, storer
from arm_selforg.core.potential import gradient_block

P = namedtuple('P', ['dt', 's_R', 'kappa_R', 'U_m'])
FAM = Family('test_pieces', CORE_KEY + source_hash([__file__]))
"""This test's own family: its compiled code is keyed by the core and by this file."""


@equation
def _plane_point(x, y, p):
    return x, y


@lru_cache(maxsize=None)
def _potential():
    L = Layout(1, len(P._fields), 4, 2, 2)        # NX: q, v of two joints; a hand in 2D
    load_p = loader(len(P._fields), P, FAM)
    gradient = gradient_block(FAM, L, 2, 2, load_p, _plane_point, storer(2, FAM))

    SIZE, PB, KIN, TX, TY, BIAS, K1, KU, KN, DU = (L.size, L.PB, L.KIN, L.TX, L.TY, L.BIAS,
                                                   L.K1, L.KU, L.KN, L.DU)

    @FAM.entry
    def evaluate(p, r, mx, my, bias, out):
        B = np.zeros(SIZE)
        for k in range(len(p)):
            B[PB + k] = p[k]
        B[KIN], B[KIN + 1] = r[0], r[1]
        B[KIN + 2], B[KIN + 5] = 1.0, 1.0       # J = identity: dU/dq = dU/dr
        for i in range(mx.shape[0]):
            B[TX + i], B[TY + i], B[BIAS + i] = mx[i], my[i], bias[i]
        gradient(B, mx.shape[0], TX, TY, K1)
        out[0], out[1], out[2] = B[K1 + KU], B[DU], B[DU + 1]
        out[3] = B[K1 + KN]
    return evaluate


def _paper_U(r, m, bias, s_R, kappa_R, U_m):
    """Eq. (3) with Eq. (10)'s bias, directly: U_m prod_i kappa_R^2 tanh^2(R_i / s_R)."""
    R = np.sqrt(((r - m) ** 2).sum(axis=1) + bias ** 2)
    return U_m * np.prod((kappa_R * np.tanh(R / s_R)) ** 2)


def test_the_potential_and_its_gradient_are_eq_3():
    evaluate = _potential()
    p = np.array([0.01, 0.7, 1.1, 17.0])
    rng = np.random.default_rng(7)
    for _ in range(20):
        n = int(rng.integers(1, 6))
        m = rng.uniform(-1.5, 1.5, (n, 2))
        bias = rng.uniform(0.0, 0.3, n) * (rng.random() < 0.5)
        r = rng.uniform(-1.5, 1.5, 2)
        out = np.zeros(4)
        evaluate(p, r, m[:, 0].copy(), m[:, 1].copy(), bias, out)
        U = _paper_U(r, m, bias, *p[1:])
        assert out[0] == pytest.approx(U, rel=1e-13, abs=1e-14)
        h = 1e-6
        for c in range(2):
            e = np.eye(2)[c] * h
            fd = (_paper_U(r + e, m, bias, *p[1:]) - _paper_U(r - e, m, bias, *p[1:])) / (2 * h)
            assert out[1 + c] == pytest.approx(fd, rel=1e-6, abs=1e-8)
        assert int(out[3]) == int(np.argmin(((r - m) ** 2).sum(axis=1)))


def test_the_gradient_is_exact_on_an_object():
    """On an object U = 0 and its well's slope is 0; the gradient is the other wells'
    product times 0: exactly 0, no 0/0 (the prefix and suffix products)."""
    evaluate = _potential()
    p = np.array([0.01, 0.7, 1.1, 17.0])
    out = np.zeros(4)
    evaluate(p, np.array([0.3, -0.2]), np.array([0.3, 1.0]), np.array([-0.2, 0.5]),
             np.zeros(2), out)
    assert out[0] == 0.0 and out[1] == 0.0 and out[2] == 0.0 and out[3] == 0.0


@lru_cache(maxsize=None)
def _oscillator():
    L = Layout(1, 1, 2, 1, 1)           # dt only; the state (x, v)

    SIZE, PB, X, MX, MY, K1 = L.size, L.PB, L.X, L.MX, L.MY, L.K1

    @FAM.helper
    def rates(B, n, XB, OX, OY, K, fresh):
        B[K], B[K + 1] = B[XB + 1], -B[XB]          # x' = v, v' = -x

    integrate = integrator_block(FAM, L, 2, 0, rates)

    @FAM.entry
    def run(dt, steps, method, x):
        B = np.zeros(SIZE)
        B[PB], B[X], B[X + 1] = dt, x[0], x[1]
        for _ in range(steps):
            rates(B, 0, X, MX, MY, K1, True)
            integrate(B, 0, method)
        x[0], x[1] = B[X], B[X + 1]
    return run


@pytest.mark.parametrize('method,order', [(EULER, 1), (RK4, 4)])
def test_the_integrators_converge_at_their_order(method, order):
    """x(0) = 1, v(0) = 0 to t = 2: the error against (cos t, -sin t) falls by 2^order per
    halving of dt (within 10 %, dt = 0.02 ... 0.005)."""
    run = _oscillator()
    errors = []
    for dt in (0.02, 0.01, 0.005):
        x = np.array([1.0, 0.0])
        run(dt, int(round(2.0 / dt)), method, x)
        errors.append(math.hypot(x[0] - math.cos(2.0), x[1] + math.sin(2.0)))
    for a, b in zip(errors, errors[1:]):
        assert a / b == pytest.approx(2.0 ** order, rel=0.1), errors


def _row_sum_literal(B, K):
    return B[K] + B[K + 1]


def _row_sum_plain(B, K):
    return B[K] + B[K + 1]


ROW_A, ROW_B = 0, 2
"""Two row offsets: constants of the caller, typed as literals by numba."""


def test_a_helper_compiles_once_per_constant_unless_told_not_to():
    """jit.helper: called with two constant offsets, the default compiles twice (the
    offsets as literals, what the 8-lane block loops need to vectorise), literals=False once
    (int64): what the one-lane family takes (its compiles cut to 0.6x). The sums agree."""
    import numba

    from arm_selforg.core.jit import helper
    literal, plain = helper(_row_sum_literal), helper(_row_sum_plain, literals=False)

    @numba.njit
    def both(B):
        return (literal(B, ROW_A) + literal(B, ROW_B), plain(B, ROW_A) + plain(B, ROW_B))

    B = np.arange(1.0, 5.0)
    assert both(B) == (10.0, 10.0)
    assert len(literal.signatures) == 2
    assert [str(t) for t in plain.signatures[0]] == ['array(float64, 1d, C)', 'int64']
    assert len(plain.signatures) == 1


def _row_sum_linked(B, K):
    return B[K] + B[K + 1]


def test_a_helper_is_linked_into_its_caller_and_makes_no_machine_code_of_its_own(monkeypatch):
    """jit.helper: numba optimises a helper's code and links it into its caller's, but adds
    none of it to the JIT engine (no machine code is made for it: 10-16 % of a
    family's compile, docs/CHOICES.md); the caller's code is in the engine. Nor does a
    helper's module go through LLVM's module passes (its caller's do, over what it links),
    nor does it get the wrappers that would let Python call it. Called from Python, the
    helper runs a twin compiled the usual way: the same sum."""
    import numba
    from numba.core.codegen import CPUCodeLibrary

    from arm_selforg.core.jit import helper
    passed = []
    module_passes = CPUCodeLibrary._optimize_final_module

    def counted(library):
        passed.append(type(library).__name__)
        module_passes(library)

    monkeypatch.setattr(CPUCodeLibrary, '_optimize_final_module', counted)
    linked = helper(_row_sum_linked, literals=False)

    @numba.njit
    def caller(B):
        return linked(B, ROW_B)

    B = np.arange(1.0, 5.0)
    assert caller(B) == 7.0
    assert '_LinkedLibrary' not in passed and 'JITCodeLibrary' in passed, passed
    for disp, wrapped in ((caller, True), (linked, False)):    # nor a wrapper for Python
        cres = disp.overloads[disp.signatures[0]]
        names = {f.name for f in cres.library._final_module.functions}
        assert (cres.fndesc.llvm_cpython_wrapper_name in names) is wrapped, disp
        assert (cres.fndesc.llvm_cfunc_wrapper_name in names) is wrapped, disp
    engine = caller.overloads[caller.signatures[0]].library.codegen._engine._ee._modules
    assert caller.overloads[caller.signatures[0]].library._final_module in engine
    assert linked.overloads[linked.signatures[0]].library._final_module not in engine
    assert linked(B, ROW_A) == 3.0 and linked(B, ROW_B) == 7.0
