"""The model driving a physical arm, headless (no ROS): the controller's external-arm loop.

Each step does what ``controller`` does with ``arm_interface: external``: the measured joint
positions replace the model's coordinates, the model takes one step
(:class:`~arm_selforg.core.stepper.Stepper`) with the objects of that step, and the joint
velocities of the state the step started from (the paper's arm: (T(v_alpha), -T(v_beta));
:mod:`arm_selforg.graph.joints`), clamped last to the URDF's limits as the controller does,
are commanded to the plant, which then advances one dt (:class:`.mujoco_arm.MujocoArm`, the
arm's own URDF). Eq. (9) and the episodes are tracked as in the engine.
"""
from __future__ import annotations

import math
import time

import numpy as np

from ..core.following import FollowingTracker, criterion_of
from ..core.objects import ObjectStream
from ..core.params import Params
from ..core.stability import limit_of, runaway_step
from ..graph.joints import joints_of, robot_description
from .mujoco_arm import MujocoArm, PlantConfig, PlantError


def plant_of(params: Params, cfg: PlantConfig, period: float, q0=None, joints=None):
    """The :class:`MujocoArm` of the model's arm: its URDF (``cfg.urdf`` if given), its joints
    (or ``joints``, a command order), at the model's initial state (or ``q0``, joint
    positions in the order of ``joints``)."""
    from ..core import arms
    arm = joints_of(params)
    names = tuple(joints) if joints else arm.names
    if q0 is None:
        model_q = arm.positions(arms.of(params).initial(params)[0])
        q0 = [model_q[arm.names.index(n)] for n in names]
    tip = 'hand' if params.arm == 'planar' else params.tip_link or ''
    return MujocoArm(cfg, q0, period, seed=params.seed, joints=names, tip=tip,
                     urdf=cfg.urdf or robot_description(params))


def run_plant(params: Params, cfg: PlantConfig, steps: int, capacity: int = 0,
              keep_angles: bool = False) -> dict:
    """``steps`` steps of the model on the physical arm; the Eq. (9) numbers, the runaway
    record, the plant's failure (if any), the last guard's clamps and the speed, as a dict
    (``simulate``'s fields); ``keep_angles``: also the model's coordinates measured at the
    start of every step (rad; the paper's arm: alpha, beta)."""
    from ..core.stepper import Stepper
    arm = Stepper(params)
    joints = joints_of(params)
    nq = joints.n
    objects = ObjectStream(params)
    plant = plant_of(params, cfg, params.dt)
    tracker = FollowingTracker(params.n_targets, max(capacity, 1), *criterion_of(params))
    f_lim = limit_of(params)
    runaway_at, beyond, failure = 0, 0, ''
    angles = np.zeros((steps if keep_angles else 0, nq))
    clamps = 0
    t0 = time.perf_counter()
    k = 0
    for k in range(steps):
        q, _, _ = plant.measured()
        arm.arm[:nq] = joints.coordinates(q)
        if keep_angles:
            angles[k] = arm.arm[:nq]
        obs = arm.advance(objects.tx, objects.ty, objects.vx, objects.vy)   # RK4 uses them
        if obs is None:
            failure = f'step {k}: the model gave non-finite numbers'
            break
        rates = obs.joint_speeds                # at the step's start
        tracker.observe(obs.U, obs.f, obs.v_arm, obs.nearest, params.E_t, params.v_tar_max)
        runaway_at, beyond = runaway_step(runaway_at, beyond, k, obs.f, f_lim)
        command, clamped = joints.clamp(q, joints.velocities(rates), params.dt)
        clamps += bool(clamped)
        try:
            plant.step(command)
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
            'plant_failure': failure, 'clamps': clamps, 'limit_steps': arm.limit_steps,
            'wall_s': wall,
            'steps_per_s': k / wall if wall > 0 else math.nan,
            **({'angles': angles[:k]} if keep_angles else {})}
