"""Who declares what: each node's own settings and the model parameters it uses (no ROS).

A node declares only what it uses: ``targets`` the objects' parameters, ``controller`` the
arm's and its variant's, ``metrics`` its following criterion (``criterion``,
``criterion_band``, ``tau_gap``, and ``dt`` for tau_gap in steps) and nothing else of the
model (Eq. (9)'s thresholds E_t and v_tar_max come with every internals row, so a live change
on the controller reaches it).
Live (``LIVE``) parameters take effect on the node's next step; all others are read-only.
:func:`check_suite` holds the rules that tie the nodes' settings together; ``arm_selforg up``
runs it before anything starts, each node at its own start.
"""
from __future__ import annotations

from ..core import arms
from ..core.params import COMMON, CRITERION_PARAMETERS, ParameterError, Spec
from .joints import joints_of

TIME_MODES = ('realtime', 'lockstep')
ARM_INTERFACES = ('simulated', 'external')
NODES_SOURCE = 'docs/CHOICES.md (Nodes)'
DRIVER_SOURCE = 'docs/CHOICES.md (Nodes: mock_arm_driver, after ros2_control)'


def _s(name, unit, description, kind, default, **kw):
    return Spec(name, unit, description, kw.pop('source', NODES_SOURCE), kind, default=default,
                **kw)


_TIME_MODE = _s('time_mode', '', 'lockstep: the controller owns /clock and steps as soon as the '
                'targets of the next step are in (deterministic); realtime: 1/dt steps per wall '
                'second times real_time_factor', 'str', 'realtime', choices=TIME_MODES)
_RTF = _s('real_time_factor', '1', 'realtime: simulated seconds per wall second', 'float', 1.0,
          lo=0.0, hi=1000.0, lo_open=True)
_CLOCK_TIMEOUT = _s('clock_timeout', 's', 'use_sim_time: warn when no /clock came within this '
                    'long of the start (a simulator that owns /clock may take a while to come '
                    'up)', 'float', 30.0, lo=0.0, hi=3600.0, lo_open=True)

CONTROLLER_SETTINGS: dict[str, Spec] = {s.name: s for s in [
    _TIME_MODE, _RTF, _CLOCK_TIMEOUT,
    _s('arm_interface', '', "simulated: integrate the joints and publish joint_states; "
       "external: read a driver's joint_states and command joint velocities on "
       'forward_velocity_controller/commands', 'str', 'simulated', choices=ARM_INTERFACES),
    _s('publish_clock', '', 'publish /clock with the simulated time (step * dt); off for a real '
       'arm on wall time', 'bool', True),
    _s('joints', '', "the arm's joints in the order of the velocity commands (each once; the "
       "driver's joint_states may hold them in any order, and others); empty: the arm's own "
       "order (the URDF chain's; the paper's arm: shoulder_joint, elbow_joint)", 'names', []),
    _s('joint_states_timeout', 's', 'external: joint_states older than this are stale (zero '
       'velocity is commanded)', 'float', 0.2, lo=0.0, hi=60.0, lo_open=True),
    _s('wait_for_subscribers', '', 'lockstep: start once controller/internals has this many '
       'subscriptions (metrics, recorder) and every subscription the graph shows on our '
       'topics is matched, so that no step is lost', 'int', 1, lo=0, hi=100),
    _s('max_steps', '', 'stop stepping after this many steps (0: never)', 'int', 0, lo=0,
       hi=2**62),
    _s('sched_priority', '', 'realtime: run the process SCHED_FIFO at this priority (1-99; 0: the '
       'normal scheduler) for a steady loop on a loaded machine; needs CAP_SYS_NICE', 'int', 0,
       lo=0, hi=99),
]}

TARGETS_SETTINGS: dict[str, Spec] = {s.name: s for s in [
    _TIME_MODE, _RTF, _CLOCK_TIMEOUT,
    _s('lockstep_window', '', 'lockstep: publish the objects up to this many steps ahead of '
       '/clock (they do not depend on the arm)', 'int', 100, lo=1, hi=10_000),
    _s('marker_rate', 'Hz', 'rate of targets/markers in simulated time (0: off)', 'float', 10.0,
       lo=0.0, hi=1000.0),
]}

METRICS_SETTINGS: dict[str, Spec] = {s.name: s for s in [
    _CLOCK_TIMEOUT,
    _s('publish_rate', 'Hz', 'rate (wall time) of metrics/p_close and metrics/p_new', 'float',
       10.0, lo=0.0, hi=1000.0, lo_open=True),
    _s('summary_file', '', 'write the summary as JSON to this file, each second and on '
       'shutdown (empty: only print it)', 'str', ''),
]}


DRIVER_SETTINGS: dict[str, Spec] = {s.name: s for s in [
    _CLOCK_TIMEOUT,
    _s('joints', '', 'joint names, also the order of the command array (forward_command_'
       'controller "joints"); empty: the arm\'s own joints in its order', 'names', [],
       source=DRIVER_SOURCE),
    _s('rate', 'Hz', 'joint_states publishing and integration rate', 'float', 100.0, lo=0.0,
       hi=10_000.0, lo_open=True, source=DRIVER_SOURCE),
    _s('max_velocity', 'rad/s', 'joint velocity limit: commands are clamped to it', 'float', 5.0,
       lo=0.0, hi=1e3, lo_open=True, source=DRIVER_SOURCE),
    _s('initial_positions', 'rad', "joint positions at start, in the order of 'joints' "
       "(empty: the resolved model's initial state: alpha0, beta0 as joints, a chain's q0)",
       'floats', []),
    _s('command_timeout', 's', 'zero the velocity when no command came for this long (0: hold '
       'the last command, as forward_command_controller does)', 'float', 0.0, lo=0.0,
       hi=60.0, source=DRIVER_SOURCE),
]}


def derive_settings(params, cfg: dict) -> dict:
    """A node's settings with the ones derived from the model filled in: an empty ``joints``
    becomes the arm's own joint names in its order, an empty ``initial_positions`` the model's
    initial state as joint positions in the order of ``joints``."""
    if 'joints' not in cfg:
        return cfg
    arm = joints_of(params)
    order = arm.order(cfg['joints'])
    cfg = dict(cfg, joints=[arm.names[i] for i in order])
    if 'initial_positions' in cfg and not cfg['initial_positions']:
        q = arm.positions(arms.of(params).initial(params)[0])
        cfg['initial_positions'] = [q[i] for i in order]
    return cfg


PLANTS = ('kinematic', 'mujoco')
PLANT_SOURCE = 'docs/CHOICES.md (Physical arm)'
PLANT_SETTINGS: dict[str, Spec] = {s.name: s for s in [
    _s('actuator_gain', 'N m s/rad', 'velocity actuator gain: torque per unit velocity error',
       'float', 200.0, lo=0.0, hi=1e6, lo_open=True, source=PLANT_SOURCE),
    _s('torque_limit', 'N m', "actuator torque limit of each joint without an effort limit in "
       "the URDF (the paper's arm)", 'float', 100.0, lo=0.0,
       hi=1e6, lo_open=True, source=PLANT_SOURCE),
    _s('joint_damping', 'N m s/rad', 'viscous joint damping', 'float', 0.1, lo=0.0, hi=1e4,
       source=PLANT_SOURCE),
    _s('joint_friction', 'N m', 'dry joint friction (MuJoCo frictionloss)', 'float', 0.0,
       lo=0.0, hi=1e4, source=PLANT_SOURCE),
    _s('sensor_noise', 'rad', 'standard deviation of the measured joint positions', 'float',
       0.0, lo=0.0, hi=1.0, source=PLANT_SOURCE),
    _s('command_latency', 's', 'delay between a command and its effect', 'float', 0.0,
       lo=0.0, hi=1.0, source=PLANT_SOURCE),
    _s('physics_timestep', 's', "MuJoCo's integration step", 'float', 0.001, lo=0.0,
       hi=0.01, lo_open=True, source=PLANT_SOURCE),
    _s('urdf', '', "the physical arm's URDF (empty: the model's: the package's urdf/arm.urdf "
       "for the paper's arm, a chain's robot_description)", 'str', '',
       source=PLANT_SOURCE),
]}
"""The physical arm (arm_selforg.plant): the mujoco_arm_driver node's and the headless
plant's (simulate --set plant=mujoco)."""

MUJOCO_DRIVER_SETTINGS: dict[str, Spec] = {
    'time_mode': _TIME_MODE,
    **{k: DRIVER_SETTINGS[k] for k in ('clock_timeout', 'joints', 'rate', 'initial_positions')},
    'command_timeout': _s('command_timeout', 's', 'hold zero velocity when no command came '
                          'for this long, as a safe driver does (0: hold the last command)',
                          'float', 0.1, lo=0.0, hi=60.0, source=PLANT_SOURCE),
    **PLANT_SETTINGS}

HEADLESS_SETTINGS: dict[str, Spec] = {
    'plant': _s('plant', '', "the arm simulate and the experiments integrate: kinematic (the "
                "model's own Eq. (5)) or mujoco (a physical arm, arm_selforg.plant)", 'str',
                'kinematic', choices=PLANTS, source=PLANT_SOURCE),
    **PLANT_SETTINGS}
"""Settings of the headless runs (simulate, experiments), not of a node."""

DRIVERS = ('none', 'mock', 'mujoco')
SUITE_SETTINGS: dict[str, Spec] = {
    'arm_driver': _s('arm_driver', '', "the arm driver `arm_selforg up` starts for "
                     "arm_interface external: none (a real one runs), mock (mock_arm_driver) or "
                     "mujoco (mujoco_arm_driver)", 'str', 'none', choices=DRIVERS)}
"""Settings of ``arm_selforg up`` itself, not of a node."""

SETTINGS = {'controller': CONTROLLER_SETTINGS, 'targets': TARGETS_SETTINGS,
            'metrics': METRICS_SETTINGS, 'mock_arm_driver': DRIVER_SETTINGS,
            'mujoco_arm_driver': MUJOCO_DRIVER_SETTINGS}
ALL_SETTINGS: dict[str, Spec] = {
    k: s for table in [*SETTINGS.values(), HEADLESS_SETTINGS, SUITE_SETTINGS]
    for k, s in table.items()}
"""Every node setting: names a parameter file for the suite may hold beside the model's."""

TARGETS_MODEL = ('seed', 'dt', 'n_targets', 'target_motion', 'v_max', 't_max', 'r_area',
                 'target_positions')
CONTROLLER_MODEL = tuple(k for k in COMMON if k not in (
    'target_motion', 'v_max', 't_max', 'target_positions') + CRITERION_PARAMETERS)
METRICS_MODEL = ('dt',) + CRITERION_PARAMETERS
"""The model parameters each node declares (the controller: also its variant's own; seed with
noise_seed keys its noise, core/noise.py; the criterion's are the metrics')."""

LIVE = {
    'controller': {'U_m', 'E_t_over_U_m', 'kappa_R', 's_R', 'kappa_v', 's_v', 'integrator',
                   'v_tar_max', 'joint_states_timeout', 'wait_for_subscribers', 'max_steps',
                   'sigma_v', 'sigma_x', '*variant*'},
    'targets': {'t_max', 'marker_rate'},
    'metrics': {'publish_rate'},
    'mock_arm_driver': {'max_velocity', 'command_timeout'},
}
"""Parameters a running node takes on its next step ('*variant*': the variant's own). What
two nodes share (dt, real_time_factor, r_area, v_max which v_tar_max follows) is read-only,
so that they can never silently differ."""


def model_names(node: str, variant, arm=None) -> tuple[str, ...]:
    """The model parameters ``node`` declares, for ``variant`` on the arm kind ``arm`` (a module
    of core.arms; default the planar arm)."""
    if node == 'targets':
        return TARGETS_MODEL
    if node == 'controller':
        arm = arm if arm is not None else arms.module('planar')
        return CONTROLLER_MODEL + tuple(arm.PARAMETERS) + tuple(variant.parameters)
    if node == 'metrics':
        return METRICS_MODEL
    return ()


def is_live(node: str, name: str, variant) -> bool:
    live = LIVE.get(node, set())
    return name in live or ('*variant*' in live and name in variant.parameters)


SUITE_NODES = ('targets', 'controller', 'metrics', 'mock_arm_driver', 'mujoco_arm_driver')
DRIVER_NODES = {'mock': 'mock_arm_driver', 'mujoco': 'mujoco_arm_driver'}


def publishes_clock(settings: dict) -> bool:
    """Whether the controller publishes /clock (its publish_clock, default true)."""
    return bool(settings.get('publish_clock', CONTROLLER_SETTINGS['publish_clock'].default))


def use_sim_time(node: str, settings: dict) -> bool:
    """The one time base of a suite: a node runs on /clock (use_sim_time true) exactly when the
    controller publishes it, else on wall time. The controller itself stamps step * dt when it
    publishes /clock and would only hear itself on /clock, so its node clock stays on wall time
    (any value of its use_sim_time gives the same stamps then)."""
    return publishes_clock(settings) and node != 'controller'


def node_use_sim_time(node: str, settings: dict, given: bool | None) -> bool:
    """The use_sim_time ``up`` and the launch file give ``node`` (a suite node or
    robot_state_publisher): the one time base (:func:`use_sim_time`) unless the files or the
    command line give one (``given``), which every node then takes, but for a controller that
    publishes /clock: its node clock stays on wall time."""
    if given is None or (node == 'controller' and publishes_clock(settings)):
        return use_sim_time(node, settings)
    return given


def time_base_problem(node: str, settings: dict, sim_time: bool) -> str | None:
    """Why an explicit ``use_sim_time`` = ``sim_time`` on ``node`` mixes time bases (None when
    it does not, or may not: an external arm with no driver of ours may run in a simulator
    that publishes /clock)."""
    clock = publishes_clock(settings)
    if clock and not sim_time and node != 'controller':
        return ("'use_sim_time' = false while the controller publishes /clock "
                "('publish_clock' = true): this node would stamp on wall time and the "
                'controller step * dt; give use_sim_time true or leave it out (it follows '
                'publish_clock)')
    elsewhere = settings.get('arm_interface', 'simulated') == 'external' and \
        settings.get('arm_driver', 'none') == 'none' and node not in DRIVER_NODES.values()
    if not clock and sim_time and not elsewhere:
        return ("'use_sim_time' = true but nothing publishes /clock ('publish_clock' = "
                "false, and neither the simulated arm nor arm_selforg's drivers do): every "
                'stamp would be 0; give use_sim_time false or leave it out (it follows '
                'publish_clock)')
    return None


def explicit_use_sim_time(layers) -> bool | None:
    """The ``use_sim_time`` the parameter layers (mappings, in order) give, if any
    (ParameterError if it is not a boolean)."""
    value = None
    for values in layers:
        if 'use_sim_time' in values:
            value = values['use_sim_time']
    if value is not None and not isinstance(value, bool):
        raise ParameterError(f"parameter 'use_sim_time' = {value!r}: allowed true or false")
    return value


def check_suite(params, settings: dict) -> None:
    """Rules across nodes (ParameterError): run by ``up`` and the launch file before start
    (with the ``use_sim_time`` the files give, if any), by each node (which only warns about
    its use_sim_time: :func:`time_base_problem`)."""
    if settings.get('use_sim_time') is not None:
        problem = time_base_problem('targets', settings, settings['use_sim_time'])
        if problem:
            raise ParameterError('parameter ' + problem)
    mode = settings.get('time_mode', 'realtime')
    interface = settings.get('arm_interface', 'simulated')
    if mode == 'lockstep' and interface == 'external' and \
            settings.get('arm_driver', 'none') != 'mujoco':
        raise ParameterError("parameter 'time_mode' = 'lockstep' with 'arm_interface' = "
                             "'external' needs a driver that steps on each command: "
                             "'arm_driver' = 'mujoco' (a real arm and mock_arm_driver run in "
                             "real time)")
    if mode == 'lockstep' and not settings.get('publish_clock', True):
        raise ParameterError("parameter 'time_mode' = 'lockstep' needs 'publish_clock' = true "
                             '(the controller owns /clock)')
    if settings.get('arm_driver', 'none') != 'none' and interface != 'external':
        raise ParameterError(f"parameter 'arm_driver' = {settings['arm_driver']!r} needs "
                             "'arm_interface' = 'external' (the controller must listen to it)")
    arm = joints_of(params)
    arm.order(settings.get('joints') or [])
    q0 = settings.get('initial_positions') or []
    if q0 and len(q0) != arm.n:
        raise ParameterError(f"parameter 'initial_positions' has {len(q0)} numbers: allowed "
                             f'exactly one per joint ({arm.n}: {", ".join(arm.names)})')
