"""``plant``: the model through a physical arm -- what inertia, bandwidth, torque limits,
latency and sensor noise do to following and switching.

The seam's loop headless (:func:`arm_selforg.plant.loop.run_plant`): the MuJoCo arm of the
model's URDF with velocity actuators (:mod:`arm_selforg.plant.mujoco_arm`), the model's
joint positions replaced by the measured ones before each step, the joint velocities commanded.
ED, TP and AT on the kinematic arm (the engine) against the physical one with the default
actuator, on the paper's arm and on a UR5 and a Panda (their URDFs' masses, inertias and
effort limits, gravity compensated); then, on the paper's arm, ED against one actuator
property at a time. Breakdown: the first swept value where P_close (following) or P_new
(switching) falls below half of its kinematic value.
"""
from __future__ import annotations

from dataclasses import asdict, replace

import numpy as np

from ..core.config import preset
from .arms import arm_params, label
from ..graph.parameters import HEADLESS_SETTINGS
from ..plant.mujoco_arm import PlantConfig
from .. import figures as pl
from .machinery.context import pm, run_points, stat
from .machinery.report import table

NAME = 'plant'
TITLE = 'The model through a physical arm (MuJoCo): gain, torque limit, latency, noise'
VARIANTS = ('ED', 'TP', 'AT')
ROBOTS = ('ur5', 'panda')
"""6- and 7-joint arms through the physical plant (their presets, config/<robot>.yaml)."""
SWEEPS = (      # name, unit, values, the bad end ('low': small values hurt)
    ('actuator_gain', 'N m s/rad', (10.0, 30.0, 100.0, 300.0, 1000.0, 3000.0), 'low'),
    ('torque_limit', 'N m', (1.0, 3.0, 10.0, 30.0, 100.0), 'low'),
    ('command_latency', 's', (0.0, 0.01, 0.02, 0.03, 0.05), 'high'),
    ('sensor_noise', 'rad', (0.0, 0.003, 0.01, 0.03, 0.1), 'high'),
)


def default_plant() -> PlantConfig:
    """The physical arm with the defaults of its Spec rows (graph/parameters.PLANT_SETTINGS)."""
    return PlantConfig.from_settings({k: s.default for k, s in HEADLESS_SETTINGS.items()})


def broken(rr, kin: float, key: str) -> bool:
    """A point is broken when ``key``'s mean is below half of ``kin`` or most of its runs ran
    away (f past the scheme's stability limit: the numbers are no longer the model's)."""
    return stat(rr, key)[0] < 0.5 * kin or sum(1 for r in rr if r['runaway']) > len(rr) / 2


def breakdown(values, runs, kin: float, key: str, bad: str) -> str:
    """From the good end of the sweep, the first broken value ('<= v' when small values
    hurt, '>= v' when large ones do)."""
    pairs = list(zip(values, runs))
    for v, rr in (reversed(pairs) if bad == 'low' else pairs):
        if broken(rr, kin, key):
            return f'{"<=" if bad == "low" else ">="} {v:g}'
    return f'none in {values[0]:g}-{values[-1]:g}'


def run(ctx) -> str:
    steps = ctx.steps(60_000, 10_000)
    seeds = ctx.seeds(3, 2)
    base = default_plant()
    points = []
    for v in VARIANTS:
        points.append((preset(v), steps, seeds, {}))
        points.append((preset(v), steps, seeds, {'plant': asdict(base)}))
    robots = ROBOTS if not ctx.quick else ROBOTS[:1]
    robot_variants = VARIANTS if not ctx.quick else VARIANTS[:1]
    robot_at = len(points)
    for robot in robots:
        for v in robot_variants:
            points.append((arm_params(robot, v), steps, seeds, {}))
            points.append((arm_params(robot, v), steps, seeds, {'plant': asdict(base)}))
    sweep_at = {}
    for name, _unit, values, _bad in SWEEPS:
        sweep_at[name] = len(points)
        for x in values:
            plant = asdict(replace(base, **{name: x}))
            points.append((preset('ED'), steps, seeds, {'plant': plant}))
    runs = run_points(ctx, points, 'plant')
    rows, out = [], {'steps': steps, 'seeds': seeds, 'plant': asdict(base), 'variants': {},
                     'sweeps': {}}
    for k, v in enumerate(VARIANTS):
        kin, phy = runs[2 * k], runs[2 * k + 1]
        rows.append([v, pm(*stat(kin, 'p_close')), pm(*stat(phy, 'p_close')),
                     pm(*stat(kin, 'p_new')), pm(*stat(phy, 'p_new')),
                     str(sum(1 for r in phy if r.get('plant_failure'))),
                     f"{sum(1 for r in kin if r['runaway'])} / "
                     f"{sum(1 for r in phy if r['runaway'])}"])
        out['variants'][v] = {'kinematic': [stat(kin, q) for q in ('p_close', 'p_new')],
                              'physical': [stat(phy, q) for q in ('p_close', 'p_new')]}
    robot_rows, out['robots'] = [], {}
    j = robot_at
    for robot in robots:
        for v in robot_variants:
            kin, phy = runs[j], runs[j + 1]
            j += 2
            n_steps = sum(r['steps'] for r in phy)
            robot_rows.append([label(robot), v, pm(*stat(kin, 'p_close')),
                               pm(*stat(phy, 'p_close')), pm(*stat(kin, 'p_new')),
                               pm(*stat(phy, 'p_new')),
                               str(sum(1 for r in phy if r.get('plant_failure'))),
                               f"{sum(r['clamps'] for r in phy) / n_steps:.2%}",
                               f"{sum(r['limit_steps'] for r in phy) / n_steps:.1%}",
                               f"{sum(1 for r in kin if r['runaway'])} / "
                               f"{sum(1 for r in phy if r['runaway'])}"])
            out['robots'][f'{robot} {v}'] = {
                'kinematic': [stat(kin, q) for q in ('p_close', 'p_new')],
                'physical': [stat(phy, q) for q in ('p_close', 'p_new')],
                'clamp_share': sum(r['clamps'] for r in phy) / n_steps,
                'limit_share': sum(r['limit_steps'] for r in phy) / n_steps}
    kin_ed = runs[0]
    kc, kn = stat(kin_ed, 'p_close')[0], stat(kin_ed, 'p_new')[0]
    fig, axes = pl.figure(2, 2, size=(10, 7))
    srows = []
    for j, (name, unit, values, bad) in enumerate(SWEEPS):
        rr = runs[sweep_at[name]:sweep_at[name] + len(values)]
        pc = [stat(r, 'p_close') for r in rr]
        pn = [stat(r, 'p_new') for r in rr]
        out['sweeps'][name] = {'values': list(values), 'p_close': pc, 'p_new': pn}
        ax = axes[j // 2, j % 2]
        x = np.arange(len(values))
        ax.errorbar(x, [p[0] for p in pc], [p[1] for p in pc], fmt='o-', color=pl.BLUE,
                    label='$P_{close}$')
        ax.errorbar(x, [p[0] for p in pn], [p[1] for p in pn], fmt='^-', color=pl.GREEN,
                    label='$P_{new}$')
        ax.axhline(kc, color=pl.BLUE, ls=':', lw=1, label='kinematic arm')
        ax.axhline(kn, color=pl.GREEN, ls=':', lw=1)
        ax.set_xticks(x, [f'{v:g}' for v in values])
        ax.set_xlabel(f'{name} ({unit})')
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
        srows.append([f'{name} ({unit})', ' / '.join(f'{p[0]:.2f}' for p in pc),
                      ' / '.join(f'{p[0]:.2f}' for p in pn),
                      ' / '.join(str(sum(1 for r in x if r['runaway'])) for x in rr),
                      breakdown(values, rr, kc, 'p_close', bad),
                      breakdown(values, rr, kn, 'p_new', bad)])
    fig.suptitle(f'ED on the MuJoCo arm, {len(seeds)} seeds x {steps * 0.01:.0f} s per point; '
                 'bars: seed s.d.; dotted: the kinematic arm', fontsize=10)
    pl.save(fig, ctx.path('plant.png'))
    ctx.write_json('plant.json', out)
    speed = [r['steps_per_s'] for rr in runs for r in rr if 'steps_per_s' in r]
    return '\n'.join([
        '## The model through a physical arm (MuJoCo)', '',
        f'{len(seeds)} seeds x {steps:.0e} steps of dt = 0.01 s per point. The physical arm: '
        'the model\'s URDF compiled by MuJoCo (the paper\'s arm: urdf/arm.urdf, 1 kg, 1 m '
        'links, moving in the horizontal plane), velocity actuators, gravity on and '
        f'compensated through them; defaults gain {base.actuator_gain:g} N m s/rad, torque '
        f'limit the URDF\'s effort limit ({base.torque_limit:g} N m where it has none), joint '
        f'damping {base.joint_damping:g} N m s/rad, physics step {base.physics_timestep:g} s; '
        'the model runs the controller\'s external-arm loop on it, commands clamped last at '
        f'the URDF\'s limits (median {np.median(speed):.3g} steps/s per core). Files: '
        '`plant.png`, `plant.json`.', '',
        table(['variant', 'P_close kinematic', 'P_close physical', 'P_new kinematic',
               'P_new physical', 'plant failures', 'runaway runs kinematic / physical'],
              rows), '',
        'The same on 6- and 7-joint arms (their presets; limit zones: the share of the '
        'physical runs\' steps that started near a joint limit or the table, clamps: of '
        'commands the last guard clamped):', '',
        table(['arm', 'variant', 'P_close kinematic', 'P_close physical', 'P_new kinematic',
               'P_new physical', 'plant failures', 'clamps', 'limit zones',
               'runaway runs kinematic / physical'], robot_rows), '',
        'ED against one property of the physical arm at a time (the others at their '
        'defaults); breakdown = from the good end, the first value where P_close (following) '
        'or P_new (switching) is below half of the kinematic arm\'s, or where most runs ran '
        'away (a weak arm cannot follow the model, U stays above E_t and ED\'s f0 falls past '
        'the scheme\'s stability limit):', '',
        table(['swept', 'P_close', 'P_new', 'runaway runs', 'following breaks at',
               'switching stops at'], srows), '',
        'The stiff-actuator limit (gain 1e5-1e6 N m s/rad, no losses) is the kinematic arm: '
        'the joint angles follow the engine\'s within 1e-3 rad over 10 s and converge as '
        '1/gain (`test/test_plant.py`).'])
