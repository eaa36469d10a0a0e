"""The ROS 2 nodes: thin shells over :mod:`arm_selforg.core` and :mod:`arm_selforg.graph`
(one module per executable, the node class at module level).

``targets`` (moving objects), ``controller`` (the arm and its dissipation controller),
``metrics`` (Eq. (9) online), ``mock_arm_driver`` and ``mujoco_arm_driver`` (ros2_control-like
velocity-controlled arms on :mod:`.arm_driver`), ``recorder`` and ``player`` (bags). Shared
plumbing, one module per concern: :mod:`.suite_node` (the node class), :mod:`.parameter_bridge`
(Spec tables to ROS parameters: descriptors, declare, validate, apply), :mod:`.qos`,
:mod:`.clocks` (steady clock, stamps), :mod:`.executor` and :mod:`.entry` (``main``: run,
help, shutdown).
"""
import os as _os
import signal as _signal
import sys as _sys

EXECUTABLES = ('recorder', 'player', 'targets', 'controller', 'metrics', 'mock_arm_driver',
               'mujoco_arm_driver')
"""The node programs (setup.py's console scripts of the same names)."""


PENDING: list = []
"""Signals that came while a node program was importing: :func:`.entry.run` then exits 0
before rclpy.init (and records any further ones in the same list)."""


def _hold(signum, _frame):
    # only recorded: an exception raised here lands inside whatever import is running, and
    # pybind11 turns it into 'ImportError: initialization failed' (rclpy's C extension)
    PENDING.append(signum)


def _starting_a_node_program() -> bool:
    """True while ``python -m arm_selforg.nodes.<name>`` (argv[0] is '-m' until runpy found
    the module) or a console script ``<name>`` is importing."""
    first = _sys.argv[0] if _sys.argv else ''
    return first == '-m' or _os.path.basename(first) in EXECUTABLES


if _starting_a_node_program() and \
        _signal.getsignal(_signal.SIGINT) is _signal.default_int_handler:
    # Ctrl-C/SIGTERM while the node's imports run (seconds on a loaded machine, e.g. when up
    # stops the siblings of a node that failed at start): exit 0 without a traceback once
    # the imports are done, as the node does once entry.run took over the signals.
    for _sig in (_signal.SIGINT, _signal.SIGTERM):
        _signal.signal(_sig, _hold)
