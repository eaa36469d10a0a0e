"""Message loss of the main job on a busy machine (prints figures; no pass/fail).

    source scripts/env.sh; ROS_DOMAIN_ID=7 .venv/bin/python benchmarks/bench_loss.py [--quick]

Runs the README's main job, ``arm_selforg up --config config/ed.yaml --duration S`` (targets,
controller, metrics, recorder as processes, real time at 100 Hz), ``--runs`` times each without
and with two CPU-bound processes (``python -c 'while True: pass'``, started before ``up`` and
killed after it, as in scripts/test-busy.sh), alternating, in one session. Per topic, from the
bag it wrote: published (the publisher's last sequence number the recorder saw: every message
the publisher wrote up to then, start-up included), received, written, lost upstream (gaps in
the sequence numbers), published before the recorder subscribed; where the gaps were (seconds
after the first recorded message, the longest gap) and the 1-minute load average at the end of
each run, each node's CPU. Then the medians over the runs side by side, and the metrics node's
missed steps. ``--stall S`` stops the recorder (SIGSTOP) for S s half way through each run: the
reader that gets no CPU, which is what loses messages (docs/CHOICES.md, "real-time history");
run it from a checkout of another commit (cwd) to compare that commit's nodes.
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

import psutil

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, ROOT)

HOG = 'while True: pass'
COUNTS = ('published', 'received', 'written', 'lost_upstream', 'before_subscribed')


def start_hogs(n: int) -> list:
    return [subprocess.Popen([sys.executable, '-c', HOG], start_new_session=True,
                             stdin=subprocess.DEVNULL) for _ in range(n)]


def stop_hogs(hogs: list) -> None:
    for h in hogs:
        h.kill()
    for h in hogs:
        h.wait()


def node_cpu(up, stall: float, seconds: float, recorder_log: str) -> dict:
    """Wait for ``up``; each node's CPU time per wall second (% of one core) over its life
    and its resident memory (MiB), from the last poll before it exited. ``stall`` > 0: stop
    the recorder (SIGSTOP) for that many seconds, once, half way through the run (from its
    subscribing to the controller's internals: a recorder that gets no CPU)."""
    seen = {}
    stall_at, stalled = None, stall <= 0
    while up.poll() is None:
        if not stalled and stall_at is None and os.path.isfile(recorder_log):
            with open(recorder_log, encoding='utf-8', errors='replace') as fh:
                if 'recording /controller/internals' in fh.read():
                    stall_at = time.monotonic() + max(seconds - stall, 0.0) / 2
        if not stalled and stall_at is not None and time.monotonic() >= stall_at:
            stalled = True
            freeze(up, stall)
        try:
            children = psutil.Process(up.pid).children()
        except psutil.NoSuchProcess:
            break
        for c in children:
            try:
                name = next(a for a in c.cmdline() if a.startswith('arm_selforg.nodes.'))
                t = c.cpu_times()
                seen[name.rsplit('.', 1)[1]] = (t.user + t.system, time.time() - c.create_time(),
                                                c.memory_info().rss)
            except (psutil.Error, StopIteration):
                pass
        time.sleep(0.5)
    up.wait()
    return {n: (100.0 * c / max(w, 1e-9), rss / 2**20) for n, (c, w, rss) in seen.items()}


def freeze(up, seconds: float) -> None:
    for c in psutil.Process(up.pid).children():
        if 'arm_selforg.nodes.recorder' in c.cmdline():
            c.suspend()
            time.sleep(seconds)
            c.resume()
            print(f'  (recorder stopped for {seconds:g} s)', flush=True)


def bag_figures(bag: str) -> dict:
    """Per topic: the recorder's counts (custom_data) and, from the messages' sequence
    numbers, published and the gaps (time after the first message, size)."""
    from arm_selforg.bag import BagReader
    reader = BagReader(bag)
    stats = json.loads(reader.custom_data().get('arm_selforg.recorder', '{}'))
    last, first_time, gaps = {}, None, {}
    for m in reader.messages():
        first_time = m.log_time if first_time is None else first_time
        prev = last.get(m.topic)
        if prev is not None and m.sequence > prev + 1:
            gaps.setdefault(m.topic, []).append(((m.log_time - first_time) * 1e-9,
                                                 m.sequence - prev - 1))
        last[m.topic] = max(m.sequence, prev or 0)
    out = {}
    for topic, s in stats.items():
        out[topic] = {**{k: s.get(k, 0) for k in COUNTS[1:]}, 'published': last.get(topic, 0),
                      'gaps': gaps.get(topic, [])}
    return out


def one_run(args, hogs_n: int, tmp: str, tag: str) -> dict:
    bag = os.path.join(tmp, f'bag_{tag}')
    logs = os.path.join(tmp, f'logs_{tag}')
    summary = os.path.join(tmp, f'summary_{tag}.json')
    hogs = start_hogs(hogs_n)
    try:
        time.sleep(1.0 if hogs_n else 0.0)
        cmd = [sys.executable, '-m', 'arm_selforg', 'up', '--config', args.config,
               '--duration', str(args.seconds), '--record', bag, '--log-dir', logs,
               '--json', summary]
        for s in args.set:
            cmd += ['--set', s]
        with open(os.path.join(tmp, f'up_{tag}.log'), 'w+', encoding='utf-8') as out:
            up = subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT,
                                  stdin=subprocess.DEVNULL)
            cpu = node_cpu(up, args.stall, args.seconds, os.path.join(logs, 'recorder.log'))
            out.seek(0)
            text = out.read()
        load = os.getloadavg()[0]
    finally:
        stop_hogs(hogs)
    if up.returncode != 0 or not os.path.isdir(bag):
        print(text[-2000:], file=sys.stderr)
        raise SystemExit(f'bench_loss: arm_selforg up failed (status {up.returncode})')
    with open(summary, encoding='utf-8') as fh:
        missed = json.load(fh).get('missed_steps')
    figures = bag_figures(bag)
    shutil.rmtree(bag, ignore_errors=True)
    return {'load': load, 'topics': figures, 'missed_steps': missed, 'cpu': cpu}


def print_run(label: str, r: dict, min_rate: int) -> None:
    print(f'{label}: load average {r["load"]:.2f}, metrics missed steps {r["missed_steps"]}, '
          'CPU % of a core (RSS MiB): ' + ', '.join(f'{n} {c:.0f} ({m:.0f})'
                                                    for n, (c, m) in sorted(r['cpu'].items())))
    for topic in sorted(r['topics']):
        t = r['topics'][topic]
        if t['published'] < min_rate:
            continue
        where = ''
        if t['gaps']:
            big = max(g[1] for g in t['gaps'])
            times = ', '.join(f'{g[0]:.1f}' for g in t['gaps'][:6])
            where = f'; {len(t["gaps"])} gaps (longest {big}) at t = {times}' + \
                (' ...' if len(t['gaps']) > 6 else '') + ' s'
        print(f'  {topic:24s} published {t["published"]:6d}  received {t["received"]:6d}  '
              f'written {t["written"]:6d}  lost upstream {t["lost_upstream"]:4d}  before '
              f'subscribed {t["before_subscribed"]:3d}{where}', flush=True)


def medians(runs: list) -> dict:
    topics = sorted({n for r in runs for n in r['topics']})
    return {n: {k: statistics.median(r['topics'].get(n, {}).get(k, 0) for r in runs)
                for k in COUNTS} for n in topics}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--seconds', type=float, default=60.0, help='--duration of up (s)')
    ap.add_argument('--runs', type=int, default=3, help='runs per condition (default 3)')
    ap.add_argument('--hogs', type=int, default=2, help='CPU-bound processes (default 2)')
    ap.add_argument('--only-busy', action='store_true', help='skip the runs without hogs')
    ap.add_argument('--config', default=os.path.join(ROOT, 'config', 'ed.yaml'))
    ap.add_argument('--set', action='append', default=[], metavar='NAME=VALUE',
                    help='passed to up')
    ap.add_argument('--stall', type=float, default=0.0, metavar='S',
                    help='stop the recorder (SIGSTOP) for S s half way through each run')
    ap.add_argument('--quick', action='store_true', help='one 20 s run each')
    args = ap.parse_args()
    if args.quick:
        args.seconds, args.runs = 20.0, 1
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    os.environ.pop('ROS_LOCALHOST_ONLY', None)
    print(f'machine: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f} at the start; '
          f'ROS_DOMAIN_ID {os.environ.get("ROS_DOMAIN_ID", "0")}; up --duration '
          f'{args.seconds:g} s, {args.runs} runs per condition, {args.hogs} hogs', flush=True)
    code = subprocess.run([sys.executable, '-c', 'import arm_selforg; print(arm_selforg.__file__)'],
                          capture_output=True, text=True).stdout.strip()
    print(f'nodes from {os.path.dirname(code)}' + (f'; recorder stopped for {args.stall:g} s in '
                                                   'each run' if args.stall else ''))
    conditions = [args.hogs] if args.only_busy else [0, args.hogs]
    results = {c: [] for c in conditions}
    tmp = tempfile.mkdtemp(prefix='bench_loss_')
    os.environ.setdefault('ROS_HOME', os.path.join(tmp, 'ros'))
    try:
        for i in range(args.runs):
            for c in conditions:
                r = one_run(args, c, tmp, f'{i}_{c}')
                results[c].append(r)
                print_run(f'run {i + 1}, {c} hogs', r, min_rate=int(args.seconds * 50))
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    med = {c: medians(results[c]) for c in conditions}
    print(f'\nmedians over {args.runs} runs (' + ' | '.join(f'{c} hogs' for c in conditions)
          + '): published, received, written, lost upstream, before subscribed')
    for topic in sorted(med[conditions[-1]]):
        cells = []
        for c in conditions:
            m = med[c].get(topic, dict.fromkeys(COUNTS, 0))
            cells.append(' '.join(f'{m[k]:6.0f}' for k in COUNTS))
        print(f'  {topic:24s} ' + ' | '.join(cells))
    for c in conditions:
        loads = [r['load'] for r in results[c]]
        lost = [sum(t['lost_upstream'] for t in r['topics'].values()) for r in results[c]]
        print(f'{c} hogs: load average {statistics.median(loads):.2f} (median; '
              f'{min(loads):.2f}-{max(loads):.2f}), lost upstream over all topics per run: '
              f'{lost}, metrics missed steps: {[r["missed_steps"] for r in results[c]]}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
