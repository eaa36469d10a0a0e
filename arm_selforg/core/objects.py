"""The objects' start (positions and first segments) and their random numbers (no ROS).

The motion itself, M-PV and M-CV of the section "Moving objects", is
:func:`.equations.move_object` and :func:`.equations.draw_segment`. A velocity is drawn per
segment and held for a duration drawn uniformly in [0, t_max]; the objects stay inside a disc
of radius r_area, reflecting at its boundary. The paper's a = b = 0.001 are displacements per
step at dt = 0.01, i.e. a speed of v_max = 0.1 m/s (its videos: "maximal object velocity
0.1"); t_max = 10 is in time units (s). Both are kept in time units so that a smaller dt
describes the same physical motion.

Random numbers are uniform doubles in [0, 1) taken in order from one
``numpy.random.Generator(PCG64(seed))`` per run: two per object for its start position, then
three per segment (u1, u2, u3).
"""
from __future__ import annotations

import math

import numpy as np

from .equations import draw_segment, move_object, reflect
from .jit import DISABLED, entry, helper
from .mathfn import sincos, sqrt
from .names import FIXED, MOTIONS

DRAWS_PER_SEGMENT = 3


def initial_objects(params, rng: np.random.Generator):
    """Initial positions (uniform in the disc, or ``target_positions``) and first segments.

    Returns (tx, ty, vx, vy, left) as float arrays of length n_targets."""
    n = params.n_targets
    tx, ty = np.zeros(n), np.zeros(n)
    vx, vy, left = np.zeros(n), np.zeros(n), np.zeros(n)
    if params.target_positions:
        pos = np.asarray(params.target_positions, dtype=float).reshape(n, 2)
        tx[:], ty[:] = pos[:, 0], pos[:, 1]
    else:
        for i in range(n):
            u_r, u_phi = rng.random(2)
            r, phi = params.r_area * sqrt(u_r), 2.0 * math.pi * u_phi
            s, c = sincos(phi)           # the kernels' sin/cos: same bits on every machine
            tx[i], ty[i] = r * c, r * s
    motion = MOTIONS.index(params.target_motion)
    if motion != FIXED:
        for i in range(n):
            u1, u2, u3 = rng.random(3)
            vx[i], vy[i], left[i] = draw_segment(motion, params.v_max, params.t_max, u1, u2, u3)
    return tx, ty, vx, vy, left


@helper
def advance_objects(motion, h, r_area, v_max, t_max, tx, ty, vx, vy, left, rand, cursor):
    """Move the objects of one arm by one step h (s); draw new segments where one ended, from
    ``rand[cursor:]`` (the caller guarantees 3 n numbers). Returns the new cursor."""
    if motion == FIXED:
        return cursor
    for i in range(tx.shape[0]):
        tx[i], ty[i], left[i], r = move_object(tx[i], ty[i], vx[i], vy[i], left[i], h)
        if r > r_area:
            tx[i], ty[i], vx[i], vy[i] = reflect(tx[i], ty[i], vx[i], vy[i], r, r_area)
        if left[i] <= 0.0:
            vx[i], vy[i], left[i] = draw_segment(motion, v_max, t_max, rand[cursor],
                                                 rand[cursor + 1], rand[cursor + 2])
            cursor += DRAWS_PER_SEGMENT
    return cursor


step_objects = entry(advance_objects.py_func) if not DISABLED else advance_objects
""":func:`advance_objects` as an entry point called from Python (the targets node)."""


class ObjectStream:
    """The objects of one run advanced one step at a time, with the random numbers in the
    engine's order (the targets node); the same numbers as the arm's objects in the engine."""

    BUFFER = 4096

    def __init__(self, params):
        self.gen = np.random.Generator(np.random.PCG64(params.seed))
        self.tx, self.ty, self.vx, self.vy, self.left = initial_objects(params, self.gen)
        self.rand = self.gen.random(self.BUFFER)
        self.cursor = 0
        self.step = 0
        self.set_params(params)

    def warm_up(self) -> None:
        """Compile (or load from the cache) the step now, on a throw-away copy."""
        ObjectStream(self.params).advance()

    def set_params(self, params) -> None:
        """Use ``params`` (dt, r_area, v_max, t_max, target_motion) from the next step; the number
        of objects stays as constructed. On the targets node only t_max is live (see
        ``arm_selforg/graph/parameters.py``, LIVE); the other motion parameters are read-only
        there."""
        self.params = params
        self.motion = MOTIONS.index(params.target_motion)

    def advance(self) -> None:
        need = DRAWS_PER_SEGMENT * self.tx.shape[0]
        if self.cursor + need > self.rand.shape[0]:
            rest = self.rand.shape[0] - self.cursor     # keep the unread numbers, in order
            self.rand[:rest] = self.rand[self.cursor:]
            self.rand[rest:] = self.gen.random(self.cursor)
            self.cursor = 0
        p = self.params
        self.cursor = int(step_objects(self.motion, p.dt, p.r_area, p.v_max, p.t_max, self.tx,
                                       self.ty, self.vx, self.vy, self.left, self.rand,
                                       self.cursor))
        self.step += 1
