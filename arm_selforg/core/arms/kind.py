"""What the kernels take of an arm kind (:class:`Arm`); the kinds are described in
:mod:`arm_selforg.core.arms`."""
from __future__ import annotations


class Arm:
    """An arm kind as the kernels take it: ``name``, ``key`` (the key of its code: compiled
    symbols and cache files carry it, :class:`..jit.Family`), ``module`` (its parameters) and
    the constants and compiled equations of :mod:`arm_selforg.core.arms`, read from
    ``source`` (a module or any object that has them)."""

    ATTRIBUTES = ('NQ', 'DIM', 'COORDINATES', 'SPEEDS', 'kinematics', 'object_point', 'rates',
                  'contact', 'reflect', 'span', 'initial')

    def __init__(self, name: str, key: str, source, module=None):
        self.name, self.key = name, key
        self.module = module if module is not None else source
        for attr in self.ATTRIBUTES:
            setattr(self, attr, getattr(source, attr))

    def __repr__(self):
        return f'<arm {self.name}: {self.NQ} joints, {self.DIM}D>'
