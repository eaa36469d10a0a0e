"""The paper's arm (an arm kind): two joints in a plane, Eqs. (1)-(2), and Eq. (5) per angle.

The hand is r = (r1, r2) in the plane of the objects' disc; the angles are alpha (shoulder)
and beta (elbow, measured as in the paper's Fig. 1). The joints are unbounded: the paper's
arm has no limits, and neither does this kind (a URDF chain has them: :mod:`.chain`).
What an arm kind defines is in :mod:`arm_selforg.core.arms`.
"""
from __future__ import annotations

import sys
from functools import lru_cache

import numpy as np

from ..equations import joint_rates
from ..jit import entry, equation, source_hash
from ..mathfn import sincos
from ..params import Spec
from .kind import Arm

NAME = 'planar'
NQ = 2
"""Joints: alpha, beta."""
DIM = 2
"""The hand and the objects live in the plane."""
COORDINATES = ('alpha', 'beta')
SPEEDS = ('v_alpha', 'v_beta')
"""The state's names in traces: the angles (rad), then Eq. (5)'s velocities (rad/s)."""
_LENGTH = "the derived s_R = sqrt(3/n) L/2 divides: L >= 2 mm keeps it >= 1e-4 m (s_R's bound)"
PARAMETERS = (
    Spec('l1', 'm', 'upper arm length', 'Parameters', lo=1e-3, hi=100.0, why=_LENGTH),
    Spec('l2', 'm', 'forearm length', 'Parameters', lo=1e-3, hi=100.0, why=_LENGTH),
    # the initial state (the paper gives none)
    Spec('alpha0', 'rad', 'initial angle alpha', 'docs/CHOICES.md', lo=-1e3, hi=1e3),
    Spec('beta0', 'rad', 'initial angle beta', 'docs/CHOICES.md', lo=-1e3, hi=1e3),
    Spec('v_alpha0', 'rad/s', 'initial v_alpha', 'docs/CHOICES.md', lo=-1e3, hi=1e3),
    Spec('v_beta0', 'rad/s', 'initial v_beta', 'docs/CHOICES.md', lo=-1e3, hi=1e3),
)
"""This kind's parameters (Spec rows, as a variant's); their values in config/model.yaml."""
PARAMETERS = {s.name: s for s in PARAMETERS}


def reach(values) -> float:
    """L = l1 + l2 (m), the reach of the arm."""
    return values['l1'] + values['l2']


def check(values) -> None:
    """No rule ties this kind's parameters together."""


@lru_cache(maxsize=None)
def arm() -> Arm:
    """This kind as the kernels take it (one object: the kernels are cached by it)."""
    return Arm(NAME, source_hash([__file__]), sys.modules[__name__])


def kind(params) -> Arm:
    """The arm of ``params`` for the kernels: always :func:`arm`."""
    return arm()


# --- Eqs. (1)-(2): kinematics -----------------------------------------------------------------
@equation
def hand(alpha, beta, l1, l2):
    """The hand r = (r1, r2) (m) and the Jacobian dr/d(alpha, beta) (m/rad), Eqs. (1)-(2).

    Returns (r1, r2, dr1/dalpha, dr2/dalpha, dr1/dbeta, dr2/dbeta): the hand, then the
    Jacobian column by column, as every arm kind's :func:`kinematics`."""
    sa, ca = sincos(alpha)
    sba, cba = sincos(beta - alpha)
    r1 = l1 * ca - l2 * cba
    r2 = l1 * sa + l2 * sba
    return r1, r2, -l1 * sa - l2 * sba, l1 * ca - l2 * cba, l2 * sba, l2 * cba


@equation
def elbow(alpha, l1):
    """The elbow, the end of the upper arm (m): the first term of Eqs. (1)-(2)."""
    sa, ca = sincos(alpha)
    return l1 * ca, l1 * sa


@equation
def kinematics(q, p):
    """The hand and its Jacobian at the angles q = (alpha, beta): :func:`hand`."""
    return hand(q[0], q[1], p.l1, p.l2)


@equation
def object_point(x, y, p):
    """Object at (x, y) of the disc: the same point of the plane (m)."""
    return x, y


@equation
def rates(q, v, f, dU, kin, p):
    """Eq. (5) for both angles: (d alpha/dt, d beta/dt, d v_alpha/dt, d v_beta/dt)."""
    da, dva = joint_rates(v[0], f, dU[0], p.kappa_v, p.s_v)
    db, dvb = joint_rates(v[1], f, dU[1], p.kappa_v, p.s_v)
    return da, db, dva, dvb


@equation
def contact(q, kin, p):
    """Limit contacts of a state: none, the paper's arm has no limits."""
    return 0


@equation
def reflect(q, v, kin, p):
    """The velocities at the start of a step: unchanged, the paper's arm has no limits (its
    angles turn round freely)."""
    return v


@equation
def span(p):
    """The largest hand-object distance the histogram of R_i covers (m): r_area + L."""
    return p.r_area + p.l1 + p.l2


def initial(params) -> tuple[tuple, tuple]:
    """The angles and velocities at t = 0 (rad, rad/s)."""
    return (params.alpha0, params.beta0), (params.v_alpha0, params.v_beta0)


@entry
def _points(alpha, beta, l1, l2, out):
    for k in range(alpha.shape[0]):
        out[0, k], out[1, k] = elbow(alpha[k], l1)
        r = hand(alpha[k], beta[k], l1, l2)
        out[2, k], out[3, k] = r[0], r[1]


def points(params, Q) -> np.ndarray:
    """The arm as drawn (frames, 3, 3) (m): the base, the elbow and the hand in the plane
    z = 0, at the angles Q (frames, 2) = (alpha, beta) (the animation)."""
    Q = np.asarray(Q, dtype=float)
    ex, ey, hx, hy = arm_points(Q[:, 0], Q[:, 1], params.l1, params.l2)
    zero = np.zeros_like(ex)
    return np.stack([np.stack([zero, zero, zero], -1), np.stack([ex, ey, zero], -1),
                     np.stack([hx, hy, zero], -1)], axis=1)


def arm_points(alpha, beta, l1: float, l2: float):
    """Elbow and hand positions (m) of arrays of joint angles, Eqs. (1)-(2): (ex, ey, hx, hy),
    for the figures and the animation."""
    alpha, beta = np.ascontiguousarray(alpha, float), np.ascontiguousarray(beta, float)
    out = np.empty((4, alpha.shape[0]))
    _points(alpha, beta, float(l1), float(l2), out)
    return out[0], out[1], out[2], out[3]
