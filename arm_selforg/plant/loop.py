"""The model driving a physical arm, headless (no ROS): the controller's external-arm loop.

Each step does what ``controller`` does with ``arm_interface: external``: the measured joint
angles replace the model's, the model takes one step (:class:`~arm_selforg.core.stepper.
Stepper`) with the objects of that step, and the joint velocities (T(v_alpha), -T(v_beta))
of the state the step started from are commanded to the plant, which then advances one dt
(:class:`.mujoco_arm.MujocoArm`). Eq. (9) and the episodes are tracked as in the engine.
"""
from __future__ import annotations

import math
import time

import numpy as np

from ..core.following import FollowingTracker, criterion_of
from ..core.objects import ObjectStream
from ..core.params import Params
from ..core.stability import limit_of, runaway_step
from ..graph.topics import (angles_from_joint_positions, joint_positions_from_angles,
                            joint_velocities_from_rates)
from .mujoco_arm import MujocoArm, PlantConfig, PlantError


def run_plant(params: Params, cfg: PlantConfig, steps: int, capacity: int = 0,
              keep_angles: bool = False) -> dict:
    """``steps`` steps of the model on the physical arm; the Eq. (9) numbers, the runaway
    record, the plant's failure (if any) and the speed, as a dict (``simulate``'s fields);
    ``keep_angles``: also the measured (alpha, beta) at the start of every step (rad)."""
    from ..core.stepper import Stepper
    arm = Stepper(params)
    objects = ObjectStream(params)
    plant = MujocoArm(cfg, joint_positions_from_angles(params.alpha0, params.beta0),
                      params.dt, seed=params.seed)
    tracker = FollowingTracker(params.n_targets, max(capacity, 1), *criterion_of(params))
    f_lim = limit_of(params)
    runaway_at, beyond, failure = 0, 0, ''
    angles = np.zeros((steps if keep_angles else 0, 2))
    t0 = time.perf_counter()
    k = 0
    for k in range(steps):
        q, _, _ = plant.measured()
        arm.arm[0], arm.arm[1] = angles_from_joint_positions(q[0], q[1])
        if keep_angles:
            angles[k] = arm.arm[0], arm.arm[1]
        rates = arm.joint_speeds()
        obs = arm.advance(objects.tx, objects.ty, objects.vx, objects.vy)   # RK4 uses them
        if obs is None:
            failure = f'step {k}: the model gave non-finite numbers'
            break
        tracker.observe(obs.U, obs.f, obs.v_arm, obs.nearest, params.E_t, params.v_tar_max)
        runaway_at, beyond = runaway_step(runaway_at, beyond, k, obs.f, f_lim)
        try:
            plant.step(joint_velocities_from_rates(*rates))
        except PlantError as exc:
            failure = str(exc)
            k += 1                  # this step was taken and counted
            break
        objects.advance()
    else:
        k = steps
    tracker.finish()
    wall = time.perf_counter() - t0
    return {'p_close': tracker.p_close, 'p_new': tracker.p_new,
            'episodes': tracker.n_episodes, 'steps': k, 'seed': params.seed,
            'variant': params.variant, 'runaway': bool(runaway_at),
            'runaway_t': (runaway_at - 1) * params.dt if runaway_at else math.nan,
            'runaway_share': beyond / k if k else 0.0, 'f_limit': f_lim,
            'plant_failure': failure, 'wall_s': wall,
            'steps_per_s': k / wall if wall > 0 else math.nan,
            **({'angles': angles[:k]} if keep_angles else {})}
