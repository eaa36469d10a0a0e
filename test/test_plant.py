"""The physical arm (arm_selforg.plant): built from the URDF by MuJoCo's compiler (the paper's
arm and a UR5), gravity compensated through the actuators, the seam's loop headless, the
stiff-actuator limit, latency, noise, and bad input."""
import json
import math
import os
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest

from arm_selforg.core.config import preset
from arm_selforg.core.engine import run
from arm_selforg.graph.parameters import HEADLESS_SETTINGS
from arm_selforg.plant.loop import run_plant
from arm_selforg.plant.loop import plant_of
from arm_selforg.plant.mujoco_arm import (JOINTS, MujocoArm, PlantConfig, PlantError,
                                          arm_spec, default_urdf)

pytest.importorskip('mujoco')

DEFAULT = PlantConfig.from_settings({k: s.default for k, s in HEADLESS_SETTINGS.items()})


def stiff(gain: float) -> PlantConfig:
    """A fast, strong actuator without losses (the kinematic arm's limit)."""
    return PlantConfig(actuator_gain=gain, torque_limit=1e6, joint_damping=0.0,
                       joint_friction=0.0, sensor_noise=0.0, command_latency=0.0,
                       physics_timestep=1e-4)


def test_the_mujoco_arm_is_the_urdfs():
    """urdf/arm.urdf through MuJoCo's compiler: two hinges, the links' 1 kg masses, the
    actuators limited to torque_limit (the URDF has no effort limit), the hand at l1 + l2."""
    arm = MujocoArm(DEFAULT, [0.0, 0.0], 0.01)
    m = arm.model
    assert m.njnt == 2 and m.nu == 2
    assert sorted(m.body_mass) == [0.0, 0.0, 0.0, 1.0, 1.0]     # world, base, hand: no mass
    assert [tuple(r) for r in m.actuator_forcerange] == [(-DEFAULT.torque_limit,
                                                          DEFAULT.torque_limit)] * 2
    assert list(m.dof_damping) == [DEFAULT.joint_damping] * 2
    assert arm.hand() == pytest.approx((2.0, 0.0, 0.0))    # stretched: l1 + l2 along x
    assert 5.0 < arm.bandwidth_hz < 50.0


def test_a_ur5_from_its_urdf_holds_itself_against_gravity_within_its_effort_limits():
    """The UR5 of config/ur5.yaml: six actuated joints in the chain's order with the URDF's
    effort limits (150 N m on the big joints, 28 N m on the wrists), the hand where the model
    puts it; commanded to stand, it stands (gravity compensated through the actuators: the
    measured effort holds the arm), and the same arm without compensation falls (the
    control)."""
    import mujoco
    from arm_selforg.core.config import command_line
    from arm_selforg.graph.joints import joints_of, robot_description
    params = command_line([os.path.join(os.path.dirname(default_urdf()), '..', 'config',
                                        'ur5.yaml')]).params
    arm = joints_of(params)
    plant = plant_of(params, DEFAULT, params.dt)
    assert plant.joints == arm.names and plant.model.nu == 6
    assert [r[1] for r in plant.model.actuator_forcerange] == [150.0] * 3 + [28.0] * 3
    hand = arms_hand(params)
    assert plant.hand() == pytest.approx(hand, abs=1e-9)
    for _ in range(100):                                   # 1 s at zero velocity
        plant.step([0.0] * 6)
    q, v, effort = plant.measured()
    assert np.abs(q - np.array(params.q0)).max() < 1e-6 and np.abs(v).max() < 1e-6
    assert abs(effort[1]) > 5.0                            # the shoulder holds the arm up
    spec = arm_spec(robot_description(params), arm.names, DEFAULT)
    for body in spec.bodies:
        body.gravcomp = 0.0
    model = spec.compile()
    data = mujoco.MjData(model)
    adr = [model.joint(j).qposadr[0] for j in arm.names]
    data.qpos[adr] = params.q0
    mujoco.mj_step(model, data, nstep=1000)
    assert np.abs(data.qpos[adr] - np.array(params.q0)).max() > 0.01


def arms_hand(params):
    from arm_selforg.core.stepper import Stepper
    return Stepper(params).hand()


def test_a_urdf_without_the_joints_is_one_clear_error(tmp_path):
    bad = tmp_path / 'arm.urdf'
    bad.write_text('<robot name="x"><link name="a"/></robot>')
    with pytest.raises(PlantError, match='needs the joints shoulder_joint, elbow_joint'):
        MujocoArm(DEFAULT, [0.0, 0.0], 0.01, urdf=str(bad))
    with pytest.raises(PlantError, match='cannot be read'):
        MujocoArm(DEFAULT, [0.0, 0.0], 0.01, urdf=str(tmp_path / 'missing.urdf'))
    assert set(JOINTS) == {'shoulder_joint', 'elbow_joint'}


def test_the_stiff_actuator_limit_is_the_kinematic_arm():
    """With a stiff, fast, lossless actuator the physical arm follows the model's own Euler
    steps: over 1000 steps (10 s) of ED the joint angles stay within 1e-3 rad of the engine's,
    and ten times the gain brings them ten times closer (the limit is approached, not hit by
    luck)."""
    p = preset('ED', seed=0)
    ref = run(p, 1000, trace_every=1, trace_rows=1000)
    c = ref.columns
    dev = []
    for gain in (1e5, 1e6):
        a = run_plant(p, stiff(gain), 1000, keep_angles=True)['angles']
        dev.append(max(np.abs(a[:, 0] - ref.trace[:, c['alpha']]).max(),
                       np.abs(a[:, 1] - ref.trace[:, c['beta']]).max()))
    assert dev[0] < 1e-3 and dev[1] < dev[0] / 5, dev


def test_latency_delays_the_motion_and_noise_is_seeded():
    arm = MujocoArm(replace(stiff(1e5), command_latency=0.05), [0.0, 0.0], 0.01)
    for _ in range(4):
        arm.step([1.0, 0.0])
    assert abs(arm.measured()[0][0]) < 1e-9          # 40 ms < 50 ms: nothing happened yet
    for _ in range(3):
        arm.step([1.0, 0.0])
    assert arm.measured()[0][0] > 0.005
    noisy = replace(DEFAULT, sensor_noise=0.01)
    a, b = (MujocoArm(noisy, [0.0, 0.0], 0.01, seed=3).measured()[0] for _ in range(2))
    assert a.tolist() == b.tolist() and 0 < np.abs(a).max() < 0.05


def test_a_step_that_leaves_non_finite_numbers_is_a_plant_error():
    """The check after every period, every time (MuJoCo resets a bad state to the home pose
    and counts a warning; the state is forced non-finite here, twice)."""
    arm = MujocoArm(DEFAULT, [0.3, 0.2], 0.01)
    for _ in range(2):
        arm.data.qvel[:] = [np.inf, 0.0]
        with pytest.raises(PlantError, match='non-finite'):
            arm.step([0.0, 0.0])
    arm.data.qpos[:], arm.data.qvel[:] = [0.3, 0.2], [0.0, 0.0]
    arm.step([0.0, 0.0])                           # a good step after them is fine


def test_simulate_runs_the_physical_arm_and_checks_its_parameters(tmp_path):
    env = dict(os.environ)
    out = tmp_path / 'p.json'
    res = subprocess.run([sys.executable, '-m', 'arm_selforg', 'simulate', '--set',
                          'plant=mujoco', '--steps', '3000', '--runs', '2', '--json', str(out)],
                         capture_output=True, text=True, env=env, timeout=300)
    assert res.returncode == 0, res.stderr
    data = json.loads(out.read_text())
    assert data['plant']['kind'] == 'mujoco' and data['plant']['actuator_gain'] == 200.0
    assert len(data['p_close']['per_run']) == 2 and data['plant_failures'] == ['', '']
    assert 'steps/s' in res.stderr
    for bad, word in (('actuator_gain=-1.0', 'actuator_gain'), ('plant=mujco', 'plant'),
                      ('command_latency=2.0', 'command_latency')):
        r = subprocess.run([sys.executable, '-m', 'arm_selforg', 'simulate', '--set', bad,
                            '--steps', '10'], capture_output=True, text=True, env=env,
                           timeout=120)
        assert r.returncode == 2 and word in r.stderr and r.stderr.count('\n') == 1, r.stderr
    assert math.isfinite(data['p_close']['mean'])
