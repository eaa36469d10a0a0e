"""Eq. (3)'s potential and its gradient over a block of lanes: one piece of the kernels.

U = U_m prod_i T^2(R_i) with R_i = |r - m_i| (Eq. (10)'s bias inside each well:
:func:`.equations.well`), its gradient dU/dr = U_m sum_i w_i (r - m_i) from the prefix and
suffix products of the wells (:func:`.equations.gradient_weight`: exact on an object, no
division by a well that may be 0), and dU/dq = J^T dU/dr for an arm of NQ joints whose hand
and objects live in DIM dimensions; on the way, the object nearest to the hand
(:func:`.equations.closer`). Written once for every arm kind and variant: the hand and J come
from the arm kind (the KIN rows), the objects' points from its ``object_point``.
"""
from __future__ import annotations

from .equations import closer, gradient_weight, potential, well
from .layout import N_MAX


def gradient_block(fam, L, NQ: int, DIM: int, load_p, object_point, store_point):
    """Compile into ``fam`` (a :class:`.jit.Family`) the helper ``gradient(B, n, OX, OY, K)``
    for the rows of ``L`` (a :class:`.layout.Layout`): for each lane, with the hand and its
    Jacobian in the KIN rows and n objects at rows OX, OY (their disc coordinates): U (J) into
    K's U row, dU/dq (J/rad, or J/m for a prismatic joint) into the DU rows, the nearest object
    into K's nearest row; r - m_i stays in the D rows.

    Each object's lane loops read and write only rows at fixed offsets (the one-object rows
    OX1 ... D1, copied from and to object i's rows before and after): a loop that stores at
    ``i * W + j`` and loads elsewhere in the same buffer has a dependence LLVM cannot
    resolve, and it stays scalar. With the copies the loops are SIMD code, the same
    operations, the same bits (docs/PERFORMANCE.md, "The profiles behind goals 1-4")."""
    W = L.W
    PB, KIN, BEST, ACC, SUF, GR, DU, BIAS = L.PB, L.KIN, L.BEST, L.ACC, L.SUF, L.GR, L.DU, \
        L.BIAS
    T2, G, PRE, D, KU, KN = L.T2, L.G, L.PRE, L.D, L.KU, L.KN
    OX1, OY1, OB1, T21, G1, PRE1, D1 = L.OX1, L.OY1, L.OB1, L.T21, L.G1, L.PRE1, L.D1
    NW = N_MAX * W              # from one axis of D to the next

    @fam.helper
    def gradient(B, n, OX, OY, K):
        for j in range(W):
            B[BEST + j], B[ACC + j] = 1e300, 1.0
            B[K + KN * W + j] = 0.0
        for i in range(n):
            fi = float(i)
            for j in range(W):      # object i's rows to the one-object rows
                q = i * W + j
                B[OX1 + j], B[OY1 + j], B[OB1 + j] = B[OX + q], B[OY + q], B[BIAS + q]
            for j in range(W):
                p = load_p(B, PB + j, W)
                store_point(B, D1 + j, W, object_point(B[OX1 + j], B[OY1 + j], p))
                d = B[KIN + j] - B[D1 + j]          # r - m_i, axis by axis
                B[D1 + j] = d
                d2 = d * d
                for c in range(1, DIM):
                    d = B[KIN + c * W + j] - B[D1 + c * W + j]
                    B[D1 + c * W + j] = d
                    d2 = d2 + d * d
                B[BEST + j], B[K + KN * W + j] = closer(d2, B[BEST + j], fi,
                                                        B[K + KN * W + j])
                t2, g = well(d2, B[OB1 + j], p.s_R, p.kappa_R)
                acc = B[ACC + j]
                B[T21 + j], B[G1 + j], B[PRE1 + j] = t2, g, acc
                B[ACC + j] = acc * t2
            for j in range(W):
                q = i * W + j
                B[T2 + q], B[G + q], B[PRE + q] = B[T21 + j], B[G1 + j], B[PRE1 + j]
                for c in range(DIM):
                    B[D + c * NW + q] = B[D1 + c * W + j]
        for j in range(W):
            for c in range(DIM):
                B[GR + c * W + j] = 0.0
            B[SUF + j] = 1.0
        for i in range(n - 1, -1, -1):
            for j in range(W):
                q = i * W + j
                B[T21 + j], B[G1 + j], B[PRE1 + j] = B[T2 + q], B[G + q], B[PRE + q]
                for c in range(DIM):
                    B[D1 + c * W + j] = B[D + c * NW + q]
            for j in range(W):
                w = gradient_weight(B[G1 + j], B[PRE1 + j], B[SUF + j])
                for c in range(DIM):
                    B[GR + c * W + j] = B[GR + c * W + j] + w * B[D1 + c * W + j]
                B[SUF + j] = B[SUF + j] * B[T21 + j]
        for j in range(W):
            p = load_p(B, PB + j, W)
            B[K + KU * W + j] = potential(p.U_m, B[ACC + j])
            for k in range(NQ):        # dU/dq_k = U_m sum_c (dU/dr)_c / U_m J[c, k]
                col = KIN + (DIM + k * DIM) * W + j
                s = B[GR + j] * B[col]
                for c in range(1, DIM):
                    s = s + B[GR + c * W + j] * B[col + c * W]
                B[DU + k * W + j] = p.U_m * s

    return gradient
