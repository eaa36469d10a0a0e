"""``arm_selforg up``: start the node suite as separate processes, run, print the metrics.

The nodes (targets, controller, metrics, and mock_arm_driver with ``--mock-driver``) each run
as ``python -m arm_selforg.nodes.<name> --ros-args --params-file <config>``, in their own
process group, with the parent-death signal set so that none outlives this command. Ctrl-C /
SIGTERM (or the end of ``--duration``, or the controller's ``max_steps`` seen by metrics)
stops them one after another, each once the one before has exited: producers first
(controller, driver, targets: SIGINT, then SIGTERM, then SIGKILL after a grace period), the
metrics node last so that it has seen every step; then the metrics summary is printed. Node
output goes to stderr (or ``--log-dir``), the summary to stdout. A node that exits without
closing its DDS participant (killed, or cut while rclpy destroyed it) leaves its Fast DDS
shared-memory segment; ``up`` removes it once its lock is free and says which node left it.
"""
from __future__ import annotations

import fcntl
import json
import math
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from ..cli import finite

HELP = 'start targets, controller and metrics as ROS 2 processes, run, print the metrics'

PRODUCERS = ('controller', 'mock_arm_driver', 'mujoco_arm_driver', 'targets')
GRACE_S = 10.0
STARTUP_TIMEOUT_S = 120.0
"""--duration counts from the first step the metrics node saw (start-up takes seconds)."""
DRAIN_QUIET_S = 10.0
"""s: at max_steps, how long the recorder may take in no row before up stops it anyway."""
SCAN_S = 1.0
"""s between two reads of the nodes' Fast DDS segments (:func:`scan_segments`)."""
WATCHDOG_S = 15.0
"""Default --watchdog: the longest time without a new step at metrics before the run is
called stuck (docs/CHOICES.md, "up's watchdog")."""


def _steps(summary_file: str) -> int:
    """The steps the metrics node has seen (its summary file, rewritten each second)."""
    try:
        with open(summary_file, encoding='utf-8') as fh:
            return int(json.load(fh).get('steps', 0))
    except (OSError, ValueError, TypeError):
        return 0


def _state(proc) -> str:
    """A node process's scheduler state as ps shows it ('' when unknown), e.g. 'T' stopped."""
    try:
        with open(f'/proc/{proc.pid}/stat', encoding='utf-8') as fh:
            return fh.read().rsplit(')', 1)[1].split()[0]
    except (OSError, IndexError):
        return ''


class Watchdog:
    """Progress of the run: the steps metrics saw, and when that count last grew (s,
    monotonic). ``stuck(now)`` is the reason once it has not grown for ``limit`` s."""

    def __init__(self, limit: float, max_steps: int = 0):
        self.limit, self.max_steps = limit, max_steps
        self.steps, self.since = 0, None

    def update(self, steps: int, now: float) -> None:
        if self.since is None or steps > self.steps:
            self.steps, self.since = max(steps, self.steps), now

    def finished(self) -> bool:
        """The controller stopped stepping on purpose: max_steps rows (steps 0 .. max_steps - 1)
        reached metrics."""
        return 0 < self.max_steps <= self.steps

    def stuck(self, now: float) -> str:
        if not self.limit or self.since is None or self.finished() or \
                now - self.since < self.limit:
            return ''
        return (f'no new step reached metrics for {now - self.since:.1f} s (--watchdog '
                f'{self.limit:g}; last step count {self.steps})')


def add_arguments(p) -> None:
    p.add_argument('--config', action='append', default=[],
                   help='ROS 2 parameter YAML (default: config/model.yaml and the preset of its '
                        'variant, ED); repeat to overlay, e.g. --config config/tp.yaml '
                        '--config config/external.yaml')
    p.add_argument('--duration', type=finite, metavar='S',
                   help='stop S seconds (wall time) after the first step (default: run until '
                        'Ctrl-C, or until metrics saw max_steps steps when that is set)')
    p.add_argument('--namespace', metavar='NS', default='',
                   help='start every node in namespace NS (topics /NS/..., clock /NS/clock, '
                        'frames NS/base_link), so that two suites share one ROS domain')
    p.add_argument('--mock-driver', action='store_true',
                   help='also start mock_arm_driver (for arm_interface: external)')
    p.add_argument('--set', action='append', default=[], metavar='NAME=VALUE',
                   help='parameter override for every node, e.g. --set time_mode=lockstep')
    p.add_argument('--log-dir', help='write each node\'s output to DIR/<node>.log')
    p.add_argument('--json', metavar='FILE', help='also write the metrics summary as JSON')
    p.add_argument('--record', metavar='DIR', help='record the run into this bag directory '
                   '(default: runs/<timestamp>/)')
    p.add_argument('--no-record', action='store_true', help='do not record the run')
    p.add_argument('--watchdog', type=finite, metavar='S', default=WATCHDOG_S,
                   help='stop with exit status 1 when no new step reached metrics for S '
                        f'seconds after the first one (default {WATCHDOG_S:g}; 0: off)')


def _pdeathsig():
    """In the child: get SIGTERM when the parent dies (Linux), so nothing is orphaned."""
    try:
        import ctypes
        ctypes.CDLL('libc.so.6', use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except OSError:
        pass


def _resolve(args) -> tuple[dict, str, str]:
    """Resolve and check the configuration before anything starts (the nodes' own rules
    included); returns (settings, the text of the one resolved parameter file every node and
    the recorder get, the variant)."""
    from ..cli import UserError
    from ..core.config import as_parameter_file, command_line, read_parameter_file, set_layer
    from ..graph.parameters import ALL_SETTINGS, check_suite, explicit_use_sim_time
    from ..graph.topics import namespace
    if args.duration is not None and not (args.duration > 0 and math.isfinite(args.duration)):
        raise UserError(f'--duration {args.duration}: allowed a positive number of seconds')
    if not 0 <= args.watchdog <= 1e6:
        raise UserError(f'--watchdog {args.watchdog}: allowed [0, 1e6] seconds (0: off)')
    try:
        args.namespace = namespace(args.namespace)
    except ValueError as exc:
        raise UserError(f'--{exc}') from None
    res = command_line(args.config, None, args.set, extra=ALL_SETTINGS)
    for note in res.notes:
        print(f'arm_selforg up: note: {note}', file=sys.stderr)
    if args.mock_driver:
        res.extra['arm_driver'] = 'mock'
    # use_sim_time is ROS's, not the model's: read from the files and --set as they give it
    sim_time = explicit_use_sim_time([read_parameter_file(p) for p in args.config] +
                                     [set_layer(args.set).values])
    check_suite(res.params, {**res.extra, 'use_sim_time': sim_time})
    if sim_time is not None:
        res.extra['use_sim_time'] = sim_time     # for _run; not a line of the parameter file
    sources = ' + '.join(args.config or ['the presets'])
    public = res.params.public()
    if res.params.arm == 'chain' and os.path.isfile(res.params.robot_description):
        # the URDF itself, as ROS passes robot_description: the recorded bag then holds the
        # robot and replays and analyses anywhere (a robot's name stays: the package has it)
        with open(res.params.robot_description, encoding='utf-8') as fh:
            public['robot_description'] = fh.read()
    text = as_parameter_file({**public, **{
        k: v for k, v in res.extra.items() if k != 'use_sim_time'}}, f'# arm_selforg up: {sources}')
    return res.extra, text, res.params.variant


def run(args) -> int:
    from ..cli import check_output
    settings, params_text, variant = _resolve(args)
    if args.json:
        check_output(args.json, '--json')
    if args.log_dir:
        check_output(args.log_dir, '--log-dir', folder=True)
    names = ['metrics', 'targets', 'controller']
    driver = 'mock' if args.mock_driver else settings.get('arm_driver') or 'none'
    if driver != 'none':
        names.append({'mock': 'mock_arm_driver', 'mujoco': 'mujoco_arm_driver'}[driver])
    bag = None
    if not args.no_record:     # the recorder is stopped with metrics, after the producers
        bag = os.path.abspath(args.record or os.path.join(
            'runs', time.strftime('%Y%m%d-%H%M%S')))
        if os.path.exists(bag) and (not os.path.isdir(bag) or os.listdir(bag)):
            from ..cli import UserError
            raise UserError(f'--record {bag}: already exists: choose a new bag directory')
        check_output(bag, '--record', folder=True)
        names.append('recorder')
    tmp = tempfile.mkdtemp(prefix='arm_selforg_up_')      # removed at the end, whatever happens
    try:
        return _run(args, names, settings, params_text, variant, bag, tmp)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _run(args, names, settings, params_text, variant, bag, tmp) -> int:
    """Start the nodes, watch them, stop them; the summary (temporary files in ``tmp``)."""
    from ..graph.monitor import format_summary
    from ..graph.parameters import SUITE_NODES, node_use_sim_time
    params_file = os.path.join(tmp, 'params.yaml')
    with open(params_file, 'w', encoding='utf-8') as fh:
        fh.write(params_text)
    summary_file = os.path.join(tmp, 'metrics.json')
    progress_file = os.path.join(tmp, 'recorder.json')
    if args.log_dir:
        os.makedirs(args.log_dir, exist_ok=True)
    stop = {'signal': None}

    def on_signal(signum, _frame):
        stop['signal'] = signum

    old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    procs: dict[str, subprocess.Popen] = {}
    segments: dict[str, set] = {}
    logs = []
    status = 0
    try:
        for name in names:
            cmd = [sys.executable, '-m', f'arm_selforg.nodes.{name}', '--ros-args',
                   '--params-file', params_file]
            if args.namespace != '/':
                cmd += ['-r', f'__ns:={args.namespace}']
            if name in SUITE_NODES:     # one time base: /clock iff the controller owns it
                sim_time = node_use_sim_time(name, settings, settings.get('use_sim_time'))
                cmd += ['-p', f'use_sim_time:={str(sim_time).lower()}']
            if name == 'metrics':
                cmd += ['-p', f'summary_file:={summary_file}']
            if name == 'recorder':
                cmd += ['-p', f'output:={bag}', '-p', f'params_file:={params_file}',
                        '-p', f'progress_file:={progress_file}']
            if name == 'controller' and bag and 'wait_for_subscribers' not in settings:
                cmd += ['-p', 'wait_for_subscribers:=2']   # metrics and the recorder
            out = sys.stderr
            if args.log_dir:
                out = open(os.path.join(args.log_dir, f'{name}.log'), 'w', encoding='utf-8')
                logs.append(out)
            procs[name] = subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT,
                                           stdin=subprocess.DEVNULL, start_new_session=True,
                                           preexec_fn=_pdeathsig)
        print(f'arm_selforg up: {", ".join(names)} started (ROS_DOMAIN_ID='
              f'{os.environ.get("ROS_DOMAIN_ID", "0")}, namespace {args.namespace}, config '
              f'{" + ".join(args.config) or "the presets"}); '
              + (f'running {args.duration:g} s' if args.duration else 'Ctrl-C to stop'),
              file=sys.stderr, flush=True)
        deadline = None
        started = None
        launched = time.monotonic()
        next_scan = launched
        dog = Watchdog(args.watchdog, int(settings.get('max_steps') or 0))
        while stop['signal'] is None:
            now = time.monotonic()
            if now >= next_scan:        # a node that dies has no fds left to read
                scan_segments(procs, segments)
                next_scan = now + SCAN_S
            steps = _steps(summary_file)
            if steps > 0:
                dog.update(steps, now)
            reason = dog.stuck(now)
            if reason:
                states = {n: _state(p) for n, p in procs.items()}
                stopped = [n for n, st in states.items() if st == 'T']
                print(f'arm_selforg up: {reason}' + (
                    f'; {", ".join(stopped)} stopped (SIGSTOP)' if stopped else '') +
                    '; stopping', file=sys.stderr, flush=True)
                status = 1
                break
            if started is None and steps > 0:
                started = time.monotonic()
                print(f'arm_selforg up: stepping after {started - launched:.1f} s of start-up',
                      file=sys.stderr, flush=True)
                if args.duration is not None:
                    deadline = started + args.duration
            if started is None and time.monotonic() - launched > STARTUP_TIMEOUT_S:
                print(f'arm_selforg up: no step reached metrics within {STARTUP_TIMEOUT_S:g} s;'
                      ' stopping', file=sys.stderr, flush=True)
                status = 1
                break
            dead = {n: p.returncode for n, p in procs.items() if p.poll() is not None}
            if dead:
                for n, code in dead.items():
                    print(f'arm_selforg up: {n} exited with status {code}; stopping',
                          file=sys.stderr, flush=True)
                status = 2 if 2 in dead.values() else 1
                break
            if deadline is not None and time.monotonic() >= deadline:
                break
            if dog.finished():
                print(f'arm_selforg up: max_steps {dog.max_steps} reached metrics; stopping',
                      file=sys.stderr, flush=True)
                if bag:
                    from ..graph import topics as T
                    arm = T.TOPIC_COMMANDS if settings.get('arm_interface') == 'external' \
                        else T.TOPIC_JOINT_STATES
                    _drain(progress_file, [T.absolute(t, args.namespace) for t in (
                        T.TOPIC_INTERNALS, T.TOPIC_HAND, arm)], dog.max_steps, stop)
                break
            time.sleep(0.05)
    finally:
        scan_segments(procs, segments)
        stop_in_order([procs[n] for n in PRODUCERS if n in procs]
                      + [procs[n] for n in procs if n not in PRODUCERS])
        for n, p in procs.items():
            removed = remove_abandoned(sorted(segments.get(n, ())))
            if p.returncode not in (0, None) or removed:
                print(f'arm_selforg up: {n} stopped with status {p.returncode}' + (
                    f'; it left its shared memory ({", ".join(removed)}): removed'
                    if removed else ''), file=sys.stderr, flush=True)
        for fh in logs:
            fh.close()
        for s, handler in old.items():
            signal.signal(s, handler)
    summary = None
    if os.path.isfile(summary_file):
        with open(summary_file, encoding='utf-8') as fh:
            summary = json.load(fh)
    if summary is None:
        print('arm_selforg up: no metrics summary (the metrics node did not finish)',
              file=sys.stderr)
        return status or 1
    summary['variant'] = variant
    shown = {k: (math.nan if v is None else v) for k, v in summary.items()}
    print(format_summary(shown))
    if bag and os.path.isfile(os.path.join(bag, 'metadata.yaml')):
        print(f'bag: {bag} (arm_selforg analyze {bag})')
    elif bag:
        print(f'arm_selforg up: no bag was written to {bag} (the recorder\'s output says why)',
              file=sys.stderr)
        status = status or 1
    if args.json:
        with open(args.json, 'w', encoding='utf-8') as fh:
            json.dump(summary, fh, indent=1)
    if stop['signal'] is not None and status == 0:
        return 0
    return status


def _drain(progress_file: str, topics: list, rows: int, stop: dict,
           quiet_s: float = DRAIN_QUIET_S) -> None:
    """Before the recorder is stopped: wait until it has received ``rows`` messages of each of
    ``topics`` it records (the streams of max_steps steps: it takes them in after metrics,
    each at its own pace, and what it has not taken when stopped is not in the bag), or none
    of their counts has grown for ``quiet_s`` s (then say what is missing), or a signal
    came."""
    last, since = None, time.monotonic()
    while stop['signal'] is None:
        try:
            with open(progress_file, encoding='utf-8') as fh:
                counts = json.load(fh)
        except (OSError, ValueError):
            counts = {}
        got = {t: int(counts[t]) for t in topics if t in counts}
        if got and all(n >= rows for n in got.values()):
            return
        if got != last:
            last, since = got, time.monotonic()
        elif time.monotonic() - since > quiet_s:
            short = ', '.join(f'{t} {n} of {rows}' for t, n in got.items() if n < rows)
            print(f'arm_selforg up: the recorder took no row for {quiet_s:g} s '
                  f'({short or "no stream yet"}): stopping it anyway', file=sys.stderr,
                  flush=True)
            return
        time.sleep(0.1)


SEGMENT_LOCK = re.compile(r'(/dev/shm/fastdds_[0-9a-f]{16})_el')
"""A Fast DDS participant's segment lock file: the participant keeps it open and flocked."""


def own_segments(pid: int) -> list[str]:
    """The Fast DDS shared-memory segments of the participants of process ``pid``: each keeps
    its segment's lock file (``<segment>_el``) open, and flocked, for its life. The port
    files (``fastdds_port<N>``), which any participant may open, are not listed."""
    out = []
    try:
        fds = os.listdir(f'/proc/{pid}/fd')
    except OSError:
        return out
    for fd in fds:
        try:
            m = SEGMENT_LOCK.fullmatch(os.readlink(f'/proc/{pid}/fd/{fd}'))
        except OSError:
            continue
        if m:
            out.append(m.group(1))
    return sorted(set(out))


def scan_segments(procs: dict, segments: dict) -> None:
    """Add each running node's own segments (:func:`own_segments`) to ``segments`` (name ->
    set of paths)."""
    for name, proc in procs.items():
        if proc.poll() is None:
            segments.setdefault(name, set()).update(own_segments(proc.pid))


def remove_abandoned(segments: list[str]) -> list[str]:
    """Remove each segment and its lock file whose participant is gone (its flock is free:
    the process exited without closing it, e.g. killed, or cut in rclpy's node destroy);
    returns the removed ones. A segment whose owner still runs is left alone."""
    removed = []
    for seg in segments:
        try:
            fd = os.open(seg + '_el', os.O_RDONLY)
        except OSError:
            continue                    # closed by its participant: removed already
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            continue                    # its participant runs
        else:
            for path in (seg, seg + '_el'):
                try:
                    os.unlink(path)
                except FileNotFoundError:
                    pass
            removed.append(seg)
        finally:
            os.close(fd)
    return removed


def stop_in_order(procs: list) -> None:
    """Stop each process once the one before it has exited (:func:`stop`): nodes whose DDS
    participants leave at the same moment can hang Fast DDS's participant destroy
    (docs/CHOICES.md, "a node's exit")."""
    for p in procs:
        stop(p)


def stop(p) -> None:
    """SIGINT, then SIGTERM, then SIGKILL to the process group of ``p``, each after a grace
    period; reaps it and says when it needed more than SIGINT (the shared memory it leaves
    then is removed by :func:`remove_abandoned` afterwards). SIGCONT first: a stopped process
    would hold SIGINT pending."""
    if p.poll() is None:
        try:
            os.killpg(p.pid, signal.SIGCONT)
        except ProcessLookupError:
            pass
    for sig, wait in ((signal.SIGINT, GRACE_S), (signal.SIGTERM, 3.0), (signal.SIGKILL, 3.0)):
        if p.poll() is not None:
            return
        if sig != signal.SIGINT:
            print(f'arm_selforg up: {" ".join(p.args[2:3])} did not stop in time: '
                  f'{signal.Signals(sig).name} (its stacks: SIGUSR1, in its output)',
                  file=sys.stderr)
            try:
                os.kill(p.pid, signal.SIGUSR1)
            except ProcessLookupError:
                pass
            time.sleep(0.2)
        try:
            os.killpg(p.pid, sig)
        except ProcessLookupError:
            pass
        end = time.monotonic() + wait
        while time.monotonic() < end and p.poll() is None:
            time.sleep(0.02)
    p.wait()
