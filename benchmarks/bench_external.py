"""Benchmark of the controller with an external arm at a real arm's rates (figures, no test).

    source scripts/env.sh && ROS_DOMAIN_ID=21 python benchmarks/bench_external.py [--quick]
        [--robots planar ur5 panda] [--rates 500 1000] [--sched-priority 50]

For each arm (the paper's 2 joints, the UR5's 6, the Panda's 7) and each rate R (500 Hz: a UR
arm's driver; 1 kHz: Franka), as separate processes: the mock
arm driver publishing ``joint_states`` at R, the targets node (real time, 100 Hz) and the
controller in external mode with dt = 1 / R (``publish_clock`` false: every stamp is wall
time). A probe node in this process subscribes to ``joint_states`` and
``forward_velocity_controller/commands`` and prints:

* the controller's CPU time per wall second (% of one core; psutil, user + system, over the
  measured window);
* the latency from a joint_states message to the command it caused: the command's receipt
  here minus the publication of the newest joint_states published before the command was
  (the middleware's source and reception timestamps, wall clock: independent of when this
  process runs its callbacks); the controller answers each joint_states at once, so the
  newest one before its command is the one it used unless it was more than a period late
  (then "unanswered" counts it); median, p99 and max;
* unanswered: joint_states after which no command was published before the next
  joint_states (dropped or late answers); the rates of both streams received here;
* the same for the floor: a bare rclpy node in the controller's place that answers each
  joint_states with a command (:func:`floor_node`): what the middleware costs at that rate.

``--sched-priority P`` runs the controller (its ``sched_priority``) and the floor SCHED_FIFO at
P, as a robot computer runs a controller; the mock driver and the probe stay on the normal
scheduler. The machine is 2 shared cores (other jobs run): the load average is printed with the
figures.
"""
from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import tempfile
import time

import numpy as np
import psutil

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CONFIG = os.path.join(REPO, 'config', 'ed.yaml')

BEFORE = {
    500: 'controller 35.9 % of a core, latency median 4.41 ms, p99 20.4 ms, 56 % of the '
         'joint_states unanswered',
    1000: 'controller 35.7 % of a core, latency median 4.28 ms, p99 98 ms, 66 % unanswered',
}
"""The same benchmark at the branch point (commit 91a718a: the controller stepped on its own
timer at 1 / dt and answered the newest joint_states at its next tick): medians of 3 runs
alternating with this code's, 10 s each, load average 7-9 (2026-12-21; the driver reached only
330-470 joint_states a second there). This code in the same runs: 500 Hz 29.0 %, median
3.3 ms, p99 18.6 ms, 34 % unanswered; 1 kHz 28.9 %, median 3.6 ms, p99 284 ms, 55 %."""


ROBOTS = {'planar': [CONFIG], 'ur5': [CONFIG, os.path.join(REPO, 'config', 'ur5.yaml')],
          'panda': [CONFIG, os.path.join(REPO, 'config', 'panda.yaml')]}
"""The arms measured (--robots), by their parameter files: the paper's 2 joints, a 6- and a
7-joint chain."""


def joint_count(robot: str) -> int:
    """The joints of ``robot``'s arm, as the nodes read them from its parameter files."""
    from arm_selforg.core.config import file_layer, resolve
    from arm_selforg.graph.joints import joints_of
    return joints_of(resolve([file_layer(f) for f in ROBOTS[robot]], strict=False).params).n


def spawn(name, env, log_dir, *params, robot='planar', program=None):
    """A node of the suite (or ``program``, a command line in its place) with the robot's
    parameter files and ``params``."""
    cmd = (program or [sys.executable, '-m', f'arm_selforg.nodes.{name}']) + ['--ros-args']
    for f in ROBOTS[robot]:
        cmd += ['--params-file', f]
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


def latencies(js, cmd):
    """Latency (s) of each command: its receipt here minus the publication of the newest
    joint_states published before the command was (both the middleware's timestamps, wall
    clock, ns); and how many joint_states had no command published before the next one."""
    js_pub = np.sort(np.array([s for s, _ in js], dtype=np.int64))
    cmd_pub = np.array([s for s, _ in cmd], dtype=np.int64)
    cmd_recv = np.array([r for _, r in cmd], dtype=np.int64)
    idx = np.searchsorted(js_pub, cmd_pub, side='right') - 1
    ok = idx >= 0
    lat = (cmd_recv[ok] - js_pub[idx[ok]]) * 1e-9
    answered = np.zeros(len(js_pub), dtype=bool)
    answered[idx[ok]] = True
    return lat, int((~answered[:-1]).sum())


def floor_node(n_joints: int, priority: int = 0) -> int:
    """The middleware's share (``--floor-node N``, run as the controller's stand-in): a bare
    rclpy node that answers each joint_states with an N-joint command, the controller's QoS,
    executor and process entry (:func:`arm_selforg.nodes.entry.run`), no model and no Python
    of ours; until Ctrl-C. ``priority`` > 0: SCHED_FIFO at it, as the controller's
    ``sched_priority``, by the controller's own call (:func:`~arm_selforg.nodes.executor.
    realtime_scheduling`: a warning where it may not)."""
    from rclpy.node import Node
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    from arm_selforg.graph import topics as T
    from arm_selforg.nodes.entry import run
    from arm_selforg.nodes.executor import realtime_scheduling
    from arm_selforg.nodes.qos import qos_stream

    class Floor(Node):
        def __init__(self):
            super().__init__('controller')
            if priority > 0:
                realtime_scheduling(self, priority)
            pub = self.create_publisher(Float64MultiArray, T.TOPIC_COMMANDS, qos_stream(10))
            cmd = Float64MultiArray(data=[0.0] * n_joints)
            self.create_subscription(JointState, T.TOPIC_JOINT_STATES,
                                     lambda _m: pub.publish(cmd), qos_stream(10))

        def on_shutdown(self):
            pass
    ros = sys.argv.index('--ros-args') if '--ros-args' in sys.argv else len(sys.argv)
    return run('controller', Floor, sys.argv[:1] + sys.argv[ros:])


def run_rate(env, rate: float, seconds: float, robot: str = 'planar',
             floor_joints: int = 0, priority: int = 0) -> dict:
    """The controller (or, with ``floor_joints``, the bare node of :func:`floor_node`) with an
    external ``robot`` against the mock driver at ``rate``; ``priority`` > 0 runs it
    SCHED_FIFO (the controller's ``sched_priority``)."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    from arm_selforg.graph import topics as T
    from arm_selforg.nodes.qos import qos_stream
    dt = 1.0 / rate
    with tempfile.TemporaryDirectory() as d:
        bare = [sys.executable, os.path.abspath(__file__), '--floor-node',
                str(floor_joints), '--sched-priority', str(priority)] if floor_joints else None
        procs = [spawn('targets', env, d, 'use_sim_time:=false', robot=robot),
                 spawn('mock_arm_driver', env, d, f'rate:={rate}', 'command_timeout:=0.5',
                       'use_sim_time:=false', robot=robot),
                 spawn('controller', env, d, 'arm_interface:=external', f'dt:={dt}',
                       'publish_clock:=false', f'sched_priority:={priority}', robot=robot,
                       program=bare)]
        ctx = rclpy.Context()
        rclpy.init(context=ctx, args=['probe'])
        node = rclpy.create_node('external_probe', context=ctx)
        js, cmd = [], []            # (source, received) timestamps, ns (the middleware's)

        def on_js(msg, info):
            js.append((info['source_timestamp'], info['received_timestamp']))

        def on_cmd(msg, info):
            cmd.append((info['source_timestamp'], info['received_timestamp']))
        node.create_subscription(JointState, T.TOPIC_JOINT_STATES, on_js, qos_stream(10_000))
        node.create_subscription(Float64MultiArray, T.TOPIC_COMMANDS, on_cmd,
                                 qos_stream(10_000))
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        ctrl = psutil.Process(procs[2].pid)
        try:
            end = time.monotonic() + 90
            while len(cmd) < 200 and time.monotonic() < end:   # warmed up, answering
                ex.spin_once(timeout_sec=0.05)
            warm = time.monotonic() + 1.0
            while time.monotonic() < warm:
                ex.spin_once(timeout_sec=0.05)
            js.clear()
            cmd.clear()
            c0, w0 = sum(ctrl.cpu_times()[:2]), time.monotonic()
            while time.monotonic() < w0 + seconds:
                ex.spin_once(timeout_sec=0.05)
            cpu, wall = sum(ctrl.cpu_times()[:2]) - c0, time.monotonic() - w0
            n_js, n_cmd = len(js), len(cmd)
            lat, unanswered = latencies(js, cmd)
        finally:
            ex.shutdown()
            node.destroy_node()
            rclpy.try_shutdown(context=ctx)
            stop(*procs)
    if len(lat) == 0:
        return {'cpu_pct': 100.0 * cpu / wall, 'js': n_js, 'cmd': n_cmd}
    return {'cpu_pct': 100.0 * cpu / wall, 'median_ms': 1e3 * float(np.median(lat)),
            'p99_ms': 1e3 * float(np.percentile(lat, 99)), 'max_ms': 1e3 * float(lat.max()),
            'unanswered': unanswered, 'js': n_js, 'cmd': n_cmd}


def report(tag: str, r: dict, seconds: float) -> None:
    head = f'{tag} {r["cpu_pct"]:.1f} % of a core'
    if 'median_ms' not in r:
        print(f'{head}; no command matched ({r["js"]} joint_states, {r["cmd"]} commands)')
        return
    print(f'{head} (goal < 15 at 500 Hz); joint_states -> command latency median '
          f'{r["median_ms"]:.3f} ms, p99 {r["p99_ms"]:.3f} ms (goal < 1), max '
          f'{r["max_ms"]:.2f} ms; {r["unanswered"]} of {r["js"]} joint_states unanswered, '
          f'{r["cmd"]} commands in {seconds:g} s (joint_states at '
          f'{r["js"] / seconds:.0f} Hz)', flush=True)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--quick', action='store_true', help='shorter runs (8 s a rate)')
    ap.add_argument('--seconds', type=float, default=20.0, help='measured window per rate (s)')
    ap.add_argument('--rates', type=float, nargs='+', default=[500.0, 1000.0])
    ap.add_argument('--robots', nargs='+', choices=list(ROBOTS), default=list(ROBOTS),
                    help='arms (default all: 2, 6 and 7 joints)')
    ap.add_argument('--sched-priority', type=int, default=0, metavar='P',
                    help='run the controller and the floor SCHED_FIFO at P (the controller\'s '
                    'sched_priority; needs CAP_SYS_NICE), as on a robot computer; default 0: '
                    'the normal scheduler')
    ap.add_argument('--floor-node', type=int, metavar='N', help=argparse.SUPPRESS)
    argv = sys.argv[1:]
    args = ap.parse_args(argv[:argv.index('--ros-args')] if '--ros-args' in argv else argv)
    if args.floor_node:
        return floor_node(args.floor_node, args.sched_priority)
    if args.quick:
        args.seconds = 8.0
    env = dict(os.environ)
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    env.pop('ROS_LOCALHOST_ONLY', None)
    env.setdefault('ROS_DOMAIN_ID', '21')
    os.environ.update({k: env[k] for k in ('ROS_DOMAIN_ID', 'ROS_AUTOMATIC_DISCOVERY_RANGE')})
    print(f'machine: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f} '
          f'(other jobs share it); ROS_DOMAIN_ID {env["ROS_DOMAIN_ID"]}; scheduler '
          f'{f"SCHED_FIFO {args.sched_priority}" if args.sched_priority else "normal"}')
    for robot in args.robots:
        nq = joint_count(robot)
        for rate in args.rates:
            for who, floor_joints in (('controller', 0), ('floor', nq)):
                r = run_rate(env, rate, args.seconds, robot, floor_joints, args.sched_priority)
                report(f'[external {rate:g} Hz, {robot} ({nq} joints)] {who}', r, args.seconds)
            if int(rate) in BEFORE and robot == 'planar':
                print(f'    before (91a718a): {BEFORE[int(rate)]}')
    print(f'load average at the end {os.getloadavg()[0]:.2f}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
