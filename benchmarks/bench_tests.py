"""Benchmark of the README's test command (issue 24, goal 5: a fresh clone, set-up included,
under 6 minutes): where a run's wall time and CPU go (figures, not a pass/fail test).

    python3 benchmarks/bench_tests.py [--commit REV] [--warm N] [--keep] [-- PYTEST_ARGS]

Clones this repository's HEAD (or ``REV``) into a temporary folder and runs ``bash
scripts/test.sh -q`` there, as ``.ci/run`` does on CI (set-up included: no venv, no compiled
cache), then ``N`` more times warm (the same clone, its venv and compiled cache filled).
For each run it prints

* the wall time: set-up (until the first test starts) and pytest;
* the CPU time (user + system) of every process the run waited for, and how many of the
  machine's cores that kept busy on average: a run near ``os.cpu_count()`` is bound by CPU,
  so only less work makes it faster, not another order or more workers;
* each kind of Python process (the pytest workers, each node, each ``arm_selforg``
  command, the cache probes, ...): how many, their own CPU, and numba's compiling in them
  (``ARM_SELFORG_COMPILE_LOG``, the functions compiled for a call from Python);
* the compiled-code families that took longest to compile, and the slowest test files on
  each pytest worker; the tests that failed, if any (the run's output is then kept);
* the CPU each test file costs: its pytest worker's own in the file's tests plus that of every
  process started under them (``PYTEST_CURRENT_TEST``, which a child inherits; a module
  fixture's processes count for the file's first test).

The per-process figures come from a ``sitecustomize`` module put on ``PYTHONPATH`` for the
run (each Python process appends its pid, CPU time and command line when it exits; a process
killed by SIGKILL writes nothing; it takes the place of any other ``sitecustomize`` for the
run) and the per-file times from a pytest plugin beside it; both live in the run's temporary
folder only.
"""
from __future__ import annotations

import argparse
import collections
import os
import re
import resource
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

SITECUSTOMIZE = '''\
import atexit, os, sys


def _bench_tests_exit():
    t = os.times()
    worker = 'xdist' in sys.modules and bool(os.environ.get('PYTEST_XDIST_WORKER'))
    test = os.environ.get('PYTEST_CURRENT_TEST', '').rsplit(' ', 1)[0]   # inherited
    line = '\\t'.join([str(os.getpid()), f'{t.user + t.system:.3f}', 'worker' if worker else '',
                      ' '.join(sys.argv)[:300].replace('\\t', ' '), test]) + '\\n'
    fd = os.open(os.environ['BENCH_TESTS_PROCESSES'], os.O_WRONLY | os.O_APPEND | os.O_CREAT)
    try:
        os.write(fd, line.encode())
    finally:
        os.close(fd)


if os.environ.get('BENCH_TESTS_PROCESSES'):
    atexit.register(_bench_tests_exit)
'''

TIMELINE = '''\
import os, time


def _write(kind, nodeid):
    worker = os.environ.get('PYTEST_XDIST_WORKER')
    if worker:                  # the workers' own events (the controller repeats them)
        t = os.times()
        line = f'{time.time():.3f}\\t{worker}\\t{kind}\\t{nodeid}\\t{t.user + t.system:.3f}\\n'
        fd = os.open(os.environ['BENCH_TESTS_TIMELINE'], os.O_WRONLY | os.O_APPEND | os.O_CREAT)
        try:
            os.write(fd, line.encode())
        finally:
            os.close(fd)


def pytest_runtest_logstart(nodeid, location):
    _write('start', nodeid)


def pytest_runtest_logfinish(nodeid, location):
    _write('end', nodeid)
'''


def kind_of(argv: str, worker: bool) -> str:
    """A process's kind from its command line (``sys.argv`` joined)."""
    words = argv.split()
    if not words:
        return 'python'
    first = words[0]
    if worker:
        return 'pytest workers'
    if first.endswith('arm_selforg/__main__.py'):
        return 'arm_selforg ' + (words[1] if len(words) > 1 else '')
    if '/arm_selforg/nodes/' in first or '/lib/arm_selforg/' in first:
        return 'node ' + os.path.basename(first).removesuffix('.py')
    if 'pytest' in first:
        return 'pytest main'
    if first == '-c':
        return 'python -c (experiment workers, helpers)'
    return os.path.basename(first)


def read_rows(path: str) -> list[list[str]]:
    if not os.path.exists(path):
        return []
    with open(path, encoding='utf-8', errors='replace') as fh:
        return [line.rstrip('\n').split('\t') for line in fh if line.strip()]


def family(name: str) -> str:
    """A compiled function's name without the closure prefix and the family's digest."""
    name = name.replace('_build.<locals>.', '')
    return re.sub(r'_[0-9a-f]{16}$', '', name)


def report(label: str, folder: str, wall: float, cpu: float, rc: int, tail: str) -> None:
    procs = read_rows(os.path.join(folder, 'processes.tsv'))
    timeline = read_rows(os.path.join(folder, 'timeline.tsv'))
    compiles = [r for r in read_rows(os.path.join(folder, 'compile.tsv')) if len(r) >= 7]
    starts = [float(r[0]) for r in timeline if r[2] == 'start']
    with open(os.path.join(folder, 'start')) as fh:
        t0 = float(fh.read())
    first = min(starts) - t0 if starts else 0.0
    cores = os.cpu_count() or 1
    print(f'\n## {label}: {wall:.0f} s wall (set-up {first:.0f} s, tests {wall - first:.0f} s), '
          f'exit {rc}; {tail}')
    print(f'CPU {cpu:.0f} s (user + system of every process waited for): {cpu / wall:.2f} of '
          f'{cores} cores busy on average')
    kind = {}
    by = collections.defaultdict(lambda: [0, 0.0, 0.0])
    files = collections.defaultdict(lambda: [0, 0.0, 0.0])    # children, their CPU, worker's
    for pid, seconds, worker, argv, test in (r + [''] * (5 - len(r)) for r in procs):
        k = kind_of(argv, worker == 'worker')
        kind[pid] = k
        by[k][0] += 1
        by[k][1] += float(seconds or 0)
        if test and worker != 'worker':
            files[test.split('::')[0]][0] += 1
            files[test.split('::')[0]][1] += float(seconds or 0)
    top = [r for r in compiles if r[3] == '0']
    for r in top:
        by[kind.get(r[1], 'unlogged processes')][2] += float(r[2])
    total_self = sum(v[1] for v in by.values())
    print(f'Python processes: {len(procs)}, their own CPU {total_self:.0f} s; numba compiling '
          f'(functions compiled for a call from Python) {sum(float(r[2]) for r in top):.0f} s')
    print(f'  {"kind":44s} {"procs":>5s} {"CPU s":>7s} {"per proc":>8s} {"compiling s":>11s}')
    for k, (n, c, comp) in sorted(by.items(), key=lambda kv: -kv[1][1])[:16]:
        per = f'{c / n:8.2f}' if n else f'{"":8s}'
        print(f'  {k[:44]:44s} {n:5d} {c:7.1f} {per} {comp:11.1f}')
    fam = collections.defaultdict(lambda: [0, 0.0])
    for r in top:
        fam[family(r[4])][0] += 1
        fam[family(r[4])][1] += float(r[2])
    print('  longest to compile (s, times compiled, function):')
    for name, (n, s) in sorted(fam.items(), key=lambda kv: -kv[1][1])[:10]:
        print(f'    {s:6.1f} {n:3d}  {name}')
    spans, began = {}, {}
    for t, worker, what, nodeid, own in (r for r in timeline if len(r) == 5):
        f = (worker, nodeid.split('::')[0])
        a, b = spans.get(f, (float(t), float(t)))
        spans[f] = (min(a, float(t)), max(b, float(t)))
        if what == 'start':
            began[worker] = float(own)
        elif worker in began:       # the worker's own CPU in this test
            files[f[1]][2] += float(own) - began.pop(worker)
    busy = collections.Counter()
    for (worker, _), (a, b) in spans.items():
        busy[worker] += b - a
    per_worker = ', '.join(f'{w} {s:.0f}' for w, s in sorted(busy.items()))
    print(f'  test files per worker (s): {per_worker}')
    print('  slowest files (s, worker, file):')
    for (worker, f), (a, b) in sorted(spans.items(), key=lambda kv: kv[1][0] - kv[1][1])[:12]:
        print(f'    {b - a:6.1f} {worker}  {f}')
    print('  most CPU by file (s: the pytest worker in its tests + the processes it started, '
          'their count):')
    for f, (n, child, own) in sorted(files.items(), key=lambda kv: -kv[1][1] - kv[1][2])[:14]:
        print(f'    {own + child:6.1f} = {own:5.1f} + {child:6.1f} ({n:3d})  {f}')


def run_once(clone: str, folder: str, pytest_args: list[str]) -> tuple[float, float, int, str]:
    """``bash scripts/test.sh -q ARGS`` in ``clone`` with the hooks: (wall s, CPU s, exit
    status, pytest's last line)."""
    for name in ('processes.tsv', 'timeline.tsv', 'compile.tsv'):
        if os.path.exists(os.path.join(folder, name)):
            os.remove(os.path.join(folder, name))
    env = dict(os.environ, BENCH_TESTS_PROCESSES=os.path.join(folder, 'processes.tsv'),
               BENCH_TESTS_TIMELINE=os.path.join(folder, 'timeline.tsv'),
               ARM_SELFORG_COMPILE_LOG=os.path.join(folder, 'compile.tsv'),
               PYTHONPATH=os.path.join(folder, 'hooks') + os.pathsep +
               os.environ.get('PYTHONPATH', ''))
    env.pop('VIRTUAL_ENV', None)
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.time()
    with open(os.path.join(folder, 'start'), 'w') as fh:
        fh.write(f'{t0:.3f}')
    with open(os.path.join(folder, 'output.log'), 'w') as out:
        rc = subprocess.call(['bash', 'scripts/test.sh', '-q', '-p', 'bench_tests_timeline',
                              *pytest_args], cwd=clone, env=env, stdout=out,
                             stderr=subprocess.STDOUT)
    wall = time.time() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    with open(os.path.join(folder, 'output.log'), errors='replace') as fh:
        lines = [ln.rstrip() for ln in fh if ln.strip()]
    for ln in lines:
        if ln.startswith(('FAILED ', 'ERROR ')):
            print(ln[:300])
    return wall, cpu, rc, (lines[-1] if lines else '')


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--warm', type=int, default=1, help='warm runs after the cold one (1)')
    ap.add_argument('--commit', default='HEAD', help='the commit to run (HEAD)')
    ap.add_argument('--keep', action='store_true', help='keep the clone and the logs')
    ap.add_argument('pytest_args', nargs='*', help='after --: passed on to pytest')
    args = ap.parse_args()
    folder = tempfile.mkdtemp(prefix='bench_tests.')
    clone = os.path.join(folder, 'clone')
    head = subprocess.check_output(['git', 'rev-parse', '--short', args.commit], cwd=HERE,
                                   text=True).strip()
    subprocess.check_call(['git', 'clone', '-q', HERE, clone])
    subprocess.check_call(['git', 'checkout', '-q', head], cwd=clone)
    os.makedirs(os.path.join(folder, 'hooks'))
    with open(os.path.join(folder, 'hooks', 'sitecustomize.py'), 'w') as fh:
        fh.write(SITECUSTOMIZE)
    with open(os.path.join(folder, 'hooks', 'bench_tests_timeline.py'), 'w') as fh:
        fh.write(TIMELINE)
    print(f'# bench_tests: {head} cloned into {clone}; {os.cpu_count()} cores, load average '
          f'{os.getloadavg()[0]:.1f} at the start', flush=True)
    keep = args.keep
    for i in range(1 + args.warm):
        label = 'cold (a fresh clone, set-up included)' if i == 0 else f'warm run {i}'
        wall, cpu, rc, tail = run_once(clone, folder, args.pytest_args)
        report(label, folder, wall, cpu, rc, tail)
        sys.stdout.flush()
        if rc != 0:                 # a failed run's output and logs are kept
            keep = True
            os.rename(os.path.join(folder, 'output.log'),
                      os.path.join(folder, f'output-{i}.log'))
    print(f'\nload average at the end {os.getloadavg()[0]:.1f}')
    if keep:
        print(f'kept: {folder}')
    else:
        subprocess.call(['rm', '-rf', folder])
    return 0


if __name__ == '__main__':
    sys.exit(main())
