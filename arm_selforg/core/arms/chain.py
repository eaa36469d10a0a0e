"""A serial chain read from a URDF (an arm kind): any number of joints in 3D, within limits.

The hand is the chain's tip (plus a tool offset) in the base frame, r = FK(q) in R^3 with
the Jacobian J = dr/dq (:mod:`..chain_kinematics`, compiled with the chain's constants as
literals). The model is the paper's, unchanged where it is written for a vector r: U of
Eq. (3) over |r - m_i| in 3D, dU/dq = J^T dU/dr, Eq. (5) joint by joint, the dissipation of
the variant, Eq. (9) with |v_arm| = |J dq/dt|. The objects move as in the paper inside a
disc of radius r_area, which lies on a table plane: its centre (disc_x, disc_y) at the height
disc_z of the base frame.

The limits of a real arm are kept in Eq. (5)'s joint speeds, not in U, so that the energy
picture of the paper is untouched (docs/CHOICES.md, "Joint limits"):

* speed: dq_k/dt = T_k(v_k) with T_k's bound min(kappa_v, the joint's velocity limit): the
  squashing function of Eq. (4) never exceeds it;
* position: each joint stays inside [lower + joint_margin, upper - joint_margin]: within one
  more margin of either end the speed towards it is scaled by the distance left over the
  margin (1 at the zone's edge, 0 at the bound), so a step of dt never crosses the bound while
  joint_margin >= dt kappa_v (checked);
* floor: within floor_margin of floor_z, each joint speed that lowers the hand (its share
  J_zk dq_k/dt of the hand's vertical speed is < 0) is scaled by the hand's height above
  floor_z over the margin (0 on the floor), the others are kept: the scaling (<= 1) keeps the
  speed bounds and the position gates, on the floor the hand's vertical speed is a sum of
  non-negative shares, and the joints that move the hand up or along the table stay free (a
  gate on all joints at once froze the arm on the table for good: docs/CHOICES.md).

* reflection: the gates alone would hold a joint at its limit for good (there dq_k/dt = 0
  while v_k keeps integrating -dU/dq_k); so at the start of each step the velocities reflect
  off the limits, as the paper's objects off their disc's edge: near the floor each v_k that
  lowers the hand turns round, then near a joint limit (within 2 joint_margin) a v_k towards
  it turns round. |v_k| is kept: the variant's f alone gives or takes energy.

Steps spent in any such zone are counted (the stats' LIMIT_STEPS): a reported figure, not a
silent clamp.
"""
from __future__ import annotations

import math
import os
from functools import lru_cache

import numpy as np

from ..equations import squash
from ..jit import Family, equation
from ..mathfn import sqrt
from ..params import ParameterError, Spec
from ..paths import robot_urdf
from ..urdf import URDFError, joint_limits, read_chain
from .kind import Arm

NAME = 'chain'
DIM = 3
ROBOTS = ('ur5', 'panda', 'xarm7', 'so101')
"""The robots whose URDFs come with the package (urdf/robots/, their licences there)."""

PARAMETERS = {s.name: s for s in (
    Spec('robot_description', '', 'the URDF: one of ' + ', '.join(ROBOTS) + ' (the package\'s '
         'urdf/robots), a file path, or the URDF text itself (as ROS passes it)',
         'docs/CHOICES.md, "Serial chains from a URDF"', 'str'),
    Spec('base_link', '', 'the chain\'s first link (empty: the root of the tree)',
         'docs/CHOICES.md', 'str'),
    Spec('tip_link', '', 'the chain\'s last link, whose origin (plus tool_offset) is the hand '
         '(empty: the end of the only chain)', 'docs/CHOICES.md', 'str'),
    Spec('tool_offset', 'm', 'the hand in the tip link\'s frame: x, y, z (empty: its origin)',
         'docs/CHOICES.md', 'floats'),
    Spec('joint_limits', '', 'a ros2_control joint_limits YAML whose tighter limits apply '
         '(empty: the URDF\'s)', 'docs/CHOICES.md', 'str'),
    Spec('q0', 'rad', 'the joint positions at t = 0, in the chain\'s order (m for a prismatic '
         'joint)', 'docs/CHOICES.md', 'floats'),
    Spec('joint_margin', 'rad', 'each joint stays this far inside its limits; the speed '
         'towards a limit is scaled down within one more margin', 'docs/CHOICES.md, "Joint '
         'limits"', lo=1e-6, hi=1.0,
         why='divides the distance left; >= dt kappa_v is checked: a step must not cross it'),
    Spec('floor_z', 'm', 'the hand stays above this plane of the base frame (the table)',
         'docs/CHOICES.md, "Joint limits"', lo=-100.0, hi=100.0),
    Spec('floor_margin', 'm', 'the hand\'s downward speed is scaled down within this height '
         'above floor_z', 'docs/CHOICES.md, "Joint limits"', lo=1e-6, hi=10.0,
         why='divides the height left'),
    Spec('disc_x', 'm', 'centre of the objects\' disc, x in the base frame',
         'docs/CHOICES.md, "Workspace"', lo=-100.0, hi=100.0),
    Spec('disc_y', 'm', 'centre of the objects\' disc, y in the base frame',
         'docs/CHOICES.md, "Workspace"', lo=-100.0, hi=100.0),
    Spec('disc_z', 'm', 'height of the objects\' disc (its table plane) in the base frame',
         'docs/CHOICES.md, "Workspace"', lo=-100.0, hi=100.0),
)}
"""This kind's parameters; the values of a robot are in its preset (config/ur5.yaml, ...)."""


def description(text: str) -> str:
    """``robot_description`` as a file path or URDF text: a robot's name becomes the path of
    its URDF in the package."""
    return robot_urdf(text) if text in ROBOTS else text


@lru_cache(maxsize=32)
def _chain(text: str, base: str, tip: str, tool: tuple, limits: str):
    chain = read_chain(description(text), base or None, tip or None, tool or (0.0, 0.0, 0.0))
    return joint_limits(limits, chain) if limits else chain


def chain_of(values):
    """The :class:`..urdf.Chain` of a parameter set's values, or ParameterError naming
    ``robot_description`` (or ``joint_limits``) and what is wrong (one line)."""
    tool = tuple(values.get('tool_offset') or ())
    if tool and len(tool) != 3:
        raise ParameterError(f"parameter 'tool_offset' = {list(tool)!r}: allowed x, y, z (3 "
                             'numbers) or empty')
    limits = values.get('joint_limits') or ''
    if limits and not os.path.isfile(limits):
        raise ParameterError(f"parameter 'joint_limits' = {limits!r}: no such file")
    try:
        return _chain(values['robot_description'], values.get('base_link') or '',
                      values.get('tip_link') or '', tool, limits)
    except URDFError as exc:
        raise ParameterError(f"parameter 'robot_description': {exc}") from None


def reach(values) -> float:
    """L, a bound of |r - base| (m) over the joint ranges (:func:`..chain_kinematics.reach`)."""
    from ..chain_kinematics import reach as bound
    return bound(chain_of(values))


def points(params, Q) -> np.ndarray:
    """The arm as drawn (frames, N + 2, 3) (m, base frame): its base, each joint, the hand, at
    the joint positions Q (frames, N) (the figures and the animation)."""
    from ..chain_kinematics import joint_points
    return joint_points(chain_of(params), np.asarray(Q, dtype=float))


def disc_points(values, rings: int = 4, per_ring: int = 16) -> np.ndarray:
    """Points (m, base frame) of the objects' disc: its centre and ``rings`` circles."""
    pts = [(0.0, 0.0)]
    for k in range(1, rings + 1):
        r = values['r_area'] * k / rings
        pts += [(r * math.cos(a), r * math.sin(a))
                for a in np.linspace(0.0, 2 * math.pi, per_ring, endpoint=False)]
    xy = np.array(pts)
    return np.column_stack([values['disc_x'] + xy[:, 0], values['disc_y'] + xy[:, 1],
                            np.full(len(xy), values['disc_z'])])


def check(values) -> None:
    """The chain parses; q0 has a value per joint, inside the limits less the margin; the
    margin is one a step cannot cross; the objects' disc lies above the floor and within the
    arm's reach everywhere (:func:`check_workspace`)."""
    chain = chain_of(values)
    q0 = values.get('q0') or []
    if len(q0) != chain.n:
        raise ParameterError(f"parameter 'q0' has {len(q0)} numbers: allowed exactly one per "
                             f'joint of the chain, {chain.n} ({", ".join(chain.names)})')
    m = values['joint_margin']
    for q, j in zip(q0, chain.joints):
        if j.lower is not None and not j.lower + m <= q <= j.upper - m:
            raise ParameterError(
                f"parameter 'q0': joint {j.name!r} at {q!r} is outside its limits less "
                f"joint_margin: allowed [{j.lower + m!r}, {j.upper - m!r}]")
    step = values['dt'] * values['kappa_v'] if values.get('kappa_v') is not None else 0.0
    if m < step:
        raise ParameterError(f"parameter 'joint_margin' = {m!r} rad is below dt kappa_v = "
                             f'{step!r} rad: one step could cross a limit; allowed >= {step!r}')
    if values['disc_z'] < values['floor_z']:
        raise ParameterError(f"parameter 'disc_z' = {values['disc_z']!r} m lies below "
                             f"floor_z = {values['floor_z']!r} m: the hand could not reach "
                             'the objects')
    check_workspace(chain, values['disc_x'], values['disc_y'], values['disc_z'],
                    values['r_area'], m)


@lru_cache(maxsize=64)
def check_workspace(chain, disc_x, disc_y, disc_z, r_area, margin) -> None:
    """Every point of the objects' disc is reachable within the joint limits less the margin
    (:func:`..chain_kinematics.reachable`, seeded), or ParameterError naming the first that
    is not."""
    from ..chain_kinematics import reachable
    pts = disc_points({'disc_x': disc_x, 'disc_y': disc_y, 'disc_z': disc_z,
                       'r_area': r_area})
    ok = reachable(chain, pts, margin)
    if not ok.all():
        bad = pts[np.flatnonzero(~ok)[0]]
        raise ParameterError(
            f"parameters 'disc_x', 'disc_y', 'disc_z', 'r_area': the point ({bad[0]:.3f}, "
            f'{bad[1]:.3f}, {bad[2]:.3f}) m of the objects\' disc is out of the arm\'s reach '
            f'within its joint limits ({int((~ok).sum())} of {len(pts)} points checked)')


def _rates_source(chain, vmax) -> str:
    """Source of ``rates(q, v, f, dU, kin, p)`` for this chain (module docstring): the joint
    speeds bounded by ``vmax``, the position gates, then the floor's gate on those that
    lower the hand."""
    N = chain.n
    lines = ['def rates(q, v, f, dU, kin, p):',
             '    m = p.joint_margin']
    for k, j in enumerate(chain.joints):
        lines.append(f'    t{k} = squash(v[{k}], min(p.kappa_v, {vmax[k]!r}), p.s_v)')
        gate = (f' * joint_gate(q[{k}], t{k}, {j.lower!r}, {j.upper!r}, m)'
                if j.lower is not None else '')
        lines.append(f'    d{k} = t{k}{gate}')
    lines.append('    g = floor_gate(kin[2], p.floor_z, p.floor_margin)')
    out = [f'd{k} * g if kin[{3 + 3 * k + 2}] * d{k} < 0.0 else d{k}' for k in range(N)] + \
        [f'f * t{k} - dU[{k}]' for k in range(N)]
    lines.append(f'    return ({", ".join(out)})')
    return '\n'.join(lines) + '\n'


def _reflect_source(chain) -> str:
    """Source of ``reflect(q, v, kin, p)``: within floor_margin of the floor each velocity
    that lowers the hand (J_zk v_k < 0) turns round, then within 2 joint_margin of a joint
    limit a velocity towards it turns round (the limits win: the floor's gate still holds)."""
    N = chain.n
    lines = ['def reflect(q, v, kin, p):',
             '    low = kin[2] < p.floor_z + p.floor_margin',
             '    m2 = 2.0 * p.joint_margin']
    for k, j in enumerate(chain.joints):
        lines.append(f'    w{k} = -v[{k}] if low and kin[{3 + 3 * k + 2}] * v[{k}] < 0.0 '
                     f'else v[{k}]')
        if j.lower is not None:
            lines.append(f'    w{k} = -w{k} if (w{k} > 0.0 and q[{k}] > {j.upper!r} - m2) or '
                         f'(w{k} < 0.0 and q[{k}] < {j.lower!r} + m2) else w{k}')
    lines.append(f'    return ({", ".join(f"w{k}" for k in range(N))},)')
    return '\n'.join(lines) + '\n'


def _contact_source(chain) -> str:
    """Source of ``contact(q, kin, p)``: 1 when a joint is in its gate zone or the hand in
    the floor's, else 0."""
    terms = ['kin[2] < p.floor_z + p.floor_margin']
    for k, j in enumerate(chain.joints):
        if j.lower is not None:
            terms.append(f'q[{k}] > {j.upper!r} - 2.0 * p.joint_margin')
            terms.append(f'q[{k}] < {j.lower!r} + 2.0 * p.joint_margin')
    return 'def contact(q, kin, p):\n    return 1 if (' + ' or '.join(terms) + ') else 0\n'


@equation
def joint_gate(q, dq, lower, upper, margin):
    """The share (0..1) of a joint speed dq that is kept at q: towards a limit, the distance
    left to it less the margin, over the margin, clipped to [0, 1] (module docstring)."""
    left = (upper - margin - q) if dq > 0.0 else (q - lower - margin)
    g = left / margin
    return 0.0 if g < 0.0 else (1.0 if g > 1.0 else g)


@equation
def floor_gate(z, floor_z, margin):
    """The share (0..1) kept of a joint speed that lowers the hand (J_zk dq_k/dt < 0) at
    height z: its height above floor_z over the margin, clipped (module docstring)."""
    g = (z - floor_z) / margin
    return 0.0 if g < 0.0 else (1.0 if g > 1.0 else g)


class _Source:
    """The constants and compiled equations of one chain (an :class:`.kind.Arm`'s source)."""

    def __init__(self, chain, fam: Family):
        from ..chain_kinematics import compiled_kinematics, reach as bound
        self.NQ, self.DIM = chain.n, DIM
        self.COORDINATES = chain.names
        self.SPEEDS = tuple(f'v_{n}' for n in chain.names)
        kin = compiled_kinematics(chain, fam)
        vmax = [j.velocity if j.velocity is not None else math.inf for j in chain.joints]
        # squash as a helper, compiled once and called: inlined once per joint (numba's IR
        # then), its tanh's copies were most of a compile (UR5 ED: 88 s, 32 s so)
        scope = {'squash': fam.helper(squash.py_func), 'joint_gate': joint_gate,
                 'floor_gate': floor_gate, 'inf': math.inf, '__name__': __name__}
        exec(_rates_source(chain, vmax), scope)        # noqa: S102 -- the chain's numbers
        exec(_contact_source(chain), scope)            # noqa: S102
        exec(_reflect_source(chain), scope)            # noqa: S102
        self.rates = fam.equation(scope['rates'])
        self.contact = fam.equation(scope['contact'])
        self.reflect = fam.equation(scope['reflect'])
        REACH = bound(chain)

        @fam.equation
        def kinematics(q, p):
            return kin(q)

        @fam.equation
        def object_point(x, y, p):
            return p.disc_x + x, p.disc_y + y, p.disc_z

        @fam.equation
        def span(p):
            """The histogram's range (m): the reach, the disc's centre and its radius."""
            return REACH + sqrt(p.disc_x * p.disc_x + p.disc_y * p.disc_y +
                                p.disc_z * p.disc_z) + p.r_area

        self.kinematics, self.object_point, self.span = kinematics, object_point, span

    @staticmethod
    def initial(params):
        q0 = tuple(float(q) for q in params.q0)
        return q0, (0.0,) * len(q0)


@lru_cache(maxsize=None)
def _arm(chain) -> Arm:
    name = f'chain{chain.n}_{chain.key[:8]}'
    from ..jit import CORE_KEY
    fam = Family(name, f'{CORE_KEY}|{chain.key}')
    import sys
    return Arm(name, fam.key, _Source(chain, fam), sys.modules[__name__])


def kind(params) -> Arm:
    """The arm of ``params`` for the kernels: one per chain (its compiled code is keyed by the
    chain's content, :attr:`..urdf.Chain.key`)."""
    return _arm(chain_of(params))
