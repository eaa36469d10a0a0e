"""Arm kinds: what the kernels need of an arm, one module each (the paper's planar arm,
:mod:`.planar`; a serial chain read from a URDF, :mod:`.chain`).

Nothing else in the core knows how many joints an arm has or where its hand is. A kind's
module defines, like a variant's (:mod:`..variants`):

* ``NAME`` (the value of the parameter ``arm``), ``PARAMETERS`` (its Spec rows, by name),
  ``reach(values)`` (the arm's L, m: s_R and r_area derive from it), ``check(values)`` and
  ``kind(params)`` -- the :class:`.kind.Arm` the kernels take, which has:
* ``NQ`` joints and the dimension ``DIM`` of the space of the hand and the objects;
* ``COORDINATES``, ``SPEEDS`` -- names of the joint positions and of Eq. (5)'s velocities;
* ``kinematics(q, p)`` -- the hand r (DIM) and the Jacobian dr/dq column by column (DIM NQ),
  one flat tuple; q is the tuple of NQ joint positions, p the kernel's parameter tuple;
* ``object_point(x, y, p)`` -- the point (DIM) of an object at (x, y) of its disc;
* ``rates(q, v, f, dU, kin, p)`` -- Eq. (5) joint by joint, (dq/dt ..., dv/dt ...), with
  dU = dU/dq (NQ) and ``kin`` as above; a kind with limits keeps them here;
* ``contact(q, kin, p)`` -- 1 when the state touches a limit (counted per run), else 0;
* ``reflect(q, v, kin, p)`` -- the velocities (NQ) at the start of a step: a kind with limits
  reflects the joints' velocities off them here, as the objects reflect off their disc's edge;
* ``span(p)`` -- the range (m) of the histogram of the hand-object distances;
* ``initial(params)`` -- the joint positions and velocities at t = 0.
"""
from __future__ import annotations

from ..names import ARM_KINDS
from ..params import ParameterError
from . import planar as _planar
from .kind import Arm

__all__ = ['Arm', 'module', 'of', 'planar']

_MODULES = {_planar.NAME: _planar}


def module(name):
    """The module of the arm kind ``name`` (the parameter ``arm``)."""
    if name == 'chain' and 'chain' not in _MODULES:
        from . import chain
        _MODULES['chain'] = chain
    if name not in _MODULES:
        raise ParameterError(f"parameter 'arm' = {name!r}: allowed {', '.join(ARM_KINDS)}")
    return _MODULES[name]


def planar() -> Arm:
    """The paper's planar 2-joint arm (:mod:`.planar`)."""
    return _planar.arm()


def of(params) -> Arm:
    """The arm kind of a parameter set, as the kernels take it."""
    return params.arm_module.kind(params)
