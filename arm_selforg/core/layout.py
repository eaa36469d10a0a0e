"""A block's flat buffer: where its rows lie (:class:`Layout`), and loading a tuple from, and
storing one into, evenly spaced elements of it.

The kernels keep each quantity of a block as a row with the arm index innermost (element
``offset + r * stride``), and hand the equations a parameter tuple (``p.tau_f``) and a state
tuple. numba builds a tuple in registers only from explicit elements: a loop of
``tuple_setitem`` or ``to_fixed_tuple`` of a strided view keeps it in memory, which was
measured 40 times slower in the lane loop and stops LLVM from vectorising it. So the loader
and the storer are written out for the tuple's length, once per tuple type, like
``collections.namedtuple`` writes its own methods.
"""
from __future__ import annotations

N_MAX = 64
"""Most objects per arm (params: n_targets <= 64)."""


def loader(n: int, make, family):
    """``load(buf, offset, stride)`` -> ``make(buf[offset], buf[offset + stride], ...)`` for
    ``n`` elements (``make`` a namedtuple class; None: a plain tuple), compiled as a closure of
    ``family`` (a :class:`.jit.Family`): its symbol names what it loads."""
    items = ', '.join(f'buf[offset + {r} * stride]' for r in range(n))
    body = f'make({items})' if make is not None else f'({items}{"," if n == 1 else ""})'
    name = f'load_{n}' + (f'_{make.__name__}' if make is not None else '')
    src = f'def {name}(buf, offset, stride):\n    return {body}\n'
    scope = {'make': make, '__name__': __name__}
    exec(src, scope)     # noqa: S102 -- a fixed template, the only input is the length n
    return family.helper(scope[name])


def storer(n: int, family):
    """``store(buf, offset, stride, t)``: ``buf[offset + r * stride] = t[r]`` for r < n,
    compiled as a closure of ``family``."""
    lines = [f'    buf[offset + {r} * stride] = t[{r}]' for r in range(n)] or ['    pass']
    src = f'def store_{n}(buf, offset, stride, t):\n' + '\n'.join(lines) + '\n'
    scope: dict = {'__name__': __name__}
    exec(src, scope)     # noqa: S102 -- a fixed template, the only input is the length n
    return family.helper(scope[f'store_{n}'])


class Layout:
    """Offsets of the rows of a block's flat buffer, for ``W`` lanes: row r of lane j at
    ``OFFSET + r * W + j``, object i of lane j at ``OFFSET + i * W + j`` (N_MAX rows per
    quantity). One array instead of thirty: no reference count per call, and constant
    distances between accesses, so LLVM vectorises the lane loops. The tracker's scalars
    (:mod:`.following`) are rows too, as floats (integers, exact below 2**53): TS, TC, TI,
    TG its N_STEPS, N_CLOSE, IN_EPISODE, GAP, GG its G, LS the LIMIT_STEPS; HD whether a
    step's criterion held, EV the episode event it made (1 start, -1 end, 0 none), ES the
    event's step. K1 holds a step's first stage of the rates, KS each later stage of RK4 in
    turn and KSUM the sum K1 + 2 K2 + 2 K3 so far (:mod:`.integrators`). OX1, OY1, OB1,
    T21, G1, PRE1 and D1 hold one object of every lane while the gradient works on it
    (:mod:`.potential`: its loops then touch fixed rows only)."""

    def __init__(self, W: int, NP: int, NX: int, NQ: int, DIM: int):
        self.W = W
        self.KR = NX + 3 + DIM      # stage rows: NX rates, then U, f, nearest, v_arm (DIM)
        self.KU, self.KF, self.KN, self.KV = NX, NX + 1, NX + 2, NX + 3
        pos = 0
        for name, rows in (('PB', NP), ('MOV', 1), ('FOL', 1), ('X', NX),
                           ('XS', NX), ('KIN', DIM + DIM * NQ), ('BEST', 1), ('ACC', 1),
                           ('SUF', 1), ('GR', DIM), ('DU', NQ), ('OX1', 1), ('OY1', 1),
                           ('OB1', 1), ('T21', 1), ('G1', 1), ('PRE1', 1), ('D1', DIM),
                           ('K1', self.KR), ('KS', self.KR), ('KSUM', NX),
                           ('OBS', 4),
                           ('FL', 1), ('RA', 1), ('RB', 1), ('CT', 1),
                           *((name, 1) for name in ('TS', 'TC', 'TI', 'TG', 'GG', 'LS', 'HD',
                                                    'EV', 'ES')),
                           *((name, N_MAX) for name in ('TX', 'TY', 'VX', 'VY', 'BIAS', 'LEFT',
                                                        'SX', 'SY', 'MX', 'MY', 'T2', 'G',
                                                        'PRE', 'RR')),
                           ('D', DIM * N_MAX)):
            setattr(self, name, pos)
            pos += rows * W
        self.size = pos
