"""The ``controller/internals`` row: everything Eq. (9) and the figures need, per step.

One ``std_msgs/Float64MultiArray`` per step, its ``layout.dim[0].label`` the comma-separated
field names (PlotJuggler and Foxglove show them), ``data`` the values in that order:

    t (s), step, U (J), f (1/s), v_arm (m/s), E_t (J), v_tar_max (m/s), nearest,
    f_limit (1/s), hand_x, hand_y, hand_z (m, base frame), the variant's state (its names,
    e.g. f0 for ED), then R_0 ... R_{n-1} (m)

E_t, v_tar_max and f_limit (the scheme's stability limit, :mod:`arm_selforg.core.stability`)
are the controller's values at that step, so the metrics node and a bag's analysis evaluate
Eq. (9) and the runaway check with the values in force, also after a live parameter change.
The hand is where the hand is at the start of the step (the paper's planar arm: z = 0), so a
bag's rows alone draw the hand's path of any arm.
Rows of bags recorded before f_limit or the hand existed (labels without them) decode with
f_limit, and the hand, NaN; the fields after them keep their indices in every version.
:func:`encode` is the one writer (controller), :class:`Decoder` the one reader (metrics node,
``analyze``, ``animate``, tests).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

FIXED = ('t', 'step', 'U', 'f', 'v_arm', 'E_t', 'v_tar_max', 'nearest', 'f_limit',
         'hand_x', 'hand_y', 'hand_z')
EARLIER = (FIXED[:9], FIXED[:8])
"""The fixed fields of rows recorded before the hand (9), and before f_limit (8), was added."""
NAN3 = (math.nan,) * 3


class InternalsError(ValueError):
    """A row that cannot be read: wrong layout, length or values (the reason says which)."""


def labels(state_names: Sequence[str], n: int) -> list[str]:
    """The field names of a row for a variant with ``state_names`` and ``n`` objects."""
    return list(FIXED) + list(state_names) + [f'R_{i}' for i in range(n)]


def encode(t, step, U, f, v_arm, E_t, v_tar_max, nearest, state, distances, *,
           f_limit, hand) -> list[float]:
    """The row's values, in :func:`labels` order (``hand``: x, y, z in m)."""
    return [float(t), float(step), float(U), float(f), float(v_arm), float(E_t),
            float(v_tar_max), float(nearest), float(f_limit), *map(float, hand),
            *map(float, state), *map(float, distances)]


@dataclass(frozen=True)
class Row:
    """One decoded row."""

    t: float
    step: int
    U: float
    f: float
    v_arm: float
    E_t: float
    v_tar_max: float
    nearest: int
    f_limit: float      # NaN in rows recorded before it existed
    state: tuple
    distances: tuple
    hand: tuple = NAN3  # (x, y, z) m; NaN in rows recorded before it existed


class Decoder:
    """Reads rows whose labels it learns from the messages (one label string per layout)."""

    def __init__(self):
        self._label = None
        self.state_names: tuple = ()
        self.n = 0
        self.fixed = len(FIXED)

    def layout(self, label: str) -> None:
        """Take a row label; InternalsError when it lacks a field."""
        if label == self._label:
            return
        names = [s.strip() for s in (label or '').split(',')]
        for known in (FIXED, *EARLIER):
            if tuple(names[:len(known)]) == known:
                fixed = len(known)
                break
        else:
            raise InternalsError(f'internals label {label!r}: expected it to start with '
                                 f'{", ".join(FIXED)}')
        rest = names[fixed:]
        n = sum(1 for s in rest if s.startswith('R_'))
        if rest[len(rest) - n:] != [f'R_{i}' for i in range(n)] or n == 0:
            raise InternalsError(f'internals label {label!r}: expected the distances '
                                 'R_0, R_1, ... last')
        self._label, self.state_names, self.n = label, tuple(rest[:len(rest) - n]), n
        self.fixed = fixed

    def decode(self, data: Sequence[float], label: str | None = None) -> Row:
        """The row of ``data`` (with ``label``, or the last one learnt)."""
        if label:
            self.layout(label)
        if self._label is None:
            raise InternalsError('internals row without a label')
        nf = self.fixed
        width = nf + len(self.state_names) + self.n
        if len(data) != width:
            raise InternalsError(f'internals row has {len(data)} values, expected {width} '
                                 f'({self._label})')
        if not all(math.isfinite(v) for v in data):
            raise InternalsError('internals row holds a non-finite value')
        t, step, U, f, v_arm, E_t, v_tar_max, nearest = (data[i] for i in range(8))
        f_limit = data[8] if nf > 8 else math.nan
        hand = tuple(data[9:12]) if nf == len(FIXED) else NAN3
        if not 0 <= nearest < self.n or nearest != int(nearest):
            raise InternalsError(f'internals nearest object {nearest} outside 0..{self.n - 1}')
        if step != int(step) or step < 0:
            raise InternalsError(f'internals step {step} is not a step index')
        ns = len(self.state_names)
        return Row(t, int(step), U, f, v_arm, E_t, v_tar_max, int(nearest), f_limit,
                   tuple(data[nf:nf + ns]), tuple(data[nf + ns:]), hand)
