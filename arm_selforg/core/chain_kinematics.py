"""Forward kinematics and Jacobian of a serial chain (:mod:`.urdf`): numpy batch and compiled.

The hand r(q) (m, base frame) and J = dr/dq (m/rad, or 1 for a prismatic joint), the chain's
generalisation of the paper's Eqs. (1)-(2). With T_k = T_{k-1} origin_k Rot(axis_k, q_k):

* p_k, the origin of joint k's frame, and z_k, its axis, both in the base frame;
* column k of J: z_k x (r - p_k) for a revolute (or continuous) joint, z_k for a prismatic one.

Two implementations of the same equations: :func:`fk_jacobian`, numpy over a batch of
configurations (the baseline and the reference for the tests), and :func:`kinematics_source` /
:func:`compiled_kinematics`, one straight-line scalar function ``kin(q)`` generated per chain
with its constants as float literals and every multiplication by an exact 0 or 1 left out,
compiled as a :func:`.jit.helper` of a :class:`.jit.Family` (with the suite's own
:func:`.mathfn.sincos`). :func:`reach` bounds |r - base| from the chain's
constants, :func:`reachable` tells by numerical inverse kinematics whether the hand can get to
given points within the joint limits.
"""
from __future__ import annotations

import numpy as np

from .urdf import Chain

_COLUMN_MAJOR = 'kin(q) -> (r_x, r_y, r_z, J[0,0], J[1,0], J[2,0], J[0,1], ...)'


# --- numpy batch --------------------------------------------------------------------------
def _skew(a) -> np.ndarray:
    """K with K v = a x v."""
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def _joint_matrices(chain: Chain):
    """Per joint: (prismatic, t, Ro, Ro a, M2, M0, M1) with origin_k Rot(a, q) = [Ro | t] times
    Rot, Ro Rot(a, q) = M2 + cos(q) M0 + sin(q) M1 (Rodrigues: M2 = Ro a a^T,
    M0 = Ro (I - a a^T), M1 = Ro K(a))."""
    out = []
    for j in chain.joints:
        a = np.array(j.axis)
        Ro = np.array(j.origin.rotation)
        aa = np.outer(a, a)
        out.append((j.type == 'prismatic', np.array(j.origin.translation), Ro, Ro @ a,
                    Ro @ aa, Ro @ (np.eye(3) - aa), Ro @ _skew(a)))
    return out


def fk_jacobian(chain: Chain, Q) -> tuple[np.ndarray, np.ndarray]:
    """The hand r (n, 3) (m, base frame) and the Jacobian J (n, 3, N) at the configurations
    Q (n, N) (rad, m for prismatic joints); numpy, vectorised over the n configurations, which
    run along the last axis inside (R[i, m] is a row of n numbers): per joint one product of
    the joint's constants [Ro a | t | M2 | M0 | M1]^T with the rotations, then
    R = R M2 + cos q R M0 + sin q R M1."""
    r, J, _ = _forward(chain, Q)
    return r, J


def joint_points(chain: Chain, Q) -> np.ndarray:
    """The arm as drawn (n, N + 2, 3) (m, base frame): the base, each joint's origin, then the
    hand, at the configurations Q (n, N) (:func:`fk_jacobian`'s walk along the chain)."""
    r, _, points = _forward(chain, Q)
    n = r.shape[0]
    return np.stack([np.zeros((n, 3)), *(p.T for p in points), r], axis=1)


def _forward(chain: Chain, Q):
    """(r, J, the joints' origins: N arrays (3, n)) of :func:`fk_jacobian`."""
    Q = np.asarray(Q, dtype=np.float64)
    if Q.ndim != 2 or Q.shape[1] != chain.n:
        raise ValueError(f'Q: shape {Q.shape}, expected (n, {chain.n}) for the joints '
                         f'{list(chain.names)}')
    n = Q.shape[0]
    Qt = np.ascontiguousarray(Q.T)
    R = np.broadcast_to(np.eye(3)[:, :, None], (3, 3, n))
    p = np.zeros((3, n))
    J = np.empty((3, chain.n, n))
    origins, points = {}, []
    for k, (prismatic, t, Ro, Ro_a, M2, M0, M1) in enumerate(_joint_matrices(chain)):
        consts = np.column_stack([Ro_a, t] + ([Ro] if prismatic else [M2, M0, M1]))
        X = np.matmul(consts.T, R)              # X[i, c] = sum_m R[i, m] consts[m, c]
        J[:, k] = X[:, 0]                       # z_k; a revolute column is replaced below
        p = p + X[:, 1]
        points.append(p)
        if prismatic:
            p = p + X[:, 0] * Qt[k]
            R = X[:, 2:5]
        else:
            origins[k] = p
            R = X[:, 2:5] + np.cos(Qt[k]) * X[:, 5:8] + np.sin(Qt[k]) * X[:, 8:11]
    r = p + np.matmul(np.array(chain.tip_point)[None, :], R)[:, 0]
    for k, pk in origins.items():
        z, d = J[:, k].copy(), r - pk
        J[0, k] = z[1] * d[2] - z[2] * d[1]
        J[1, k] = z[2] * d[0] - z[0] * d[2]
        J[2, k] = z[0] * d[1] - z[1] * d[0]
    return np.ascontiguousarray(r.T), np.ascontiguousarray(J.transpose(2, 0, 1)), points


# --- compiled: one straight-line scalar function per chain --------------------------------
class _Code:
    """Straight-line code with constants folded. A value is a float (a constant) or
    ``(coef, name)``, the product of a float and a variable of the code; :meth:`lin` sums
    products of two values, leaving out exact zeros and ones, and returns such a value,
    writing a line only when it is a new sum or product."""

    def __init__(self):
        self.lines: list[str] = []
        self.seen: dict[str, tuple] = {}       # an expression written before: its variable

    def var(self, name: str, expr: str):
        self.lines.append(f'    {name} = {expr}')
        return (1.0, name)

    def lin(self, terms):
        const, monos = 0.0, {}
        for x, y in terms:
            if isinstance(x, float) and isinstance(y, float):
                const += x * y
                continue
            if isinstance(x, float):
                x, y = y, x
            if isinstance(y, float):
                coef, mono = x[0] * y, x[1]
            else:
                coef, mono = x[0] * y[0], f'{x[1]} * {y[1]}'
            if coef != 0.0:
                monos[mono] = monos.get(mono, 0.0) + coef
        monos = {m: c for m, c in monos.items() if c != 0.0}
        if not monos:
            return const
        if len(monos) == 1 and const == 0.0:
            (mono, coef), = monos.items()
            if ' * ' not in mono:
                return (coef, mono)
        parts = []
        for mono, coef in monos.items():
            sign = '-' if coef < 0.0 else '+'
            mag = abs(coef)
            parts.append(f'{sign} {mono}' if mag == 1.0 else f'{sign} {mag!r} * {mono}')
        if const != 0.0:
            parts.append(f'{"-" if const < 0.0 else "+"} {abs(const)!r}')
        expr = ' '.join(parts)
        expr = expr[2:] if expr.startswith('+ ') else '-' + expr[2:]
        if expr not in self.seen:
            self.seen[expr] = self.var(f't{len(self.lines)}', expr)
        return self.seen[expr]

    @staticmethod
    def text(v) -> str:
        if isinstance(v, float):
            return repr(v)
        if abs(v[0]) == 1.0:
            return v[1] if v[0] > 0.0 else f'-{v[1]}'
        return f'{v[0]!r} * {v[1]}'


def _neg(v):
    return -v if isinstance(v, float) else (-v[0], v[1])


def _cross(code: _Code, a, b):
    return [code.lin([(a[(i + 1) % 3], b[(i + 2) % 3]), (_neg(a[(i + 2) % 3]), b[(i + 1) % 3])])
            for i in range(3)]


def kinematics_source(chain: Chain, name: str = 'kin') -> str:
    """Python source of ``name(q)``: q a tuple of N float64 (rad, m) -> the flat tuple
    (r_x, r_y, r_z, J[0,0], J[1,0], J[2,0], J[0,1], J[1,1], J[2,1], ...): the hand (m, base
    frame), then J column by column (column k = dr/dq_k), 3 + 3N floats. Straight-line code
    calling ``sincos`` once per revolute joint; the chain's constants are float literals. Only
    numbers enter the source (no names from the URDF): the same ``chain.key``, the same
    source."""
    code = _Code()
    one, zero = 1.0, 0.0
    R = [[one if i == k else zero for k in range(3)] for i in range(3)]
    p = [zero, zero, zero]
    axes, origins = [], []
    for k, j in enumerate(chain.joints):
        t, Ro, a = j.origin.translation, j.origin.rotation, j.axis
        q = code.var(f'q{k}', f'q[{k}]')
        p = [code.lin([(R[i][m], t[m]) for m in range(3)] + [(p[i], one)]) for i in range(3)]
        R = [[code.lin([(R[i][m], Ro[m][col]) for m in range(3)]) for col in range(3)]
             for i in range(3)]
        z = [code.lin([(R[i][m], a[m]) for m in range(3)]) for i in range(3)]
        axes.append(z)
        origins.append(p)
        if j.type == 'prismatic':
            p = [code.lin([(p[i], one), (z[i], q)]) for i in range(3)]
            continue
        code.lines.append(f'    s{k}, c{k} = sincos(q{k})')
        s, c = (1.0, f's{k}'), (1.0, f'c{k}')
        K = _skew(a)
        M2 = [[code.lin([(R[i][m], a[m] * a[col]) for m in range(3)]) for col in range(3)]
              for i in range(3)]
        M0 = [[code.lin([(R[i][m], float(m == col) - a[m] * a[col]) for m in range(3)])
               for col in range(3)] for i in range(3)]
        M1 = [[code.lin([(R[i][m], float(K[m, col])) for m in range(3)]) for col in range(3)]
              for i in range(3)]
        R = [[code.lin([(M2[i][col], one), (c, M0[i][col]), (s, M1[i][col])])
              for col in range(3)] for i in range(3)]
    tip = chain.tip_point
    r = [code.lin([(R[i][m], tip[m]) for m in range(3)] + [(p[i], one)]) for i in range(3)]
    out = list(r)
    for j, z, pk in zip(chain.joints, axes, origins):
        if j.type == 'prismatic':
            out += z
        else:
            d = [code.lin([(r[i], one), (_neg(pk[i]), one)]) for i in range(3)]
            out += _cross(code, z, d)
    body = '\n'.join(code.lines)
    items = ', '.join(code.text(v) for v in out)
    return (f'def {name}(q):\n    """{_COLUMN_MAJOR} (generated)"""\n{body}\n'
            f'    return ({items})\n')


def compiled_kinematics(chain: Chain, family):
    """``kin(q)`` of :func:`kinematics_source` compiled as a helper of ``family`` (a
    :class:`.jit.Family` whose key covers ``chain.key``; callable from Python too). A helper,
    not an equation: inlining its straight-line code into every caller (the right-hand side,
    the trace, the distances) took most of a chain's compile time."""
    from .mathfn import sincos
    src = kinematics_source(chain)
    scope = {'sincos': sincos, '__name__': __name__}
    exec(src, scope)     # noqa: S102 -- generated from the chain's numbers only
    return family.helper(scope['kin'])


# --- reach and reachability ---------------------------------------------------------------
def reach(chain: Chain) -> float:
    """An upper bound of |r - base| (m) over all q within the limits.

    From the tip inwards, the hand positions relative to joint k's frame are kept inside a
    capsule about axis_k: the points within rho of the segment [lo, hi] of the axis. A
    revolute joint turns it into itself, a prismatic one lengthens the segment by its stroke.
    One joint out (x = t + Ro y) the capsule's segment runs from e_lo = t + u lo to
    e_hi = t + u hi (u = Ro axis_k); it lies inside the capsule about the previous axis a
    with the segment between the projections of e_lo and e_hi on a and the radius
    rho + max(dist(e_lo, a), dist(e_hi, a)) (the distance from an axis is convex along a
    segment). At the base the bound is max(|e_lo|, |e_hi|) + rho. Each step is a triangle
    inequality, so the result bounds the reach; it is exact for the planar arm (2 m) and
    keeps offsets along parallel axes that cancel (UR5) from adding up. Where consecutive
    axes are perpendicular it can exceed the plain sum of the link lengths (|t_k|, plus the
    strokes of prismatic joints, plus |tip_point|), also a bound: the smaller one is returned."""
    tip = np.array(chain.tip_point)
    joints = chain.joints
    lengths = float(np.linalg.norm(tip)) + sum(
        float(np.linalg.norm(j.origin.translation)) + (max(abs(j.lower), abs(j.upper))
                                                       if j.type == 'prismatic' else 0.0)
        for j in joints)
    a = np.array(joints[-1].axis)
    h = float(a @ tip)
    rho, lo, hi = float(np.linalg.norm(tip - a * h)), h, h
    for k in range(len(joints) - 1, -1, -1):
        j = joints[k]
        if j.type == 'prismatic':
            lo, hi = lo + j.lower, hi + j.upper
        Ro, t = np.array(j.origin.rotation), np.array(j.origin.translation)
        u = Ro @ np.array(j.axis)
        ends = (t + u * lo, t + u * hi)
        if k == 0:
            return min(lengths, max(float(np.linalg.norm(e)) for e in ends) + rho)
        a = np.array(joints[k - 1].axis)
        along = [float(a @ e) for e in ends]
        rho += max(float(np.linalg.norm(e - a * h)) for e, h in zip(ends, along))
        lo, hi = min(along), max(along)
    raise AssertionError('a chain has at least one joint')


def _bounds(chain: Chain, margin: float):
    lo = np.array([-np.inf if j.lower is None else j.lower + margin for j in chain.joints])
    hi = np.array([np.inf if j.upper is None else j.upper - margin for j in chain.joints])
    if np.any(lo > hi):
        bad = [j.name for j, a, b in zip(chain.joints, lo, hi) if a > b]
        raise ValueError(f'margin {margin!r}: leaves nothing of the range of {bad}')
    return lo, hi


def _dls_step(J, e, lam):
    """dq = J^T (J J^T + lambda^2 I)^-1 e, for a batch: J (n, 3, N), e (n, 3), lam (n,)."""
    A = J @ np.swapaxes(J, 1, 2) + (lam ** 2)[:, None, None] * np.eye(3)
    return np.einsum('nij,ni->nj', J, np.linalg.solve(A, e[:, :, None])[:, :, 0])


def reachable(chain: Chain, points, margin: float = 0.0, *, tol: float = 1e-4,
              restarts: int = 32, iterations: int = 200, seed: int = 0) -> np.ndarray:
    """For each point (n, 3) (m, base frame): whether the hand gets within ``tol`` (m) of it
    with every joint inside [lower + margin, upper - margin] (rad or m; continuous joints
    unbounded). Damped least squares (Levenberg-Marquardt: dq = J^T (J J^T + lambda^2 I)^-1 e,
    lambda per start shrunk after a step that lowers |e|, raised and the step refused
    otherwise; a joint on its limit that the step pushes outwards left out of that step;
    steps clipped to 0.5 rad and to the limits) on :func:`fk_jacobian`, at most
    ``iterations`` steps from each of up to ``restarts`` starts per point, in rounds of 8 for
    the points not reached yet: the middle of the range first, then uniform in it from
    ``numpy.random.default_rng(seed)``. True: a configuration was found; False: no start
    converged (always so for a point beyond :func:`reach`)."""
    P = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    lo, hi = _bounds(chain, margin)
    slo, shi = np.where(np.isfinite(lo), lo, -np.pi), np.where(np.isfinite(hi), hi, np.pi)
    rng = np.random.default_rng(seed)
    found = np.zeros(len(P), dtype=bool)
    for first in range(0, restarts, 8):
        todo = np.flatnonzero(~found)
        m = min(8, restarts - first)
        if todo.size == 0:
            break
        Q = slo + (shi - slo) * rng.random((m * todo.size, chain.n))
        if first == 0:
            Q[:todo.size] = (slo + shi) / 2.0
        ok = _converges(chain, Q, np.tile(P[todo], (m, 1)), lo, hi, tol, iterations)
        found[todo] = ok.reshape(m, todo.size).any(axis=0)
    return found


def _converges(chain: Chain, Q, target, lo, hi, tol: float, iterations: int) -> np.ndarray:
    """Whether damped least squares from each row of Q (reachable's method) brings the hand
    within tol of the same row of target."""
    scale = reach(chain)
    lam = np.full(len(Q), 1e-2 * scale)
    r, J = fk_jacobian(chain, Q)
    err = np.linalg.norm(target - r, axis=1)
    live = np.flatnonzero(err >= tol)
    for _ in range(iterations):
        if live.size == 0:
            break
        e, q = target[live] - r[live], Q[live]
        dq = _dls_step(J[live], e, lam[live])
        pinned = ((q <= lo) & (dq < 0.0)) | ((q >= hi) & (dq > 0.0))
        if pinned.any():                # a joint on its limit pushed outwards: solve without it
            dq = _dls_step(J[live] * ~pinned[:, None, :], e, lam[live])
        dq *= np.minimum(1.0, 0.5 / np.maximum(np.abs(dq).max(axis=1), 1e-300))[:, None]
        q = np.clip(q + dq, lo, hi)
        r_new, J_new = fk_jacobian(chain, q)
        err_new = np.linalg.norm(target[live] - r_new, axis=1)
        better = err_new < err[live]
        take = live[better]
        Q[take], r[take], J[take], err[take] = q[better], r_new[better], J_new[better], \
            err_new[better]
        lam[live] = np.clip(np.where(better, lam[live] * 0.3, lam[live] * 10.0),
                            1e-5 * scale, 10.0 * scale)
        live = live[err[live] >= tol]
    return err < tol
