"""Arm kinds: what the kernels need of an arm, one module (or one URDF chain) each.

An arm kind gives the compiled kernels (:mod:`..kernels`) everything that depends on the
arm; nothing else in the core knows how many joints an arm has or where its hand is:

* ``NQ`` joints and the dimension ``DIM`` of the space of the hand and the objects;
* ``COORDINATES``, ``SPEEDS`` -- names of the joint positions and of Eq. (5)'s velocities;
* ``kinematics(q, p)`` -- the hand r (DIM) and the Jacobian dr/dq column by column (DIM NQ),
  one flat tuple; q is the tuple of NQ joint positions, p the kernel's parameter tuple;
* ``object_point(x, y, p)`` -- the point (DIM) of an object at (x, y) in its disc;
* ``rates(q, v, f, dU, kin, p)`` -- Eq. (5) joint by joint, (dq/dt ..., dv/dt ...), with
  dU = dU/dq (NQ) and ``kin`` as above; a kind with limits keeps them here;
* ``contact(q, kin, p)`` -- 1 when the state touches a limit (counted per run), else 0;
* ``span(p)`` -- the range (m) of the histogram of the hand-object distances;
* ``initial(params)`` -- the joint positions and velocities at t = 0;
* ``name`` and ``key`` -- the kind's name and the key of its code (compiled symbols and
  cache files carry it, :class:`..jit.Family`).
"""
from __future__ import annotations

from functools import lru_cache

from ..jit import source_hash
from . import planar as _planar


class Arm:
    """An arm kind as the kernels take it (see the module docstring)."""

    def __init__(self, name: str, key: str, source):
        self.name, self.key = name, key
        for attr in ('NQ', 'DIM', 'COORDINATES', 'SPEEDS', 'kinematics', 'object_point',
                     'rates', 'contact', 'span', 'initial'):
            setattr(self, attr, getattr(source, attr))

    def __repr__(self):
        return f'<arm {self.name}: {self.NQ} joints, {self.DIM}D>'


@lru_cache(maxsize=None)
def planar() -> Arm:
    """The paper's planar 2-joint arm (:mod:`.planar`)."""
    return Arm(_planar.NAME, source_hash([_planar.__file__]), _planar)


def of(params) -> Arm:
    """The arm kind of a parameter set."""
    return planar()
