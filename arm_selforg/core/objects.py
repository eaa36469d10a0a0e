"""The moving objects (targets): M-PV and M-CV of the section "Moving objects" (compiled, no ROS).

A velocity is drawn per segment and held for a duration drawn uniformly in [0, t_max]; the
objects stay inside a disc of radius r_area, reflecting at its boundary. The paper's
a = b = 0.001 are displacements per step at dt = 0.01, i.e. a speed of v_max = 0.1 m/s
(its videos: "maximal object velocity 0.1"); t_max = 10 is in time units (s). We keep v_max
and t_max in time units so that a smaller dt describes the same physical motion.

Random numbers are uniform doubles in [0, 1) taken in order from a buffer filled by a numpy
``Generator`` (see :mod:`arm_selforg.core.engine`): every segment takes three (u1, u2, u3).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from .model import M_CV, M_PV, R_AREA, T_MAX, V_MAX, DT

DRAWS_PER_SEGMENT = 3


@njit(cache=True)
def draw_segment(i, vx, vy, left, motion, p, u1, u2, u3):
    """Start a new segment for object i from three uniform numbers."""
    if motion == M_PV:
        speed, angle = p[V_MAX] * u1, 2.0 * math.pi * u2
        vx[i], vy[i] = speed * math.cos(angle), speed * math.sin(angle)
    elif motion == M_CV:
        vx[i], vy[i] = p[V_MAX] * (2.0 * u1 - 1.0), p[V_MAX] * (2.0 * u2 - 1.0)
    else:
        vx[i], vy[i] = 0.0, 0.0
    left[i] = p[T_MAX] * u3


@njit(cache=True)
def move_objects(tx, ty, vx, vy, left, motion, p, rand, cursor):
    """Move every object by one step dt; draw new segments where one ended.

    Returns the new buffer cursor. The caller guarantees that ``rand`` holds at least
    ``DRAWS_PER_SEGMENT * n`` numbers after ``cursor``.
    """
    if motion != M_PV and motion != M_CV:
        return cursor
    h, r_area = p[DT], p[R_AREA]
    for i in range(tx.shape[0]):
        x, y = tx[i] + h * vx[i], ty[i] + h * vy[i]
        r = math.sqrt(x * x + y * y)
        if r > r_area:
            # reflect the velocity at the boundary normal and mirror the position inside
            nx, ny = x / r, y / r
            vn = vx[i] * nx + vy[i] * ny
            vx[i] -= 2.0 * vn * nx
            vy[i] -= 2.0 * vn * ny
            back = 2.0 * r_area - r
            x, y = nx * back, ny * back
        tx[i], ty[i] = x, y
        left[i] -= h
        if left[i] <= 0.0:
            draw_segment(i, vx, vy, left, motion, p, rand[cursor], rand[cursor + 1],
                         rand[cursor + 2])
            cursor += DRAWS_PER_SEGMENT
    return cursor


def initial_objects(params, rng: np.random.Generator):
    """Initial positions (uniform in the disc, or ``target_positions``) and first segments.

    Returns (tx, ty, vx, vy, left) as float arrays of length n_targets.
    """
    from .model import MOTION_CODE, parameter_vector
    n = params.n_targets
    tx, ty = np.zeros(n), np.zeros(n)
    vx, vy, left = np.zeros(n), np.zeros(n), np.zeros(n)
    if params.target_positions:
        pos = np.asarray(params.target_positions, dtype=float).reshape(n, 2)
        tx[:], ty[:] = pos[:, 0], pos[:, 1]
    else:
        for i in range(n):
            u_r, u_phi = rng.random(2)
            r, phi = params.r_area * math.sqrt(u_r), 2.0 * math.pi * u_phi
            tx[i], ty[i] = r * math.cos(phi), r * math.sin(phi)
    motion = MOTION_CODE[params.target_motion]
    if motion in (M_PV, M_CV):
        p = parameter_vector(params)
        for i in range(n):
            u1, u2, u3 = rng.random(3)
            draw_segment(i, vx, vy, left, motion, p, u1, u2, u3)
    return tx, ty, vx, vy, left
