"""Benchmark of the node graph (figures, not a pass/fail test).

    source scripts/env.sh && ROS_DOMAIN_ID=20 python benchmarks/bench_graph.py [--quick]

1. lockstep steps/s through the graph: targets + controller + metrics as separate processes,
   from the controller's "lockstep starts" to "max_steps reached" log lines;
2. the controller at 100 Hz real time, in this process (targets and metrics as processes):
   its CPU time per wall second (% of one core) and the loop jitter |t_k+1 - t_k - dt| of
   its timer ticks (median, p99, max);
   and the steps its pacer skipped (a stall: "cannot keep up with real time"); beside it
   the floor (a bare node with the same traffic) and the floor's parts (:func:`floor_part`:
   the node alone, an empty timer, a publish, and the same paced by a sleeping thread);
for the EventsExecutor (the nodes' default) and the SingleThreadedExecutor, and the
EventsExecutor with the controller's ``sched_priority: 50`` (SCHED_FIFO); and the
EventsExecutor with every node on wall time (``publish_clock: false``: no /clock to send).
Goals (issue 24): lockstep > 3000 steps/s, no skipped steps; the controller at 100 Hz under
5 % of a core with p99 jitter < 1 ms (EventsExecutor). ``BEFORE`` holds the figures of the
branch point (91a718a) measured side by side with this code (docs/PERFORMANCE.md, "The
benchmarks' earlier figures"). External mode at 500 Hz / 1 kHz: benchmarks/bench_external.py.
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

BEFORE = {
    'lockstep events': '337 steps/s (runs 186, 458, 337); CPU us per step: metrics 392, '
                       'targets 624, controller 1036',
    'events': 'controller 18.7 % of a core (runs 10.3, 18.7, 21.6), jitter p99 9.4 ms; '
              '159-469 steps skipped from the start',
}
"""Figures at the branch point (commit 91a718a), by run label: medians of 3 runs alternating
with this code's on the same shared machine (load average 7-9, 2026-12-21; this code there:
lockstep 1045 steps/s, controller 15.0 % at 100 Hz, no step skipped); docs/PERFORMANCE.md,
"The benchmarks' earlier figures"."""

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


def lockstep(env, steps: int) -> tuple[float, dict]:
    """Steps/s (ROS log stamps of "lockstep starts" and "max_steps reached") and each
    process's CPU time per step (us; psutil, user + system, between the two lines as seen by
    polling the log every 50 ms)."""
    import psutil
    with tempfile.TemporaryDirectory() as d:
        common = ['time_mode:=lockstep', f'max_steps:={steps}']
        procs = [spawn('metrics', env, d, 'use_sim_time:=true'),
                 spawn('targets', env, d, 'use_sim_time:=true', *common),
                 spawn('controller', env, d, *common)]
        names = ('metrics', 'targets', 'controller')
        ps = [psutil.Process(p.pid) for p in procs]
        log = os.path.join(d, 'controller.log')
        cpu0 = cpu1 = None
        try:
            end = time.monotonic() + 300
            while time.monotonic() < end:
                text = open(log).read()
                if cpu0 is None and 'lockstep starts' in text:
                    cpu0 = [sum(p.cpu_times()[:2]) for p in ps]
                if 'max_steps' in text and 'reached' in text:
                    cpu1 = [sum(p.cpu_times()[:2]) for p in ps]
                    break
                time.sleep(0.05)
            lines = open(log).read().splitlines()
        finally:
            stop(*procs)
        t0 = ros_time(next(s for s in lines if 'lockstep starts' in s))
        t1 = ros_time(next(s for s in lines if 'reached' in s))
        cpu = {n: 1e6 * (b - a) / steps for n, a, b in zip(names, cpu0, cpu1)} \
            if cpu0 and cpu1 else {}
        return steps / (t1 - t0), cpu


def realtime(env, seconds: float, executor: str, priority: int = 0, clock: bool = True) -> dict:
    """The controller in this process at 100 Hz; targets and metrics as processes.
    ``clock``: the controller publishes /clock and the others run on it (ed.yaml); else every
    node on wall time (``publish_clock: false``, as config/external.yaml runs a real arm)."""
    os.environ.update({k: env[k] for k in ('ROS_DOMAIN_ID', 'ROS_AUTOMATIC_DISCOVERY_RANGE')})
    import rclpy

    from arm_selforg.nodes import executor as exe
    from arm_selforg.nodes.controller import Controller

    def spin(ex, timeout):          # the nodes' own loop (spin_once before it existed)
        if hasattr(exe, 'spin_for'):
            return exe.spin_for(ex, timeout)
        ex.spin_once(timeout_sec=timeout)
    ros_executor = exe.ros_executor
    with tempfile.TemporaryDirectory() as d:
        on_clock = str(clock).lower()       # the others on sim time exactly when it is sent
        procs = [spawn(name, env, d, f'use_sim_time:={on_clock}')
                 for name in ('metrics', 'targets')]
        rclpy.init(args=['bench', '--ros-args', '--params-file', CONFIG, '-p',
                         f'sched_priority:={priority}', '-p', f'publish_clock:={on_clock}'])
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
                spin(ex, 0.1)
            warm = time.monotonic() + 2.0
            while time.monotonic() < warm:
                spin(ex, 0.1)
            ticks.clear()
            steps0 = node.arm.step
            cpu0, wall0 = time.process_time(), time.monotonic()
            while time.monotonic() < wall0 + seconds:
                spin(ex, 0.1)
            cpu, wall = time.process_time() - cpu0, time.monotonic() - wall0
            steps = node.arm.step - steps0
            skipped = node.pacer.skipped        # since the start, warm-up included
            traffic = sent_per_step(node)
            ex.shutdown()
            node.destroy_node()
            floor_pct = floor(traffic, node.params.dt, seconds, ros_executor, spin) \
                if executor == 'events' and not priority else None
        finally:
            rclpy.try_shutdown()
            stop(*procs)
    t = (np.array(ticks) - ticks[0]) * 1e-9
    period = 0.01
    dev = np.abs(np.diff(t) - period)            # tick-to-tick deviation from dt
    return {'cpu_pct': 100.0 * cpu / wall, 'steps_per_s': steps / wall,
            'jitter_median_ms': 1e3 * float(np.median(dev)),
            'jitter_p99_ms': 1e3 * float(np.percentile(dev, 99)),
            'jitter_max_ms': 1e3 * float(dev.max()), 'ticks': len(ticks), 'skipped': skipped,
            'floor_pct': floor_pct, 'topics': [t for t, _, _ in traffic]}


def sent_per_step(node) -> list:
    """What the controller published each step to somebody: (topic, publisher QoS, the last
    message), for the topics that had readers (it publishes only those)."""
    out = node.out
    pairs = [(node.pub_clock, node.clock_msg), (out.pub_js, out.js),
             (out.pub_hand, out.hand_msg), (out.pub_int, out.int_msg)]
    return [(p.topic_name, p.qos_profile, m) for p, m in pairs
            if p is not None and p.get_subscription_count() > 0]


def floor(traffic, dt: float, seconds: float, ros_executor, spin) -> float:
    """The middleware's share: a bare rclpy node in this process that, on a ``dt`` timer,
    publishes the controller's messages of one step to the same readers (``traffic``) and
    takes the targets stream as the controller does, no model, no Python of ours; % of a
    core. What the controller costs above it is ours to remove."""
    import rclpy
    from geometry_msgs.msg import PoseArray
    from rclpy.node import Node

    from arm_selforg.graph import topics as T
    from arm_selforg.nodes.qos import qos_latched
    node = Node('floor')
    pubs = [(node.create_publisher(type(m), topic, qos), m) for topic, qos, m in traffic]

    def tick():
        for pub, msg in pubs:
            pub.publish(msg)
    node.create_subscription(PoseArray, T.TOPIC_TARGETS, lambda _m: None, qos_latched(1000),
                             raw=True)      # as the controller takes them
    node.create_timer(dt, tick, clock=rclpy.clock.Clock(
        clock_type=rclpy.clock.ClockType.STEADY_TIME))
    ex = ros_executor()
    ex.add_node(node)
    try:
        warm = time.monotonic() + 2.0
        while time.monotonic() < warm:
            spin(ex, 0.1)
        cpu0, wall0 = time.process_time(), time.monotonic()
        while time.monotonic() < wall0 + seconds:
            spin(ex, 0.1)
        return 100.0 * (time.process_time() - cpu0) / (time.monotonic() - wall0)
    finally:
        ex.shutdown()
        node.destroy_node()


PARTS = ('idle', 'timer', 'timer+publish', 'thread', 'thread+publish')
"""The floor's parts (:func:`floor_part`), each alone in its own process."""


def floor_part(part: str, dt: float, seconds: float) -> float:
    """What a bare rclpy node costs with no readers and no messages in, % of a core:
    ``idle`` (the node and the EventsExecutor only), ``timer`` (an empty steady ``dt`` timer),
    ``timer+publish`` (a /clock-sized message published on it), ``thread`` and
    ``thread+publish`` (the same paced by a Python thread sleeping to each deadline instead
    of the executor's timer). What the middleware and rclpy's timer cost at a rate before
    any model or reader."""
    import threading

    import rclpy
    from rclpy.node import Node
    from rosgraph_msgs.msg import Clock

    from arm_selforg.nodes import executor as exe
    rclpy.init()
    node = Node('floor_part')
    pub, msg = node.create_publisher(Clock, '/floor_part', 10), Clock()
    send = part.endswith('+publish')
    done = threading.Event()

    def paced():
        t = time.monotonic()
        while not done.is_set():
            t += dt
            time.sleep(max(0.0, t - time.monotonic()))
            if send:
                pub.publish(msg)
    if part.startswith('timer'):
        node.create_timer(dt, (lambda: pub.publish(msg)) if send else (lambda: None),
                          clock=rclpy.clock.Clock(clock_type=rclpy.clock.ClockType.STEADY_TIME))
    thread = threading.Thread(target=paced, daemon=True) if part.startswith('thread') else None
    if thread:
        thread.start()
    ex = exe.ros_executor('events')
    ex.add_node(node)
    try:
        warm = time.monotonic() + 2.0
        while time.monotonic() < warm:
            exe.spin_for(ex, 0.1)
        cpu0, wall0 = time.process_time(), time.monotonic()
        while time.monotonic() < wall0 + seconds:
            exe.spin_for(ex, 0.1)
        return 100.0 * (time.process_time() - cpu0) / (time.monotonic() - wall0)
    finally:
        done.set()
        if thread:
            thread.join()
        ex.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()


def floor_parts(env, seconds: float) -> dict:
    """:func:`floor_part` of each of :data:`PARTS` at 100 Hz, each in a process of its own."""
    out = {}
    for part in PARTS:
        res = subprocess.run([sys.executable, os.path.abspath(__file__), '--floor-part', part,
                              '--seconds', str(seconds)], env=env, capture_output=True,
                             text=True, timeout=seconds + 120)
        out[part] = float(res.stdout.split()[-1]) if res.returncode == 0 else float('nan')
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--quick', action='store_true', help='shorter runs')
    ap.add_argument('--steps', type=int, default=20000, help='lockstep steps (default 20000)')
    ap.add_argument('--seconds', type=float, default=20.0, help='real-time window (s)')
    ap.add_argument('--floor-part', choices=PARTS, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.floor_part:
        print(f'{floor_part(args.floor_part, 0.01, args.seconds):.3f}')
        return 0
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
        rate, cpu = lockstep(env, args.steps)
        per = ', '.join(f'{n} {v:.0f}' for n, v in cpu.items())
        print(f'[{executor:6s}] lockstep through 3 processes: {rate:7.0f} steps/s '
              f'({args.steps} steps; goal > 3000); CPU us per step: {per}', flush=True)
        if f'lockstep {executor}' in BEFORE:
            print(f'    before (91a718a): {BEFORE[f"lockstep {executor}"]}')
    for executor, priority, clock in (('events', 0, True), ('events', 0, False),
                                      ('single', 0, True), ('events', 50, True)):
        env['ARM_SELFORG_EXECUTOR'] = executor
        r = realtime(env, args.seconds, executor, priority, clock)
        tag = executor + (f' + SCHED_FIFO {priority}' if priority else '') + \
            ('' if clock else ', wall time (publish_clock false)')
        print(f'[{tag}] 100 Hz real time: controller {r["cpu_pct"]:.1f} % of a core '
              f'(goal < 5), {r["steps_per_s"]:.1f} steps/s, jitter median '
              f'{r["jitter_median_ms"]:.3f} ms, p99 {r["jitter_p99_ms"]:.3f} ms (goal < 1), '
              f'max {r["jitter_max_ms"]:.2f} ms over {r["ticks"]} ticks; {r["skipped"]} steps '
              'skipped from the start', flush=True)
        if r['floor_pct'] is not None:
            print(f'    floor: a bare rclpy node publishing the same messages per step '
                  f'({", ".join(r["topics"])}) to the same readers and taking targets: '
                  f'{r["floor_pct"]:.1f} % of a core', flush=True)
        if tag in BEFORE:
            print(f'    before (91a718a): {BEFORE[tag]}')
    parts = floor_parts(env, args.seconds)
    print('the floor\'s parts at 100 Hz, a bare node, no readers, nothing in (% of a core): ' +
          ', '.join(f'{k} {v:.1f}' for k, v in parts.items()), flush=True)
    print(f'load average at the end {os.getloadavg()[0]:.2f}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
