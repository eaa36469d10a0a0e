"""Parameters of the nodes that are not model parameters (time, interfaces, rates).

Written as :class:`arm_selforg.core.params.Spec` rows like the model table ``SPECS``, so that
every ROS parameter descriptor is built from one kind of table. Two kinds beyond the core's:
``bool`` and :class:`StrList` (an array of strings); a ``str`` without ``choices`` is free text.
"""
from __future__ import annotations

import math

from ..core.params import Spec
from ..topics import JOINT_NAMES


class StrList(list):
    """Marker type of a string-array parameter."""


TIME_MODES = ('realtime', 'lockstep')
ARM_INTERFACES = ('simulated', 'external')

_TIME_MODE = Spec('time_mode', 'realtime', '', 'lockstep: the controller owns /clock and steps '
                  'as soon as the targets of the next step are in (deterministic); realtime: '
                  '1/dt steps per wall second times real_time_factor', 'docs/CHOICES.md (Nodes)',
                  choices=TIME_MODES, kind=str)
_RTF = Spec('real_time_factor', 1.0, '1', 'realtime mode: simulated seconds per wall second',
            'docs/CHOICES.md (Nodes)', lo=0.0, hi=1000.0, lo_open=True)

CONTROLLER_SPECS: dict[str, Spec] = {s.name: s for s in [
    _TIME_MODE, _RTF,
    Spec('arm_interface', 'simulated', '', 'simulated: integrate the joints and publish '
         'joint_states; external: read a driver\'s joint_states and command joint velocities on '
         'forward_velocity_controller/commands', 'issue 3', choices=ARM_INTERFACES, kind=str),
    Spec('publish_clock', True, '', 'publish /clock with the simulated time (sim time = '
         'step * dt); off for a real arm on wall time', 'docs/CHOICES.md (Nodes)', kind=bool),
    Spec('joints', StrList(JOINT_NAMES), '', 'names of the (shoulder, elbow) joints in the '
         'driver\'s joint_states, and the order of the velocity commands', 'issue 3',
         kind=StrList),
    Spec('joint_states_timeout', 0.2, 's', 'external: joint_states older than this are stale '
         '(zero velocity is commanded)', 'issue 3', lo=0.0, hi=60.0, lo_open=True),
    Spec('wait_for_subscribers', 1, '', 'lockstep: start once controller/internals has this '
         'many subscriptions (metrics, recorder), so that no step is lost', 'docs/CHOICES.md '
         '(Nodes)', lo=0, hi=100, kind=int),
    Spec('max_steps', 0, '', 'stop stepping after this many steps (0: never)',
         'docs/CHOICES.md (Nodes)', lo=0, hi=2**62, kind=int),
    Spec('sched_priority', 0, '', 'realtime: run the process SCHED_FIFO at this priority '
         '(1-99; 0: the normal scheduler) for a steady loop on a loaded machine; needs '
         'CAP_SYS_NICE', 'docs/CHOICES.md (Nodes)', lo=0, hi=99, kind=int),
]}

TARGETS_SPECS: dict[str, Spec] = {s.name: s for s in [
    _TIME_MODE, _RTF,
    Spec('lockstep_window', 100, '', 'lockstep: publish the objects up to this many steps ahead '
         'of /clock (they do not depend on the arm)', 'docs/CHOICES.md (Nodes)',
         lo=1, hi=10_000, kind=int),
    Spec('marker_rate', 10.0, 'Hz', 'rate of targets/markers in simulated time (0: off)',
         'docs/CHOICES.md (Nodes)', lo=0.0, hi=1000.0),
]}

METRICS_SPECS: dict[str, Spec] = {s.name: s for s in [
    Spec('publish_rate', 10.0, 'Hz', 'rate (wall time) of metrics/p_close and metrics/p_new',
         'docs/CHOICES.md (Nodes)', lo=0.0, hi=1000.0, lo_open=True),
    Spec('summary_file', '', '', 'write the summary as JSON to this file on shutdown '
         '(empty: only print it)', 'docs/CHOICES.md (Nodes)', kind=str),
]}

DRIVER_SPECS: dict[str, Spec] = {s.name: s for s in [
    Spec('joints', StrList(JOINT_NAMES), '', 'joint names, also the order of the command '
         'array (forward_command_controller "joints")', 'ros2_control', kind=StrList),
    Spec('rate', 100.0, 'Hz', 'joint_states publishing and integration rate', 'ros2_control',
         lo=0.0, hi=10_000.0, lo_open=True),
    Spec('max_velocity', 5.0, 'rad/s', 'joint velocity limit: commands are clamped to it',
         'ros2_control joint limits', lo=0.0, hi=1e3, lo_open=True),
    Spec('initial_positions', [0.0, math.pi / 2], 'rad', 'joint positions at start (default: '
         'the model\'s alpha0 = 0, beta0 = pi/2)', 'docs/CHOICES.md', kind=list),
    Spec('command_timeout', 0.0, 's', 'zero the velocity when no command came for this long '
         '(0: hold the last command, as forward_command_controller does)', 'ros2_control',
         lo=0.0, hi=60.0),
]}
