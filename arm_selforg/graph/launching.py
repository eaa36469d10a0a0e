"""What ``launch/arm_selforg.launch.py`` starts, without ROS: the launch file is a thin shell
that turns :func:`plan` into ``launch_ros`` Nodes.

The parameter files (``config`` and then ``overlay``, each one or more, comma-separated) are
resolved and checked exactly as ``arm_selforg up`` does (:mod:`arm_selforg.core.config`,
:func:`~arm_selforg.graph.parameters.check_suite`) before anything starts, so a bad file
starts nothing. Every node gets the files in order and the suite's one time base
(:func:`~arm_selforg.graph.parameters.use_sim_time`); the arm driver is the files'
``arm_driver`` (or the ``arm_driver`` argument, as ``up --mock-driver``). robot_state_publisher
draws the arm for RViz/Foxglove; where it is not installed the suite starts without it, with a
note saying how to install it. Every node is required: the launch file shuts everything down
when any of them exits, so none is left running on its own.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field

from ..core.config import command_line, read_parameter_file
from ..core.params import ParameterError
from .parameters import (ALL_SETTINGS, DRIVER_NODES, DRIVERS, check_suite,
                         explicit_use_sim_time, node_use_sim_time)

PACKAGE = 'arm_selforg'
RSP = 'robot_state_publisher'
BOOLEANS = {'true': True, 'false': False}


@dataclass(frozen=True)
class NodeLaunch:
    """One process to start: ``ros2 run package executable`` named ``name`` with
    ``parameters`` (file paths in order, then one mapping of overrides)."""

    package: str
    executable: str
    name: str
    parameters: tuple = ()


@dataclass
class Plan:
    nodes: list = field(default_factory=list)
    files: list = field(default_factory=list)     # the parameter files, in order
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


def plan(config: str, overlay: str = '', arm_driver: str = '',
         robot_state_publisher: str = 'true', use_sim_time: str = '', *, share: str,
         is_installed=installed) -> Plan:
    """The nodes for the launch arguments (strings, as ``ros2 launch`` gives them; an empty
    ``use_sim_time`` follows publish_clock, a given one must agree with it); ``share``: the
    package's share folder (config/, urdf/). ParameterError (one line) for bad input."""
    config_dir = os.path.join(share, 'config')
    files = parameter_files(config, config_dir, 'config') + \
        parameter_files(overlay, config_dir, 'overlay')
    if not files:
        raise ParameterError('launch argument config: give at least one parameter file')
    res = command_line(files, extra=ALL_SETTINGS)
    settings = {k: v for k, v in res.extra.items() if v is not None}
    overrides = {}
    if arm_driver.strip():
        if arm_driver.strip() not in DRIVERS:
            raise ParameterError(f'launch argument arm_driver:={arm_driver!r}: allowed '
                                 f'{", ".join(DRIVERS)} (empty: what the files say)')
        settings['arm_driver'] = overrides['arm_driver'] = arm_driver.strip()
    given = explicit_use_sim_time([read_parameter_file(p) for p in files])
    if use_sim_time.strip():
        given = flag(use_sim_time, 'use_sim_time')
    check_suite(res.params, {**settings, 'use_sim_time': given})
    out = Plan(files=files, notes=list(res.notes))
    names = ['targets', 'controller', 'metrics']
    driver = settings.get('arm_driver', 'none')
    if driver != 'none':
        names.append(DRIVER_NODES[driver])
    for name in names:
        sim_time = node_use_sim_time(name, settings, given)
        out.nodes.append(NodeLaunch(PACKAGE, name, name, (*files, {
            **overrides, 'use_sim_time': sim_time})))
    if flag(robot_state_publisher, 'robot_state_publisher'):
        if is_installed(RSP):
            with open(os.path.join(share, 'urdf', 'arm.urdf'), encoding='utf-8') as fh:
                urdf = fh.read()
            out.nodes.append(NodeLaunch(RSP, RSP, RSP, ({
                'robot_description': urdf,
                'use_sim_time': node_use_sim_time(RSP, settings, given)},)))
        else:
            out.notes.append(
                f'{RSP} is not installed (sudo apt install ros-$ROS_DISTRO-robot-state-'
                'publisher): the suite starts without it, so RViz and Foxglove get no '
                'robot_description and no /tf for the arm; robot_state_publisher:=false '
                'leaves it out without this note')
    return out
