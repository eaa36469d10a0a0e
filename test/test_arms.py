"""Arm kinds in the model: a URDF chain (UR5, Panda) run by the engine within its limits, the
paper's arm through the chain path, robot presets composed with variants, bad input.

core/arms/chain.py keeps the limits in Eq. (5)'s joint speeds; here they are checked on every
step of a trace: positions inside [lower + joint_margin, upper - joint_margin], speeds at most
the URDF's velocity limit, the hand above the floor (to the floor gate's linearisation error,
stated below). The runs are short (compiling a 6-7 joint chain's kernels takes minutes on a
loaded 2-core machine), seeded, Euler at the presets' dt.
"""
import math
import os

import numpy as np
import pytest

from arm_selforg.core import config
from arm_selforg.core.arms.chain import chain_of
from arm_selforg.core.chain_kinematics import fk_jacobian
from arm_selforg.core.engine import Ensemble
from arm_selforg.core.params import ParameterError

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
STEPS = 20_000          # 200 s at dt = 0.01: several episodes and limit contacts per arm


def robot(name, variant='ED', **changes):
    prm = config.command_line([os.path.join(ROOT, 'config', f'{name}.yaml')],
                              variant=variant).params
    return prm.replace(**changes) if changes else prm


@pytest.fixture(scope='module', params=['ur5', 'panda'])
def run(request):
    """Four seeds of a robot preset (ED), traced at every step, through the block loop."""
    plist = [robot(request.param, seed=s) for s in range(4)]
    ens = Ensemble(plist, kernel='fast', trace_every=1, trace_rows=STEPS)
    ens.advance(STEPS)
    return request.param, plist, ens, ens.results()


def test_every_joint_stays_inside_its_limits_less_the_margin(run):
    name, plist, _, results = run
    chain = chain_of(plist[0])
    m = plist[0].joint_margin
    for res in results:
        assert not res.nonfinite
        q = res.trace[:, 1:1 + chain.n]
        for k, j in enumerate(chain.joints):
            assert q[:, k].min() >= j.lower + m - 1e-12, (name, j.name, q[:, k].min())
            assert q[:, k].max() <= j.upper - m + 1e-12, (name, j.name, q[:, k].max())


def test_no_joint_moves_faster_than_its_velocity_limit(run):
    """Euler: q(t + dt) - q(t) = dt dq/dt, so the speed of each step is exact."""
    name, plist, _, results = run
    chain = chain_of(plist[0])
    vmax = np.array([min(plist[0].kappa_v, j.velocity) for j in chain.joints])
    fastest = np.zeros(chain.n)
    for res in results:
        dq = np.abs(np.diff(res.trace[:, 1:1 + chain.n], axis=0)) / plist[0].dt
        fastest = np.maximum(fastest, dq.max(axis=0))
        assert (dq <= vmax * (1 + 1e-9)).all(), (name, dq.max(axis=0), vmax)
    assert fastest.max() > 0.5 * vmax.min()     # the arm does move: the bound is met, not idle


def test_the_hand_stays_above_the_floor(run):
    """The floor gate scales the joint speeds by the height left, linearly: one Euler step can
    undershoot by the curvature of FK, O(dt^2 |dq|^2 reach), < 1e-3 m here (stated bound)."""
    name, plist, _, results = run
    chain = chain_of(plist[0])
    for res in results:
        hand, _ = fk_jacobian(chain, res.trace[:, 1:1 + chain.n])
        assert hand[:, 2].min() >= plist[0].floor_z - 1e-3, (name, hand[:, 2].min())


def test_limit_contacts_are_counted(run):
    name, _, _, results = run
    shares = [r.limit_share for r in results]
    assert all(0.0 <= s <= 1.0 for s in shares)
    assert max(shares) > 0.0, name      # 200 s of wandering touch a limit or the floor


def test_the_arm_follows(run):
    """Eq. (9) holds in every seed and each has several following episodes. Before the
    reflection off the limits and s_R from the reach (docs/CHOICES.md), the UR5 and then the
    Panda sat at a limit or on the table with no episode in most seeds."""
    name, _, _, results = run
    assert all(r.p_close > 0.0 for r in results), (name, [r.p_close for r in results])
    assert all(r.n_episodes >= 3 for r in results), (name, [r.n_episodes for r in results])


def test_no_joint_is_held_at_a_limit(run):
    """The velocities reflect off the limits: no seed spends more than a quarter of its steps
    in a limit's zone (with the gates alone a Panda seed spent 99 % there, its v growing to
    1e3)."""
    name, _, _, results = run
    assert max(r.limit_share for r in results) < 0.25, (name, [r.limit_share for r in results])


def test_reflection_turns_round_the_velocities_towards_a_limit():
    """The chain's ``reflect`` (core/arms/chain.py): towards a joint limit within 2
    joint_margin, v_k turns round; near the floor, each v_k that lowers the hand turns round;
    every other v_k, and |v| always, is kept."""
    from arm_selforg.core import arms
    from arm_selforg.core.kernels import build
    from arm_selforg.core.params import kernel_vector
    prm = robot('ur5')
    kind, chain = arms.of(prm), chain_of(prm)
    p = build(prm.variant_module, kind).parameters(*kernel_vector(prm))
    q = np.array(prm.q0, float)
    v = np.linspace(-1.0, 1.0, chain.n) + 0.05
    kin = kind.kinematics(tuple(q), p)
    assert kin[2] > prm.floor_z + prm.floor_margin          # q0: the hand above the floor zone
    assert np.array_equal(kind.reflect(tuple(q), tuple(v), kin, p), v)
    j = chain.joints[2]
    q2 = q.copy()
    q2[2] = j.upper - 1.5 * prm.joint_margin
    for sign in (1.0, -1.0):
        v2 = v.copy()
        v2[2] = sign * 0.7
        out = np.array(kind.reflect(tuple(q2), tuple(v2), kind.kinematics(tuple(q2), p), p))
        assert out[2] == -0.7 and np.array_equal(np.delete(out, 2), np.delete(v2, 2)) \
            if sign > 0 else np.array_equal(out, v2)
    low = list(kin)
    low[2] = prm.floor_z + 0.5 * prm.floor_margin           # the hand in the floor's zone
    out = np.array(kind.reflect(tuple(q), tuple(v), tuple(low), p))
    jz = np.array(low[5::3])
    assert (jz * out >= 0.0).all() and np.array_equal(np.abs(out), np.abs(v))
    assert np.array_equal(out, np.where(jz * v < 0.0, -v, v))


def test_the_steps_hand_and_joint_speeds_are_the_python_paths_on_a_chain():
    """The UR5's step returns the hand and the joint speeds at its start as Stepper.hand and
    joint_speeds give them (before the reflection off the limits), bit for bit, also at the
    steps that start in a limit zone."""
    from arm_selforg.core.objects import ObjectStream
    from arm_selforg.core.stepper import Stepper
    params = robot('ur5', seed=1)
    arm, objects = Stepper(params), ObjectStream(params)
    zero = np.zeros(params.n_targets)
    for k in range(3000):
        hand, speeds = arm.hand(), arm.joint_speeds()
        obs = arm.advance(objects.tx, objects.ty, zero, zero)
        assert (obs.hand, obs.joint_speeds) == (hand, speeds), k
        objects.advance()
    assert len(hand) == 3 and len(speeds) == 6 and arm.limit_steps > 0


def test_both_loops_give_the_same_bits_on_a_chain():
    plist = [robot('ur5', seed=s) for s in range(3)]
    a, b = Ensemble(plist, kernel='fast'), Ensemble(plist, kernel='reference')
    a.advance(3000)
    b.advance(3000)
    for x, y in zip(a.results(), b.results()):
        for field in ('stats', 'episodes', 'final_arm', 'final_state'):
            assert np.array_equal(getattr(x, field), getattr(y, field)), field


@pytest.mark.parametrize('integrator', ['euler', 'rk4'])
def test_the_papers_arm_through_the_chain_path_reproduces_the_planar_path(integrator):
    """Item 8: shoulder_joint = alpha, elbow_joint = pi - beta (urdf/arm.urdf), hence
    v_elbow = -v_beta (T is odd); the same trajectory to 1e-9 over 10^3 steps."""
    from arm_selforg.experiments.arms import papers_arm_as_chain
    base = config.preset('ED', integrator=integrator, seed=3)
    chain = papers_arm_as_chain('ED', integrator=integrator, seed=3)
    # the block loop, which other tests compile for both arms too (one arm alone would take
    # the per-arm loop, compiled for the chain by this test only); both loops give the same
    # bits (test_both_loops_give_the_same_bits_on_a_chain)
    a = Ensemble([base], trace_every=1, trace_rows=1000, kernel='fast')
    b = Ensemble([chain], trace_every=1, trace_rows=1000, kernel='fast')
    a.advance(1000)
    b.advance(1000)
    ta, tb = a.results()[0].trace, b.results()[0].trace
    alpha, beta, va, vb = ta[:, 1], ta[:, 2], ta[:, 3], ta[:, 4]
    assert np.abs(tb[:, 1] - alpha).max() < 1e-9
    assert np.abs(tb[:, 2] - (math.pi - beta)).max() < 1e-9
    assert np.abs(tb[:, 3] - va).max() < 1e-9 and np.abs(tb[:, 4] + vb).max() < 1e-9
    assert np.abs(ta[:, 5] - tb[:, 5]).max() < 1e-9     # the variant's state (ED's f0)
    moved = np.abs(alpha - alpha[0]).max() + np.abs(beta - beta[0]).max()
    assert moved > 0.1                                   # the arm did go somewhere


def test_a_robot_preset_composes_with_a_variant():
    tp = robot('ur5', 'TP')
    assert tp.variant == 'TP' and tp.kappa_v == config.preset('TP').kappa_v
    assert tp.arm == 'chain' and tp.r_area == robot('ur5').r_area and tp.disc_x > 0
    assert len(tp.q0) == 6


@pytest.mark.parametrize('change,match', [
    ({'robot_description': '<robot name="x"><link name="a"/>'}, 'robot_description'),
    ({'robot_description': '/no/such.urdf'}, 'robot_description'),
    ({'q0': [0.0, 0.0]}, "'q0' has 2 numbers: allowed exactly one per joint"),
    ({'q0': [0.0, 0.0, 7.0, 0.0, 0.0, 0.0]}, "joint 'elbow_joint' at 7.0 is outside"),
    ({'disc_x': 3.0}, 'out of the arm.s reach'),
    ({'joint_margin': 0.001}, 'below dt kappa_v'),
    ({'disc_z': -0.5}, 'below floor_z'),
])
def test_bad_robot_input_is_one_line_naming_the_parameter(change, match):
    with pytest.raises(ParameterError, match=match) as err:
        robot('ur5', **change)
    assert '\n' not in str(err.value)


def test_the_chains_gradient_matches_central_differences():
    """dU/dq = J^T dU/dr (core/kernels.py) against central differences of U, Eq. (3), on
    the UR5 at 20 configurations within its limits (seed 4), objects in its disc."""
    from arm_selforg.core.kernels import evaluate
    prm = robot('ur5')
    chain = chain_of(prm)
    rng = np.random.default_rng(4)
    names = [f'dU_{j}' for j in chain.names]
    for _ in range(20):
        q = rng.uniform(-2.5, 2.5, chain.n)
        tx, ty = rng.uniform(-prm.r_area, prm.r_area, (2, prm.n_targets)) / 1.5

        def U(qq):
            return evaluate(prm, list(qq) + [0.0] * chain.n, [0.0], tx, ty)['U']
        res = evaluate(prm, list(q) + [0.0] * chain.n, [0.0], tx, ty)
        h = 1e-6
        for k, name in enumerate(names):
            e = np.zeros(chain.n)
            e[k] = h
            fd = (U(q + e) - U(q - e)) / (2 * h)
            assert abs(res[name] - fd) < 1e-6 * max(1.0, abs(fd)), (k, res[name], fd)


def test_arms_of_different_kinds_never_share_an_ensemble():
    """An ensemble runs one arm's compiled code: a planar and a UR5 parameter set together are
    refused; run_many groups them apart, each with the bits it has alone; the experiments'
    task keys and expected code name the arm."""
    from arm_selforg.core.engine import run, run_many
    from arm_selforg.experiments.machinery import executor, tasks
    from arm_selforg.experiments.machinery.context import point_tasks
    planar, ur5 = config.preset('ED', seed=1), robot('ur5', seed=1)
    with pytest.raises(ValueError, match='arm'):
        Ensemble([planar, ur5])
    together = run_many([planar, ur5], 500)
    for prm, res in zip((planar, ur5), together):
        alone = run(prm, 500)
        assert np.array_equal(res.stats, alone.stats) and \
            np.array_equal(res.final_arm, alone.final_arm)
    assert together[0].final_arm.shape != together[1].final_arm.shape
    tp, tu = point_tasks(planar, 500, [1])[0], point_tasks(ur5, 500, [1])[0]
    assert executor.task_key(tp) != executor.task_key(tu)
    assert tasks.pack_key(tp) != tasks.pack_key(tu)
    assert executor.expected_code(tu).startswith('ED_chain6_')
    assert tasks.compute(tu)['code'] == [executor.expected_code(tu)]
