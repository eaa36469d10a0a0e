"""Noise on the arm: Langevin noise on its velocities, noise on the sensed object positions.

The paper has none ("With noise being absent, the system is deterministic"; its Discussion:
"our approach is resistant to external noise"); the amplitudes are ours (docs/CHOICES.md,
"Noise"), zero in ``config/model.yaml``. Two parameters (:mod:`.params`):

* ``sigma_v`` (rad/s/sqrt(s)): Eq. (5) becomes dv = (f T(v) - dU/dangle) dt + sigma_v dW
  for v_alpha and v_beta, integrated by Euler-Maruyama: each step adds
  :func:`langevin_increment` = sigma_v sqrt(dt) N(0, 1) to each velocity (RK4: the same
  increment once per step, after the deterministic RK4 update);
* ``sigma_x`` (m): each step the arm senses object i at m_i + sigma_x (N, N) instead of m_i
  (Eqs. (3)-(4) and the nearest object use the sensed positions; the objects move unchanged).

The normal numbers come from a counter-based generator: a hash of (key, step, component)
(splitmix64's finalizer, twice), 53 bits -> a uniform in (0, 1), two uniforms -> two normals by
Box-Muller with :mod:`.mathfn`'s log and sincos. It has no state, so every path (the per-arm
loop, the SIMD lanes, the nodes' stepper, plain Python) draws the same numbers for the same
arm and step, whatever runs beside it. ``key`` is the run's: 53 bits from numpy's SeedSequence
of (noise_seed, seed), so runs with different seeds get independent noise.
"""
from __future__ import annotations

import numpy as np

from .jit import DISABLED, equation
from .mathfn import log, sincos, sqrt

_GOLDEN = -7046029254386353131          # 0x9E3779B97F4A7C15 as int64 (splitmix64)
_M1 = -4658895280553007687              # 0xBF58476D1CE4E5B9
_M2 = -7723592293110705685              # 0x94D049BB133111EB
_LOW34, _LOW37, _LOW33 = (1 << 34) - 1, (1 << 37) - 1, (1 << 33) - 1
_LOW53 = (1 << 53) - 1
_TWO_M53 = 1.0 / 9007199254740992.0     # 2**-53
KEY_BITS = 53
"""Bits of a run's noise key: an integer a double holds exactly (a kernel parameter)."""

if DISABLED:    # Python integers do not wrap: wrap them as the compiled int64 arithmetic does
    def _wrap(i):
        return ((i + (1 << 63)) & ((1 << 64) - 1)) - (1 << 63)
else:
    @equation
    def _wrap(i):
        return i


@equation
def _mix(z):
    """splitmix64's finalizer on int64 (logical shifts as masked arithmetic ones)."""
    z = _wrap((z ^ ((z >> 30) & _LOW34)) * _M1)
    z = _wrap((z ^ ((z >> 27) & _LOW37)) * _M2)
    return z ^ ((z >> 31) & _LOW33)


@equation
def uniform(key, step, c):
    """A uniform number in (0, 1) (never 0: Box-Muller takes its log) for (key, step, c)."""
    z = _mix(_wrap(int(key) + _wrap(int(step) * _GOLDEN)))    # int(): numpy's int64 in Python
    z = _mix(_wrap(z + _wrap((int(c) + 1) * _GOLDEN)))
    return (float((z >> 11) & _LOW53) + 0.5) * _TWO_M53


@equation
def normal_pair(key, step, pair):
    """Two independent standard normal numbers, Box-Muller of the uniforms 2 pair, 2 pair + 1.
    Pair 0: the velocities (v_alpha, v_beta); pair 1 + i: object i's (x, y)."""
    r = sqrt(-2.0 * log(uniform(key, step, 2 * pair)))
    s, c = sincos(6.283185307179586 * uniform(key, step, 2 * pair + 1))
    return r * c, r * s


@equation
def langevin_increment(sigma, dt, z):
    """The Euler-Maruyama increment of sigma dW over one step dt (s): sigma sqrt(dt) z, z a
    standard normal number."""
    return sigma * sqrt(dt) * z


def noise_key(noise_seed: int, seed: int) -> float:
    """A run's key (an integer below 2**53, as a float for the kernels' parameter tuple)."""
    word = np.random.SeedSequence([int(noise_seed), int(seed)]).generate_state(1, np.uint64)[0]
    return float(int(word) & _LOW53)
