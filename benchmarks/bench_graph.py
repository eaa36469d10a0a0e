"""Benchmark of the node graph (figures, not a pass/fail test).

    source scripts/env.sh && ROS_DOMAIN_ID=20 python benchmarks/bench_graph.py [--quick]

1. lockstep steps/s through the graph: targets + controller + metrics as separate processes,
   from the controller's "lockstep starts" to "max_steps reached" log lines;
2. the controller at 100 Hz real time, in this process (targets and metrics as processes):
   its CPU time per wall second (% of one core) and the loop jitter |t_k+1 - t_k - dt| of
   its timer ticks (median, p99, max);
for the EventsExecutor (the nodes' default) and the SingleThreadedExecutor, and the
EventsExecutor with the controller's ``sched_priority: 50`` (SCHED_FIFO).
Targets (issue 3): lockstep >= 2000 steps/s; 100 Hz with p99 jitter < 2 ms; < 15 % of a core.
"""
from __future__ import annotations

import argparse
import os
import re
import signal
import subprocess
import sys
import tempfile
import time

import numpy as np

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CONFIG = os.path.join(REPO, 'config', 'ed.yaml')


def spawn(name, env, log_dir, *params):
    cmd = [sys.executable, '-m', f'arm_selforg.nodes.{name}', '--ros-args', '--params-file',
           CONFIG]
    for p in params:
        cmd += ['-p', p]
    log = open(os.path.join(log_dir, f'{name}.log'), 'w')
    return subprocess.Popen(cmd, env=env, stdout=log, stderr=subprocess.STDOUT,
                            start_new_session=True)


def stop(*procs):
    for p in procs:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGINT)
    for p in procs:
        try:
            p.wait(15)
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()


def ros_time(line: str) -> float:
    return float(re.search(r'\[(\d+\.\d+)\]', line).group(1))


def lockstep(env, steps: int) -> float:
    with tempfile.TemporaryDirectory() as d:
        common = ['time_mode:=lockstep', f'max_steps:={steps}']
        procs = [spawn('metrics', env, d, 'use_sim_time:=true'),
                 spawn('targets', env, d, 'use_sim_time:=true', *common),
                 spawn('controller', env, d, *common)]
        log = os.path.join(d, 'controller.log')
        try:
            end = time.monotonic() + 300
            while time.monotonic() < end:
                text = open(log).read()
                if 'max_steps' in text and 'reached' in text:
                    break
                time.sleep(0.2)
            lines = open(log).read().splitlines()
        finally:
            stop(*procs)
        t0 = ros_time(next(s for s in lines if 'lockstep starts' in s))
        t1 = ros_time(next(s for s in lines if 'reached' in s))
        return steps / (t1 - t0)


def realtime(env, seconds: float, executor: str, priority: int = 0) -> dict:
    """The controller in this process at 100 Hz; targets and metrics as processes."""
    os.environ.update({k: env[k] for k in ('ROS_DOMAIN_ID', 'ROS_AUTOMATIC_DISCOVERY_RANGE')})
    import rclpy

    from arm_selforg.nodes.executor import ros_executor
    from arm_selforg.nodes.controller import Controller
    with tempfile.TemporaryDirectory() as d:
        procs = [spawn('metrics', env, d, 'use_sim_time:=true'),
                 spawn('targets', env, d, 'use_sim_time:=true')]
        rclpy.init(args=['bench', '--ros-args', '--params-file', CONFIG, '-p',
                         f'sched_priority:={priority}'])
        os.environ['ARM_SELFORG_EXECUTOR'] = executor
        node = Controller()
        ex = ros_executor()
        ex.add_node(node)
        ticks = []
        inner = node.on_timer

        def timed():
            ticks.append(time.monotonic_ns())
            inner()
        node.destroy_timer(node.timer)
        node.timer = node.create_timer(node.params.dt, timed, clock=node.steady)
        try:
            end = time.monotonic() + 60
            while node.inputs.targets.latest is None and time.monotonic() < end:   # targets in
                ex.spin_once(timeout_sec=0.1)
            warm = time.monotonic() + 2.0
            while time.monotonic() < warm:
                ex.spin_once(timeout_sec=0.1)
            ticks.clear()
            steps0 = node.arm.step
            cpu0, wall0 = time.process_time(), time.monotonic()
            while time.monotonic() < wall0 + seconds:
                ex.spin_once(timeout_sec=0.1)
            cpu, wall = time.process_time() - cpu0, time.monotonic() - wall0
            steps = node.arm.step - steps0
        finally:
            ex.shutdown()
            node.destroy_node()
            rclpy.try_shutdown()
            stop(*procs)
    t = (np.array(ticks) - ticks[0]) * 1e-9
    period = 0.01
    dev = np.abs(np.diff(t) - period)            # tick-to-tick deviation from dt
    return {'cpu_pct': 100.0 * cpu / wall, 'steps_per_s': steps / wall,
            'jitter_median_ms': 1e3 * float(np.median(dev)),
            'jitter_p99_ms': 1e3 * float(np.percentile(dev, 99)),
            'jitter_max_ms': 1e3 * float(dev.max()), 'ticks': len(ticks)}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--quick', action='store_true', help='shorter runs')
    ap.add_argument('--steps', type=int, default=20000, help='lockstep steps (default 20000)')
    ap.add_argument('--seconds', type=float, default=20.0, help='real-time window (s)')
    args = ap.parse_args()
    if args.quick:
        args.steps, args.seconds = 5000, 8.0
    env = dict(os.environ)
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    env.pop('ROS_LOCALHOST_ONLY', None)
    env.setdefault('ROS_DOMAIN_ID', '20')
    print(f'machine: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f} '
          f'(other jobs share it); ROS_DOMAIN_ID {env["ROS_DOMAIN_ID"]}')
    for executor in ('events', 'single'):
        env['ARM_SELFORG_EXECUTOR'] = executor
        rate = lockstep(env, args.steps)
        print(f'[{executor:6s}] lockstep through 3 processes: {rate:7.0f} steps/s '
              f'({args.steps} steps; target >= 2000)', flush=True)
    for executor, priority in (('events', 0), ('single', 0), ('events', 50)):
        env['ARM_SELFORG_EXECUTOR'] = executor
        r = realtime(env, args.seconds, executor, priority)
        tag = executor + (f' + SCHED_FIFO {priority}' if priority else '')
        print(f'[{tag}] 100 Hz real time: controller {r["cpu_pct"]:.1f} % of a core '
              f'(target < 15), {r["steps_per_s"]:.1f} steps/s, jitter median '
              f'{r["jitter_median_ms"]:.3f} ms, p99 {r["jitter_p99_ms"]:.3f} ms (target < 2), '
              f'max {r["jitter_max_ms"]:.2f} ms over {r["ticks"]} ticks', flush=True)
    print(f'load average at the end {os.getloadavg()[0]:.2f}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
