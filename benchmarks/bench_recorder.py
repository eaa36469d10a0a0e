"""Recorder throughput, CPU and loss (prints figures; no pass/fail).

    source scripts/env.sh; ROS_DOMAIN_ID=61 .venv/bin/python benchmarks/bench_recorder.py

Scenarios (each with compression none, zstd, lz4): the suite's 5 topics at 100 Hz with the
load topic at 100 Hz; flat-out (the load publisher as fast as it can); and the issue's
figure: the suite at 100 Hz plus a 1 kHz JointState load for 60 s (``--long`` seconds).
Loss = published (load_publisher's count) - written (in the bag), per run.
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time

import psutil

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, ROOT)


def one(env, tmp, name, compression, pub_args, duration):
    from arm_selforg.bag import BagReader
    bag = os.path.join(tmp, name)
    rec = subprocess.Popen([sys.executable, '-m', 'arm_selforg', 'record', '--output', bag,
                            '--include', '/load/.*', '--compression', compression],
                           env=env, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    proc = psutil.Process(rec.pid)
    pub = subprocess.Popen([sys.executable, os.path.join(HERE, 'load_publisher.py'),
                            '--duration', str(duration), *pub_args], env=env,
                           stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    cpu0 = wall0 = None      # recorder CPU from the moment its bag exists (start-up excluded)
    while pub.poll() is None:
        time.sleep(0.05)
        if cpu0 is None and os.path.exists(os.path.join(bag, 'metadata.yaml')):
            c = proc.cpu_times()
            cpu0, wall0 = c.user + c.system, time.monotonic()
    out = pub.stdout.read()
    try:
        res = json.loads(out.strip().splitlines()[-1])
    except (ValueError, IndexError):
        res = {'error': 'load publisher failed'}
    ct = proc.cpu_times()
    cpu_s = ct.user + ct.system - (cpu0 or 0.0)
    cpu_wall = time.monotonic() - wall0 if wall0 is not None else float('nan')
    rec.send_signal(signal.SIGINT)
    rec.communicate(timeout=120)
    if 'published' not in res:
        return {'name': name, 'compression': compression, 'error': res.get('error')}
    published = sum(res['published'].values())
    reader = BagReader(bag)
    written = sum(t.message_count for t in reader.topics().values())
    size = sum(os.path.getsize(f) for f in reader.files)
    payload = sum(len(m.data) for m in reader.messages())
    elapsed = res['elapsed_s']
    shutil.rmtree(bag, ignore_errors=True)
    return {'name': name, 'compression': compression, 'seconds': round(elapsed, 2),
            'published': published, 'written': written, 'lost': published - written,
            'msgs_per_s': round(written / elapsed), 'payload_MB_per_s':
            round(payload / elapsed / 1e6, 3), 'file_MB_per_s': round(size / elapsed / 1e6, 3),
            'recorder_cpu_percent_of_one_core': round(100 * cpu_s / cpu_wall, 1),
            'per_topic_lost': {k: v - reader.topics().get(k).message_count
                               if reader.topics().get(k) else v
                               for k, v in res['published'].items()}}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--seconds', type=float, default=10.0, help='per 100 Hz / flat-out run')
    ap.add_argument('--long', type=float, default=60.0, help='the suite + 1 kHz run')
    ap.add_argument('--skip-long', action='store_true')
    a = ap.parse_args()
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', PYTHONUNBUFFERED='1')
    env.setdefault('ROS_DOMAIN_ID', '61')
    env.pop('ROS_LOCALHOST_ONLY', None)
    tmp = tempfile.mkdtemp(prefix='bench_recorder_')
    rows = []
    try:
        for comp in ('none', 'zstd', 'lz4'):
            rows.append(one(env, tmp, f'r100_{comp}', comp,
                            ['--rate', '100', '--load-rate', '100'], a.seconds))
            rows.append(one(env, tmp, f'flat_{comp}', comp, ['--rate', '100', '--flat-out'],
                            a.seconds))
        if not a.skip_long:
            rows.append(one(env, tmp, 'suite100_plus_1kHz', 'zstd',
                            ['--rate', '100', '--load-rate', '1000'], a.long))
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    head = f'{"run":22s} {"comp":5s} {"s":>6s} {"published":>9s} {"written":>8s} {"lost":>5s} ' \
           f'{"msg/s":>7s} {"MB/s":>7s} {"fileMB/s":>8s} {"CPU%":>6s}'
    print(head)
    for r in rows:
        if 'error' in r:
            print(f'{r["name"]:22s} {r["compression"]:5s} error: {r["error"]}')
            continue
        print(f'{r["name"]:22s} {r["compression"]:5s} {r["seconds"]:6.1f} {r["published"]:9d} '
              f'{r["written"]:8d} {r["lost"]:5d} {r["msgs_per_s"]:7d} '
              f'{r["payload_MB_per_s"]:7.3f} {r["file_MB_per_s"]:8.3f} '
              f'{r["recorder_cpu_percent_of_one_core"]:6.1f}')
    print(json.dumps(rows))
    return 0


if __name__ == '__main__':
    sys.exit(main())
