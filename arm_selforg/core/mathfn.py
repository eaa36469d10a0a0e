"""The transcendentals of the model: exp, expm1, tanh, sincos, log -- bound once, for every path.

Every equation of :mod:`.equations` calls these (never ``math.exp`` & co.), so the per-arm
loop, the SIMD loop over a block's lanes, the nodes' stepper and ``NUMBA_DISABLE_JIT=1``
compute the same bits. Why not libm: the libm functions that numba calls from ``math`` are
opaque to LLVM's loop vectoriser, and the pip build of llvmlite has no SVML (``numba -s``:
"llvmlite Using SVML Patched LLVM: False"), so a loop over arms that calls ``math.tanh`` runs
one arm at a time. These replacements are built only from +, -, *, /, sqrt, fused
multiply-add and integer/bit operations, with no branches (range checks are selects), so LLVM
turns a loop over arms into SIMD code.

Two properties the engine relies on:

* **Same bits on every code path.** Every operation used is exactly rounded by IEEE 754
  (no fast-math flags are set, FMA is an explicit ``llvm.fma`` call), so the SIMD body of a
  loop and its scalar remainder give identical results: an arm's numbers do not depend on its
  position in a block nor on the arms beside it. Under ``NUMBA_DISABLE_JIT=1`` the three
  intrinsics (fma and the two bit casts) are plain Python, exactly rounded too.
* **Accurate.** Range reduction by Cody-Waite with FMA, Taylor polynomials of degree 13 (exp),
  15/16 (sin/cos) on the reduced interval: a few ulp of the correctly rounded value
  (``test/test_core_kernels.py`` checks against ``math`` at < 4 ulp, usually <= 1). sin/cos
  keep that accuracy for |x| < ~1e6 rad; beyond it the reduction slowly loses digits (arm
  angles stay far below that).
"""
from __future__ import annotations

import math
import platform
import struct
from fractions import Fraction

import numpy as np
from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

from .jit import DISABLED, equation, entry

if DISABLED:        # plain Python, same bits: exactly rounded fma, bit casts through struct
    def fma(a, b, c):
        """a * b + c with one rounding."""
        if math.isfinite(a) and math.isfinite(b) and math.isfinite(c):
            return float(Fraction(a) * Fraction(b) + Fraction(c))
        return a * b + c

    def _f64_bits(x):
        return struct.unpack('<q', struct.pack('<d', x))[0]

    def _bits_f64(i):
        """int64 arithmetic wraps around in compiled code (NaN and inf inputs): here too."""
        return struct.unpack('<d', struct.pack('<Q', i & 0xFFFFFFFFFFFFFFFF))[0]
else:
    @intrinsic
    def fma(typingctx, a, b, c):
        """a * b + c with one rounding (``llvm.fma.f64``; an FMA instruction on this CPU)."""
        sig = types.float64(types.float64, types.float64, types.float64)

        def codegen(context, builder, signature, args):
            dbl = ir.DoubleType()
            fn = builder.module.declare_intrinsic('llvm.fma', [dbl],
                                                  ir.FunctionType(dbl, [dbl, dbl, dbl]))
            return builder.call(fn, args)
        return sig, codegen

    @intrinsic
    def _f64_bits(typingctx, x):
        """The IEEE bits of a float64 as int64."""
        sig = types.int64(types.float64)

        def codegen(context, builder, signature, args):
            return builder.bitcast(args[0], ir.IntType(64))
        return sig, codegen

    @intrinsic
    def _bits_f64(typingctx, i):
        """The float64 whose IEEE bits are the int64 ``i``."""
        sig = types.float64(types.int64)

        def codegen(context, builder, signature, args):
            return builder.bitcast(args[0], ir.DoubleType())
        return sig, codegen


_MAGIC = 6755399441055744.0            # 1.5 * 2**52: x + MAGIC - MAGIC rounds x to an integer
_MAGIC_BITS = 0x4338000000000000
_LOG2E = 1.4426950408889634
_LN2_HI = 0.6931471803691238            # ln 2 split for Cody-Waite: hi has 32 significant bits
_LN2_LO = 1.9082149292705877e-10
_EXP_CLAMP = 708.0


@equation
def _expm1_reduced(x):
    """(k, 2**k, expm1(r)) with x = k ln2 + r, |r| <= ln2/2, for |x| <= 708."""
    t = x * _LOG2E + _MAGIC
    k = t - _MAGIC
    ik = _f64_bits(t) - _MAGIC_BITS               # the integer k
    two_k = _bits_f64((ik + 1023) << 52)
    r = fma(-k, _LN2_HI, x)
    r = fma(-k, _LN2_LO, r)
    # expm1(r) = r + r^2 (1/2! + r/3! + ... + r^11/13!)
    p = 1.6059043836821613e-10
    p = fma(p, r, 2.08767569878681e-09)
    p = fma(p, r, 2.505210838544172e-08)
    p = fma(p, r, 2.755731922398589e-07)
    p = fma(p, r, 2.7557319223985893e-06)
    p = fma(p, r, 2.48015873015873e-05)
    p = fma(p, r, 0.0001984126984126984)
    p = fma(p, r, 0.001388888888888889)
    p = fma(p, r, 0.008333333333333333)
    p = fma(p, r, 0.041666666666666664)
    p = fma(p, r, 0.16666666666666666)
    p = fma(p, r, 0.5)
    em1 = fma(p, r * r, r)
    return two_k, em1


@equation
def exp(x):
    """e**x (x clamped to [-708, 708]: no overflow, no subnormal results)."""
    if x > _EXP_CLAMP:
        x = _EXP_CLAMP
    if x < -_EXP_CLAMP:
        x = -_EXP_CLAMP
    two_k, em1 = _expm1_reduced(x)
    return fma(two_k, em1, two_k)


@equation
def expm1(x):
    """e**x - 1, accurate near 0 (x clamped to [-708, 708])."""
    if x > _EXP_CLAMP:
        x = _EXP_CLAMP
    if x < -_EXP_CLAMP:
        x = -_EXP_CLAMP
    two_k, em1 = _expm1_reduced(x)
    return fma(two_k, em1, two_k - 1.0)


@equation
def tanh(x):
    """tanh(x) = e / (e + 2) with e = expm1(2|x|), sign restored (|x| > 20 gives +-1,
    |x| < 1e-9 gives x)."""
    ax = abs(x)
    tiny = ax < 1e-9            # tanh(x) = x in double; and no subnormal r^2 in expm1 below
    if ax > 20.0:
        ax = 20.0
    if tiny:
        ax = 1e-9
    e = expm1(2.0 * ax)
    t = e / (e + 2.0)
    if tiny:
        t = abs(x)
    return -t if x < 0.0 else t


_TWO_OVER_PI = 0.6366197723675814
_PIO2_1 = 1.5707963267341256            # pi/2 in three parts (Cody-Waite, 33 + 33 + 53 bits)
_PIO2_2 = 6.077100506303966e-11
_PIO2_3 = 2.0222662487959506e-21


@equation
def sincos(x):
    """(sin x, cos x) from one reduction x = k pi/2 + r, |r| <= pi/4."""
    t = x * _TWO_OVER_PI + _MAGIC
    k = t - _MAGIC
    q = _f64_bits(t) - _MAGIC_BITS                 # k as an integer; quadrant = k mod 4
    r = fma(-k, _PIO2_1, x)
    r = fma(-k, _PIO2_2, r)
    r = fma(-k, _PIO2_3, r)
    r2 = r * r
    # sin r = r + r^3 (-1/3! + r^2/5! - ... + r^12/15!)
    s = -7.647163731819816e-13
    s = fma(s, r2, 1.6059043836821613e-10)
    s = fma(s, r2, -2.505210838544172e-08)
    s = fma(s, r2, 2.7557319223985893e-06)
    s = fma(s, r2, -0.0001984126984126984)
    s = fma(s, r2, 0.008333333333333333)
    s = fma(s, r2, -0.16666666666666666)
    s = fma(s * r2, r, r)
    # cos r = 1 - r^2/2 + r^4 (1/4! - r^2/6! + ... + r^12/16!)
    c = 4.779477332387385e-14
    c = fma(c, r2, -1.1470745597729725e-11)
    c = fma(c, r2, 2.08767569878681e-09)
    c = fma(c, r2, -2.755731922398589e-07)
    c = fma(c, r2, 2.48015873015873e-05)
    c = fma(c, r2, -0.001388888888888889)
    c = fma(c, r2, 0.041666666666666664)
    c = fma(c, r2 * r2, 1.0 - 0.5 * r2)
    odd = (q & 1) != 0
    sin_x = c if odd else s
    cos_x = s if odd else c
    if (q & 2) != 0:
        sin_x = -sin_x
    if ((q + 1) & 2) != 0:
        cos_x = -cos_x
    return sin_x, cos_x


_SQRT2 = 1.4142135623730951
_MANTISSA = 0x000FFFFFFFFFFFFF
_ONE_BITS = 0x3FF0000000000000


@equation
def log(x):
    """Natural logarithm of a positive normal x (the uniforms of :mod:`.noise`): x = 2**e m
    with m in [sqrt(2)/2, sqrt(2)), log m = 2 artanh(s), s = (m - 1)/(m + 1), |s| < 0.172."""
    bits = _f64_bits(x)
    e = (bits >> 52) - 1023
    m = _bits_f64((bits & _MANTISSA) | _ONE_BITS)          # in [1, 2)
    big = m > _SQRT2
    m = 0.5 * m if big else m                               # exact
    fe = float(e + 1) if big else float(e)
    s = (m - 1.0) / (m + 1.0)                               # m - 1 exact (Sterbenz)
    z = s * s
    # 2 artanh(s) = 2 s (1 + z/3 + z^2/5 + ... + z^10/21)
    q = 1.0 / 21.0
    q = fma(q, z, 1.0 / 19.0)
    q = fma(q, z, 1.0 / 17.0)
    q = fma(q, z, 1.0 / 15.0)
    q = fma(q, z, 1.0 / 13.0)
    q = fma(q, z, 1.0 / 11.0)
    q = fma(q, z, 1.0 / 9.0)
    q = fma(q, z, 1.0 / 7.0)
    q = fma(q, z, 1.0 / 5.0)
    q = fma(q, z, 1.0 / 3.0)
    t = 2.0 * s
    log_m = fma(t * z, q, t)
    return fma(fe, _LN2_HI, fma(fe, _LN2_LO, log_m))


@equation
def sqrt(x):
    """Square root (exactly rounded by IEEE 754 on every path)."""
    return math.sqrt(x)


# --- subnormals ---------------------------------------------------------------------------
# An arm resting exactly on a fixed object drives distances, T(R)^2 and U into the subnormal
# range; x86 then takes a ~100-cycle microcode assist for every SIMD instruction touching one
# lane of them. Every entry point of the kernels therefore runs with FTZ/DAZ set on the thread
# that advances an arm (subnormals read and written as zero: differences below 1e-308, far
# under every tolerance) and restores MXCSR on exit.
_FTZ_DAZ = 0x8040

if platform.machine().lower() in ('x86_64', 'amd64') and not DISABLED:
    @intrinsic
    def _mxcsr(typingctx):
        sig = types.int32()

        def codegen(context, builder, signature, args):
            slot = cgutils.alloca_once(builder, ir.IntType(32))
            fn = builder.module.declare_intrinsic(
                'llvm.x86.sse.stmxcsr', fnty=ir.FunctionType(ir.VoidType(), [slot.type]))
            builder.call(fn, [slot])
            return builder.load(slot)
        return sig, codegen

    @intrinsic
    def _set_mxcsr(typingctx, value):
        sig = types.void(types.int32)

        def codegen(context, builder, signature, args):
            slot = cgutils.alloca_once(builder, ir.IntType(32))
            builder.store(args[0], slot)
            fn = builder.module.declare_intrinsic(
                'llvm.x86.sse.ldmxcsr', fnty=ir.FunctionType(ir.VoidType(), [slot.type]))
            builder.call(fn, [slot])
            return context.get_dummy_value()
        return sig, codegen

    @entry
    def flush_subnormals_on():
        """Set FTZ/DAZ for this thread; returns the previous MXCSR for :func:`restore`."""
        old = _mxcsr()
        _set_mxcsr(old | _FTZ_DAZ)
        return old

    @entry
    def restore(old):
        _set_mxcsr(old)
else:       # other CPUs and plain Python: subnormals stay (slower, and not bit for bit)
    @entry
    def flush_subnormals_on():
        return np.int32(0)

    @entry
    def restore(old):
        pass
