"""Explicit Euler and classical RK4 over a block of lanes: one piece of the kernels.

The state of each lane is NX rows of the block buffer (:class:`.layout.Layout`'s X rows);
``rates(B, n, XB, OX, OY, K, fresh)`` writes its right-hand side at state rows XB, with the
objects at rows OX, OY, into the stage rows K (the kernels' right-hand side; any other
function of that signature, e.g. a test's). The caller has the first stage K1 at X with the
sensed objects at MX, MY; RK4's later stages see the objects moved along their current
velocity by c dt (their motion within the step is straight, section "Moving objects").
"""
from __future__ import annotations

from .names import INTEGRATORS

INTEGRATOR_CODE = {name: code for code, name in enumerate(INTEGRATORS)}
EULER, RK4 = INTEGRATOR_CODE['euler'], INTEGRATOR_CODE['rk4']


def integrator_block(fam, L, NX: int, I_DT: int, rates):
    """Compile into ``fam`` the helper ``integrate(B, n, method)``: X advanced by one step
    of dt (the parameter row I_DT of each lane, s) with the scheme ``method`` (EULER, RK4),
    from K1 = the rates at X (computed by the caller)."""
    W = L.W
    PB, X, XS, K1, KS, KSUM = L.PB, L.X, L.XS, L.K1, L.KS, L.KSUM
    MX, MY, SX, SY, VX, VY = L.MX, L.MY, L.SX, L.SY, L.VX, L.VY

    @fam.helper
    def stage(B, n, c, K):
        """XS = X + c dt K and the sensed objects moved by c dt."""
        for r in range(NX):
            for j in range(W):
                B[XS + r * W + j] = B[X + r * W + j] + c * B[PB + I_DT * W + j] * \
                    B[K + r * W + j]
        for i in range(n):
            for j in range(W):
                q = i * W + j
                B[SX + q] = B[MX + q] + c * B[PB + I_DT * W + j] * B[VX + q]
                B[SY + q] = B[MY + q] + c * B[PB + I_DT * W + j] * B[VY + q]

    @fam.helper
    def integrate(B, n, method):
        """RK4's stages K2, K3, K4 each go to the KS rows in turn (one right-hand side
        compiled for the three: a block's helpers are compiled per row offset, .jit.helper)
        and are summed as they come, X + dt / 6 (((K1 + 2 K2) + 2 K3) + K4): the order of
        the sum written out."""
        if method == EULER:
            for r in range(NX):
                for j in range(W):
                    B[X + r * W + j] = B[X + r * W + j] + B[PB + I_DT * W + j] * \
                        B[K1 + r * W + j]
            return
        stage(B, n, 0.5, K1)
        rates(B, n, XS, SX, SY, KS, True)
        for q in range(NX * W):
            B[KSUM + q] = B[K1 + q] + 2.0 * B[KS + q]
        stage(B, n, 0.5, KS)
        rates(B, n, XS, SX, SY, KS, True)
        for q in range(NX * W):
            B[KSUM + q] = B[KSUM + q] + 2.0 * B[KS + q]
        stage(B, n, 1.0, KS)
        rates(B, n, XS, SX, SY, KS, True)
        for r in range(NX):
            for j in range(W):
                q = r * W + j
                w = B[PB + I_DT * W + j] / 6.0
                B[X + q] = B[X + q] + w * (B[KSUM + q] + B[KS + q])

    return integrate
