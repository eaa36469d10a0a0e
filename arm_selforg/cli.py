"""The ``arm_selforg`` command: one entry point, one module per subcommand.

Each subcommand module (``arm_selforg/commands/``, see ``COMMANDS``) defines ``HELP``,
``add_arguments(parser)`` and ``run(args) -> int``. Errors that a user can fix (bad parameter,
missing file, corrupt bag) are raised as :class:`UserError` or ``ParameterError`` and printed as
one line, exit status 2, without a traceback.
"""
from __future__ import annotations

import argparse
import importlib
import math
import sys

from .core.params import ParameterError

COMMANDS = {
    'simulate': 'arm_selforg.commands.simulate',
    'params': 'arm_selforg.commands.show_params',
    'up': 'arm_selforg.commands.up',
    'record': 'arm_selforg.commands.record',
    'play': 'arm_selforg.commands.play',
    'recover': 'arm_selforg.commands.recover_bag',
    'info': 'arm_selforg.commands.info',
    'analyze': 'arm_selforg.commands.analyze',
    'experiments': 'arm_selforg.commands.run_experiments',
    'animate': 'arm_selforg.commands.animate',
    'cache': 'arm_selforg.commands.cache',
    'ros2-control': 'arm_selforg.commands.ros2_control_files',
    'layouts': 'arm_selforg.commands.layouts',
    'robot-preset': 'arm_selforg.commands.robot_preset',
}


class UserError(Exception):
    """A problem with the user's input, reported as one line."""


class OneLineParser(argparse.ArgumentParser):
    """argparse whose errors are one line and exit status 2 (the usage only with --help)."""

    def error(self, message):
        self.exit(2, f'{self.prog}: error: {message} (--help for usage)\n')


def finite(text: str) -> float:
    """An argparse type: a float that is neither NaN nor infinite."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'{text!r} is not a number') from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f'{text!r} is not a finite number')
    return value


def check_output(path: str, option: str, folder: bool = False) -> None:
    """Refuse, before any work starts, an output ``path`` that cannot be written: UserError,
    one line naming ``option``. A file's folder must exist; a ``folder`` is created later, so
    its nearest existing parent must take files. Checked by writing (and removing) a probe
    file: permission bits do not show a read-only file system, nor /sys, to root."""
    import os
    import tempfile
    target = os.path.abspath(path)
    if folder:
        if os.path.exists(target) and not os.path.isdir(target):
            raise UserError(f'{option} {path}: exists and is not a folder')
        where = target
        while not os.path.isdir(where):
            where = os.path.dirname(where)
    else:
        if os.path.isdir(target):
            raise UserError(f'{option} {path}: is a folder, not a file')
        where = os.path.dirname(target)
        if not os.path.isdir(where):
            raise UserError(f'{option} {path}: folder {where} does not exist')
    try:
        fd, probe = tempfile.mkstemp(dir=where, prefix='.arm_selforg-probe-')
        os.close(fd)
        os.remove(probe)
        if not folder and os.path.exists(target):
            with open(target, 'ab'):
                pass
    except OSError as exc:
        raise UserError(f'{option} {path}: cannot be written here ({exc.strerror or exc})') \
            from None


def main(argv: list[str] | None = None) -> int:
    parser = OneLineParser(
        prog='arm_selforg',
        description='Self-organized target switching of a simulated robot arm '
                    '(Koglin, Sandor, Gros).')
    sub = parser.add_subparsers(dest='command', metavar='COMMAND', required=True)
    modules = {}
    for name, module_name in COMMANDS.items():
        module = importlib.import_module(module_name)
        modules[name] = module
        p = sub.add_parser(name, help=module.HELP, description=module.HELP)
        module.add_arguments(p)
    args = parser.parse_args(argv)
    try:
        return int(modules[args.command].run(args) or 0)
    except (UserError, ParameterError, FileNotFoundError, IsADirectoryError) as exc:
        print(f'arm_selforg {args.command}: error: {exc}', file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == '__main__':
    sys.exit(main())
