"""The process entry of a node program: ``main()`` is :func:`run`, which answers ``--help``,
warns about arguments a node does not read, spins the node until Ctrl-C/SIGTERM and shuts
down in the order that leaves nothing behind."""
from __future__ import annotations

import faulthandler
import re
import signal
import sys
from typing import Any, Callable

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException

from ..core.params import ParameterError
from . import PENDING
from .executor import ros_executor, spin_for

DESTROY_WAIT_S = 5.0
"""The longest a node's exit waits for rclpy to destroy its handle (:func:`destroy_bounded`)."""

ARGV: list[str] | None = None
"""The command line :func:`run` started the node with (its namespace is read from it)."""


class StartupError(Exception):
    """A problem found at start: printed as one line, exit status 2."""


def node_argv() -> list[str]:
    """The node's command line: :data:`ARGV` under :func:`run`, else sys.argv."""
    return ARGV or sys.argv


def unused_arguments(argv: list[str]) -> list[str]:
    """The arguments of ``argv`` (after the program) that a node does not read: everything
    outside ``--ros-args ... [--]`` (rclpy reads only those)."""
    unused, ros = [], False
    for arg in argv[1:]:
        if arg == '--ros-args':
            ros = True
        elif ros and arg == '--':
            ros = False
        elif not ros:
            unused.append(arg)
    return unused


def warn_unused_arguments(name: str, argv: list[str]) -> None:
    """One warning naming the arguments the node drops (``ros2 run arm_selforg controller
    --params-file x.yaml`` without ``--ros-args`` started the default variant silently)."""
    unused = unused_arguments(argv)
    if unused:
        print(f'{name}: warning: ignored arguments {" ".join(unused)}: a node reads only ROS '
              f'arguments, after --ros-args (e.g. {name} --ros-args --params-file FILE -p '
              'NAME:=VALUE)', file=sys.stderr, flush=True)


def plain_text(doc: str) -> str:
    """A docstring without its reST markup, for a terminal: ``x`` and :role:`x` as x,
    :role:`~a.b.c` as c."""
    def role(m):
        text = m.group(2)
        return text.rsplit('.', 1)[-1] if m.group(1) else text
    doc = re.sub(r':[\w:]+:`(~?)([^`]*)`', role, doc)
    return re.sub(r'``([^`]*)``', r'\1', doc)


def answer_help(name: str, doc: str | None, argv: list[str]) -> bool:
    """``-h``/``--help`` before any ``--ros-args``: print the node's usage and docstring and
    return True (the caller then starts nothing)."""
    own = argv[1:argv.index('--ros-args')] if '--ros-args' in argv else argv[1:]
    if '-h' not in own and '--help' not in own:
        return False
    print(f'usage: {name} [--ros-args [--params-file FILE] [-p NAME:=VALUE] ...]\n\n'
          f'{plain_text(doc or "").strip()}\n\nParameters (units, ranges, sources): ros2 param '
          f'describe /{name} NAME, or the Spec rows in arm_selforg/graph/parameters.py and '
          'arm_selforg/core/params.py.')
    return True


def run(name: str, factory: Callable[[], Any], args: list[str] | None = None, *,
        executor_kind: str | None = None, user_errors: tuple = ()) -> int:
    """Init, build the node, spin until Ctrl-C/SIGTERM/shutdown, clean up in the order that
    leaves no shared-memory segments behind. Returns the exit status: 0, or 2 for a start-up
    error (StartupError, ParameterError or one of ``user_errors``, printed as one line)."""
    global ARGV
    argv = ARGV = sys.argv if args is None else args
    if answer_help(name, sys.modules[factory.__module__].__doc__, argv):
        return 0
    # rclpy's handler shuts the context down and then chains to the Python handler; ours only
    # records the signal, so no late KeyboardInterrupt cuts the cleanup (summary, shm
    # segments), and a signal that comes before rclpy.init installs rclpy's handler is not
    # lost (the node would run on: a hang on a loaded machine).
    pending = PENDING           # with the signals that came during the imports
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda signum, _frame: pending.append(signum))
    # SIGUSR1 prints every thread's stack (``up`` sends it to a node that does not stop)
    faulthandler.register(signal.SIGUSR1, all_threads=True)
    if pending:                 # Ctrl-C while the node program was importing
        return 0
    warn_unused_arguments(name, argv)
    rclpy.init(args=argv)
    node = executor = None
    status = 0
    try:
        if pending:
            rclpy.try_shutdown()
            return 0
        node = factory()
        executor = ros_executor(executor_kind)
        executor.add_node(node)
        # in slices of 0.1 s: EventsExecutor.spin() does not return on SIGINT/SIGTERM here
        context = node.context
        if pending:
            context.try_shutdown()
        while context.ok():
            try:
                spin_for(executor, 0.1)
            except Exception:
                if context.ok():
                    raise
                break   # a callback was publishing when Ctrl-C/SIGTERM shut the context down
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (StartupError, ParameterError, ParameterException, *user_errors) as exc:
        print(f'{name}: error: {exc}', file=sys.stderr, flush=True)   # e.g. 1 for a double
        status = 2
    except Exception:
        if rclpy.ok() and not pending:
            raise
        # Ctrl-C/SIGTERM while the node was being built: the context went down under it
    finally:
        if node is not None:
            try:
                node.on_shutdown()
            except Exception as exc:  # the summary must not hide the cleanup
                print(f'{name}: error during shutdown: {exc!r}', file=sys.stderr)
                status = status or 1
        if executor is not None:
            if node is not None:
                executor.remove_node(node)  # its DDS callbacks go before the handle does
            executor.shutdown()
        if node is not None:
            destroy_bounded(node)
        rclpy.try_shutdown()
    return status


def destroy_bounded(node) -> None:
    """``node.destroy_node()``, at most DESTROY_WAIT_S: we saw rclpy's last step of it
    (``destroy_when_not_in_use``) never return after a lockstep run, holding the GIL, so no
    Python thread could bound it and the node was killed. faulthandler's watchdog is a C
    thread: past the bound it prints every thread's stack and exits with status 1 (the
    summary is out by then). The DDS participant belongs to the context either way."""
    faulthandler.dump_traceback_later(DESTROY_WAIT_S, exit=True)
    try:
        node.destroy_node()
    finally:
        faulthandler.cancel_dump_traceback_later()
