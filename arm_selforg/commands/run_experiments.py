"""``arm_selforg experiments``: regenerate the paper's figures and numbers, with a report."""
from __future__ import annotations

import argparse
import os
import sys
from ..cli import finite

HELP = ('run the paper\'s experiments (figures, sweeps, table, convergence, distinguishable '
        'targets) and write DIR/REPORT.md')


def add_arguments(p) -> None:
    from ..experiments import EXPERIMENTS
    p.add_argument('--out', default='out/experiments',
                   help='output folder for figures, numbers, cache and REPORT.md '
                        '(default out/experiments)')
    p.add_argument('--quick', action='store_true',
                   help='reduced statistics: everything in a few minutes (CI-sized)')
    p.add_argument('--only', nargs='+', metavar='NAME', choices=list(EXPERIMENTS),
                   help='run only these experiments: ' + ', '.join(EXPERIMENTS))
    p.add_argument('--scheduler', metavar='ADDRESS',
                   help='run the tasks on this dask.distributed scheduler (tcp://host:port) '
                        'instead of local processes')
    p.add_argument('--workers', type=int,
                   help='local worker processes (default: all cores)')
    p.add_argument('--cache', metavar='DIR', help='task cache folder (default OUT/cache)')
    p.add_argument('--no-progress', action='store_true', help='no progress bar')
    p.add_argument('--integrator', choices=('euler', 'rk4'),
                   help='the scheme of the sweeps (sweep-global, sweep-ed: Figs. 4-5; default '
                        "the paper's euler); with another scheme than Euler dt = 0.01 the "
                        'report says which of their trends survive')
    p.add_argument('--dt', type=finite, metavar='S',
                   help='the time step (s) of the sweeps (default 0.01); the same physical '
                        'time is run')
    p.add_argument('--config', action='append', default=[], metavar='FILE',
                   help='a parameter file of one more arm for the arms experiment, e.g. '
                        'your robot\'s preset (arm: chain; config/ur5.yaml shows the '
                        'fields); repeatable; its table gets a row per variant')
    p.add_argument('--scale', type=finite, default=1.0, help=argparse.SUPPRESS)


def run(args) -> int:
    from ..cli import UserError, check_output
    from ..core.config import command_line
    from ..core.params import COMMON, ParameterError
    from ..experiments import run_experiments
    if args.workers is not None and args.workers < 1:
        raise UserError(f'--workers {args.workers}: allowed 1 or more')
    if not 0 < args.scale <= 10:
        raise UserError(f'--scale {args.scale}: allowed (0, 10]')
    if args.dt is not None:
        try:
            COMMON['dt'].check(float(args.dt))       # the one range of dt
        except ParameterError as exc:
            raise UserError(f'--dt {args.dt}: {exc}') from None
    if args.config and args.only and 'arms' not in args.only:
        raise UserError('--config adds arms to the arms experiment: allowed only with it '
                        '(--only ... arms, or no --only)')
    for path in args.config:
        try:
            command_line([path])
        except (ParameterError, OSError) as exc:
            raise UserError(f'--config {path}: {exc}') from None
    for opt, folder in (('--out', args.out), ('--cache', args.cache)):
        if folder:
            check_output(folder, opt, folder=True)
    from ..experiments.machinery.executor import ExecutorError
    try:
        summary = run_experiments(args.out, args.only, quick=args.quick,
                                  scheduler=args.scheduler, workers=args.workers,
                                  scale=args.scale, progress=not args.no_progress,
                                  cache_dir=args.cache, log=lambda s: print(s, flush=True),
                                  integrator=args.integrator, dt=args.dt,
                                  configs=args.config)
    except ExecutorError as exc:
        raise UserError(str(exc)) from None
    except OSError as exc:      # the folder was checked; a full disk, a folder removed mid-run
        cache = args.cache or os.path.join(args.out, 'cache')
        raise UserError(f'cannot write {exc.filename or args.out}: {exc.strerror or exc}; '
                        f'the finished points are kept in {cache} (a rerun resumes from '
                        'them)') from None
    print(f"total: {summary['wall_s']:.1f} s wall, {summary['tasks_computed']} tasks computed, "
          f"{summary['tasks_cached']} cached, {summary['arm_steps']:.3g} arm-steps, "
          f"{summary['arm_steps_per_s']:.3g} arm-steps/s; report {args.out}/REPORT.md",
          file=sys.stdout)
    return 0
