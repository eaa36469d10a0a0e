"""What the launch files start, without ROS: ``launch/arm_selforg.launch.py`` and
``launch/ros2_control.launch.py`` are thin shells that declare :data:`ARGUMENTS` and turn
:func:`plan` into ``launch_ros`` Nodes, so an argument means the same in both; only the
defaults differ (:data:`ROS2_CONTROL_DEFAULTS`).

The parameter files (``config`` and then ``overlay``, each one or more, comma-separated) are
resolved and checked exactly as ``arm_selforg up`` does (:mod:`arm_selforg.core.config`,
:func:`~arm_selforg.graph.parameters.check_suite`) before anything starts, so a bad file
starts nothing. Every node gets the files in order and the suite's one time base
(:func:`~arm_selforg.graph.parameters.use_sim_time`); the arm driver is the files'
``arm_driver`` (or the ``arm_driver`` argument, as ``up --mock-driver``); ``ros2_control``
adds ros2_control_node and the spawners of its controllers for an external arm.
``robot`` picks the arm: a preset of the package (config/<robot>.yaml, after ``config``) or
a file of the user's. robot_state_publisher draws that arm (its URDF) for RViz/Foxglove;
where it is not installed the suite starts without it, with a note saying how to install
it. ``namespace`` puts every node into one namespace (as ``up --namespace``): topics, clock
``<ns>/clock`` and frames ``<ns>/base_link`` follow it. Every long-running node is
required: the launch file shuts everything down when any of them exits, so none is left
running on its own.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field

from ..core.config import command_line, read_parameter_file
from ..core.params import ParameterError
from .parameters import (ALL_SETTINGS, DRIVER_NODES, DRIVERS, check_suite,
                         explicit_use_sim_time, node_use_sim_time)
from .joints import display_description
from .topics import frame, namespace as ros_namespace

PACKAGE = 'arm_selforg'
RSP = 'robot_state_publisher'
BOOLEANS = {'true': True, 'false': False}
CONTROLLERS = ('joint_state_broadcaster', 'forward_velocity_controller')
"""The controllers ros2_control.launch.py spawns (config/ros2_controllers.yaml)."""

ROBOTS = ('planar', 'ur5', 'panda', 'xarm7', 'so101')
"""The robots of the ``robot`` argument: the paper's arm and the package's presets
(config/<robot>.yaml)."""

ARGUMENTS = {
    'config': ('ed.yaml', 'parameter file(s), comma-separated: a preset (ed.yaml, tp.yaml, '
               'at.yaml, dt.yaml) or your own; a bare name is one of the package\'s config '
               'files, ./NAME a local one'),
    'robot': ('', 'the arm: ' + ', '.join(ROBOTS) + ' (config/<robot>.yaml, loaded after '
              'config), or ./FILE.yaml, a robot preset of your own; empty: the arm the files '
              'give (the paper\'s planar arm by default)'),
    'robot_description': ('', 'a URDF file: that chain as the arm, its workspace and scales '
                          'derived by the presets\' rule (arm_selforg robot-preset; base and tip '
                          'links those of robot:=, else the tree\'s root and only end)'),
    'overlay': ('', 'parameter file(s) loaded after config, e.g. external.yaml or mujoco.yaml'),
    'arm_driver': ('', 'none, mock or mujoco (empty: the files\' arm_driver, default none)'),
    'ros2_control': ('false', 'true: also ros2_control_node with urdf/arm.urdf and '
                     'config/ros2_controllers.yaml and the spawners of its controllers (the '
                     'arm for arm_interface external)'),
    'robot_state_publisher': ('true', "start robot_state_publisher with the arm's URDF"),
    'use_sim_time': ('', 'empty: /clock exactly when the controller publishes it '
                     '(publish_clock); true/false: checked against that'),
    'namespace': ('', 'the namespace of every node (empty: the root), e.g. a: topics /a/..., '
                  'clock /a/clock, frames a/base_link'),
}
"""The launch arguments of both launch files: name -> (default, description)."""
ROS2_CONTROL_DEFAULTS = {'overlay': 'external.yaml', 'ros2_control': 'true'}
"""ros2_control.launch.py's defaults where they differ from arm_selforg.launch.py's."""


def defaults(**changed) -> dict:
    """The arguments' default values, with ``changed`` ones replaced."""
    unknown = set(changed) - set(ARGUMENTS)
    if unknown:
        raise KeyError(f'not a launch argument: {", ".join(sorted(unknown))}')
    return {k: changed.get(k, v) for k, (v, _) in ARGUMENTS.items()}


@dataclass(frozen=True)
class NodeLaunch:
    """One process to start: ``ros2 run package executable`` named ``name`` with
    ``parameters`` (file paths in order, then one mapping of overrides)."""

    package: str
    executable: str
    name: str | None            # None: the node's own name (the spawners name themselves)
    parameters: tuple = ()
    arguments: tuple = ()       # its command line before --ros-args
    required: bool = True       # its exit shuts the launch down (not the spawners': they end)


@dataclass
class Plan:
    nodes: list = field(default_factory=list)
    files: list = field(default_factory=list)     # the parameter files, in order
    namespace: str = '/'                          # of every node
    notes: list = field(default_factory=list)     # one line each, for the launch log


def installed(package: str) -> bool:
    """Whether ``package`` is in the ament index of AMENT_PREFIX_PATH (what ``ros2 run``
    finds)."""
    for prefix in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        if prefix and os.path.isfile(os.path.join(prefix, 'share', 'ament_index',
                                                  'resource_index', 'packages', package)):
            return True
    return False


def parameter_files(text: str, config_dir: str, argument: str) -> list[str]:
    """The files of a launch argument, comma-separated: a bare name (``external.yaml``) is the
    package's config file of that name, anything with a folder a path (``./my.yaml``)."""
    out = []
    for item in (s.strip() for s in text.split(',')):
        if not item:
            continue
        path = os.path.expanduser(item)
        if os.path.basename(item) == item:
            path = os.path.join(config_dir, item)
        if not os.path.isfile(path):
            raise ParameterError(f'launch argument {argument}: parameter file {item!r} does not '
                                 f'exist ({path}; a bare name is one of {config_dir}, give '
                                 './NAME for a file of the current folder)')
        out.append(os.path.abspath(path))
    return out


def flag(value: str, argument: str) -> bool:
    try:
        return BOOLEANS[value.strip().lower()]
    except KeyError:
        raise ParameterError(f'launch argument {argument}:={value!r}: allowed true or false') \
            from None


def robot_files(robot: str, config_dir: str) -> tuple[list[str], dict]:
    """The parameter files and overrides of the ``robot`` argument: a preset's file, a file of
    the user's (a path), or for ``planar`` the override arm = planar."""
    robot = robot.strip()
    if not robot:
        return [], {}
    if robot == 'planar':
        return [], {'arm': 'planar'}
    if robot in ROBOTS:
        return [os.path.join(config_dir, robot + '.yaml')], {}
    if os.path.basename(robot) == robot:
        raise ParameterError(f'launch argument robot:={robot!r}: allowed {", ".join(ROBOTS)} '
                             'or a robot preset file of your own (./NAME.yaml)')
    return parameter_files(robot, config_dir, 'robot'), {}


def urdf_preset(path: str, params) -> dict:
    """The parameters of the ``robot_description`` argument: the chain of the URDF file
    ``path`` (between the base and tip links of ``params``' chain, if it has one) with its
    workspace and scales (:func:`arm_selforg.core.arms.workspace.derive`)."""
    from ..core.arms.workspace import derive
    if not os.path.isfile(os.path.expanduser(path)):
        raise ParameterError(f'launch argument robot_description:={path!r}: no such file (a '
                             'URDF; for a package robot use robot:=)')
    links = {k: params[k] for k in ('base_link', 'tip_link', 'tool_offset', 'joint_limits')} \
        if params.arm == 'chain' else {}
    try:
        values, _ = derive({'robot_description': os.path.abspath(os.path.expanduser(path)),
                            **links}, params.n_targets)
    except ParameterError as exc:
        raise ParameterError(f'launch argument robot_description:={path!r}: {exc} (write a '
                             'preset with `arm_selforg robot-preset --urdf FILE --tip-link L` '
                             'and give it as robot:=./FILE.yaml)') from None
    return values


def plan(config: str = 'ed.yaml', overlay: str = '', arm_driver: str = '',
         robot_state_publisher: str = 'true', use_sim_time: str = '', namespace: str = '',
         ros2_control: str = 'false', robot: str = '', robot_description: str = '', *,
         share: str, is_installed=installed) -> Plan:
    """The nodes for the launch arguments (strings, as ``ros2 launch`` gives them, meaning what
    :data:`ARGUMENTS` says; an empty ``use_sim_time`` follows publish_clock, a given one must
    agree with it); ``share``: the package's share folder (config/, urdf/). ParameterError
    (one line) for bad input."""
    config_dir = os.path.join(share, 'config')
    arm_files, overrides = robot_files(robot, config_dir)
    files = parameter_files(config, config_dir, 'config') + arm_files + \
        parameter_files(overlay, config_dir, 'overlay')
    if not files:
        raise ParameterError('launch argument config: give at least one parameter file')
    try:
        ns = ros_namespace(namespace)
    except ValueError as exc:
        raise ParameterError(f'launch argument {exc}') from None
    res = command_line(files, flags=overrides, extra=ALL_SETTINGS)
    if robot_description.strip():
        overrides.update(urdf_preset(robot_description.strip(), res.params))
        res = command_line(files, flags=overrides, extra=ALL_SETTINGS)
    settings = {k: v for k, v in res.extra.items() if v is not None}
    if arm_driver.strip():
        if arm_driver.strip() not in DRIVERS:
            raise ParameterError(f'launch argument arm_driver:={arm_driver!r}: allowed '
                                 f'{", ".join(DRIVERS)} (empty: what the files say)')
        settings['arm_driver'] = overrides['arm_driver'] = arm_driver.strip()
    given = explicit_use_sim_time([read_parameter_file(p) for p in files])
    if use_sim_time.strip():
        given = flag(use_sim_time, 'use_sim_time')
    check_suite(res.params, {**settings, 'use_sim_time': given})
    driver = settings.get('arm_driver', 'none')
    with_ros2_control = flag(ros2_control, 'ros2_control')
    if with_ros2_control and (settings.get('arm_interface') != 'external' or driver != 'none'):
        raise ParameterError('launch argument ros2_control:=true: the files must give '
                             'arm_interface external (e.g. overlay:=external.yaml) and no '
                             f'arm_driver of ours (they give arm_interface '
                             f'{settings.get("arm_interface", "simulated")}, arm_driver {driver})')
    if with_ros2_control and res.params.arm != 'planar':
        raise ParameterError('launch argument ros2_control:=true starts the paper\'s arm of '
                             'urdf/arm.urdf; for a chain, write its controllers YAML and '
                             '<ros2_control> block with `arm_selforg ros2-control --urdf FILE` '
                             'and start them in your robot\'s bringup (README, "Connect a UR5")')
    out = Plan(files=files, notes=list(res.notes), namespace=ns)
    names = ['targets', 'controller', 'metrics']
    if driver != 'none':
        names.append(DRIVER_NODES[driver])
    for name in names:
        sim_time = node_use_sim_time(name, settings, given)
        out.nodes.append(NodeLaunch(PACKAGE, name, name, (*files, {
            **overrides, 'use_sim_time': sim_time})))
    urdf_path = os.path.join(share, 'urdf', 'arm.urdf')
    if with_ros2_control:
        with open(urdf_path, encoding='utf-8') as fh:
            description = {'robot_description': fh.read()}
        out.nodes.append(NodeLaunch('controller_manager', 'ros2_control_node', None, (
            description, os.path.join(config_dir, 'ros2_controllers.yaml'))))
        out.nodes += [NodeLaunch('controller_manager', 'spawner', None, arguments=(c,),
                                 required=False) for c in CONTROLLERS]
    if flag(robot_state_publisher, 'robot_state_publisher'):
        if is_installed(RSP):
            urdf = display_description(res.params)
            prefix = {'frame_prefix': frame(ns, '')} if ns != '/' else {}
            out.nodes.append(NodeLaunch(RSP, RSP, RSP, ({
                'robot_description': urdf, **prefix,
                'use_sim_time': node_use_sim_time(RSP, settings, given)},)))
        else:
            out.notes.append(
                f'{RSP} is not installed (sudo apt install ros-$ROS_DISTRO-robot-state-'
                'publisher): the suite starts without it, so RViz and Foxglove get no '
                'robot_description and no /tf for the arm; robot_state_publisher:=false '
                'leaves it out without this note')
    return out
