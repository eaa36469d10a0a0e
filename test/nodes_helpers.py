"""Helpers for the node tests: start node processes, stop them, a probe node in the test."""
from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import threading
import time

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CONFIG = os.path.join(REPO, 'config')


def copy_sources(dest):
    """The package's files (tracked and new, not ignored) copied to dest: keeps colcon from
    crawling .venv, runs/ and build folders."""
    files = subprocess.run(['git', 'ls-files', '--cached', '--others', '--exclude-standard'],
                           cwd=REPO, capture_output=True, text=True, check=True).stdout.split()
    for rel in files:
        src = os.path.join(REPO, rel)
        if rel.startswith(('.', 'test/', 'benchmarks/')) or not os.path.isfile(src):
            continue
        os.makedirs(os.path.dirname(os.path.join(dest, rel)), exist_ok=True)
        shutil.copy2(src, os.path.join(dest, rel))


def start_node(name: str, env: dict, log_dir, *, config: str = 'ed.yaml', extra_files=(),
               params: dict | None = None, remaps: dict | None = None) -> subprocess.Popen:
    """``python -m arm_selforg.nodes.<name>`` with the YAML, extra YAML files and -p values;
    output to ``log_dir/<name>.log``."""
    cmd = [sys.executable, '-m', f'arm_selforg.nodes.{name}', '--ros-args',
           '--params-file', os.path.join(CONFIG, config)]
    for f in extra_files:
        cmd += ['--params-file', str(f)]
    for k, v in (params or {}).items():
        cmd += ['-p', f'{k}:={v}']
    for k, v in (remaps or {}).items():
        cmd += ['-r', f'{k}:={v}']
    log = open(os.path.join(str(log_dir), f'{name}.log'), 'w', encoding='utf-8')
    proc = subprocess.Popen(cmd, env=env, stdout=log, stderr=subprocess.STDOUT,
                            stdin=subprocess.DEVNULL, start_new_session=True)
    proc.log_path = log.name
    log.close()
    return proc


def log_text(proc) -> str:
    with open(proc.log_path, encoding='utf-8', errors='replace') as fh:
        return fh.read()


def stop(*procs, timeout: float = 15.0) -> list[int]:
    """SIGINT each in turn, waiting for it to exit before the next (all within ``timeout``),
    SIGKILL what is left; returns the exit codes. In turn, not at once: a node whose DDS
    participant goes while Fast DDS takes in another node's leaving can spin there past the
    node's 5 s bound (docs/CHOICES.md, "a node's exit"): Fast DDS's to fix, not what these
    tests test."""
    end = time.monotonic() + timeout
    for p in procs:
        try:
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGINT)
            p.wait(max(0.1, end - time.monotonic()))
        except subprocess.TimeoutExpired:
            os.kill(p.pid, signal.SIGUSR1)     # the node prints its stacks into its log
            time.sleep(0.5)
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()
    return [p.returncode for p in procs]


class Probe:
    """An rclpy node in its own context on the test's domain, spun in a thread."""

    def __init__(self, env: dict, name: str = 'probe'):
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = env['ROS_AUTOMATIC_DISCOVERY_RANGE']
        os.environ.pop('ROS_LOCALHOST_ONLY', None)
        self.context = Context()
        from rclpy.signals import SignalHandlerOptions
        rclpy.init(context=self.context, domain_id=int(env['ROS_DOMAIN_ID']),
                   signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.lock = threading.Lock()
        self.received: dict[str, list] = {}
        self._run = True
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _spin(self):
        while self._run and self.context.ok():
            self.executor.spin_once(timeout_sec=0.05)

    def subscribe(self, msg_type, topic: str, qos=None):
        from arm_selforg.nodes.qos import qos_stream
        self.received[topic] = []

        def cb(msg, topic=topic):
            with self.lock:
                self.received[topic].append(msg)
        return self.node.create_subscription(msg_type, topic, cb, qos or qos_stream(5000))

    def messages(self, topic: str) -> list:
        with self.lock:
            return list(self.received[topic])

    def call(self, srv_type, name: str, request, timeout: float = 10.0):
        client = self.node.create_client(srv_type, name)
        try:
            if not client.wait_for_service(timeout_sec=timeout):
                raise TimeoutError(f'service {name} not available')
            future = client.call_async(request)
            end = time.monotonic() + timeout
            while not future.done() and time.monotonic() < end:
                time.sleep(0.02)
            if not future.done():
                raise TimeoutError(f'service {name} did not answer')
            return future.result()
        finally:
            self.node.destroy_client(client)

    def set_parameters(self, node: str, **values):
        from rcl_interfaces.srv import SetParameters
        from rclpy.parameter import Parameter
        req = SetParameters.Request(parameters=[Parameter(k, value=v).to_parameter_msg()
                                                for k, v in values.items()])
        return self.call(SetParameters, f'/{node}/set_parameters', req).results

    def get_parameters(self, node: str, *names):
        from rcl_interfaces.srv import GetParameters
        from rclpy.parameter import parameter_value_to_python
        res = self.call(GetParameters, f'/{node}/get_parameters',
                        GetParameters.Request(names=list(names)))
        return [parameter_value_to_python(v) for v in res.values]

    def dump(self, node: str) -> dict:
        """Every parameter of ``node`` with its value, as ``ros2 param dump`` collects them
        (list_parameters, then get_parameters; unset ones are left out, as dump writes them
        as null)."""
        from rcl_interfaces.srv import ListParameters
        names = list(self.call(ListParameters, f'/{node}/list_parameters',
                               ListParameters.Request()).result.names)
        values = self.get_parameters(node, *names)
        return {k: v for k, v in zip(names, values) if v is not None}

    def describe(self, node: str, *names):
        from rcl_interfaces.srv import DescribeParameters
        return self.call(DescribeParameters, f'/{node}/describe_parameters',
                         DescribeParameters.Request(names=list(names))).descriptors

    def close(self):
        self._run = False
        self.thread.join(5.0)
        self.executor.shutdown()
        self.node.destroy_node()
        self.context.try_shutdown()


def write_yaml(path, **values) -> str:
    """A /** ros__parameters file with ``values``."""
    import yaml
    with open(path, 'w', encoding='utf-8') as fh:
        yaml.safe_dump({'/**': {'ros__parameters': values}}, fh)
    return str(path)


def mujoco_lockstep(env: dict, folder, steps: int, config: str = 'ed.yaml') -> dict:
    """The suite with ``config`` through mujoco_arm_driver in lockstep for ``steps`` steps:
    {step: (joint names, positions)} of the driver's joint_states (stamped k * dt), every
    node stopped with exit 0 (asserted)."""
    import pytest
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray
    from arm_selforg.graph.topics import TOPIC_INTERNALS, TOPIC_JOINT_STATES
    from common import wait_for
    extra = write_yaml(os.path.join(str(folder), 'ls.yaml'), time_mode='lockstep',
                       publish_clock=True, max_steps=steps, wait_for_subscribers=2)
    files = [os.path.join(CONFIG, 'mujoco.yaml'), extra]
    probe = Probe(env)
    probe.subscribe(JointState, TOPIC_JOINT_STATES)
    probe.subscribe(Float64MultiArray, TOPIC_INTERNALS)   # the controller waits for us
    procs = [start_node('mujoco_arm_driver', env, folder, config=config, extra_files=files)]
    # the probe must hear the driver (it offers step 0 until the first command) before the
    # graph steps: discovery can lag on a busy machine
    if not wait_for(lambda: probe.messages(TOPIC_JOINT_STATES), timeout=60):
        log = log_text(procs[0])[-1500:]
        stop(*procs)
        probe.close()
        pytest.fail(f'the driver was not heard: {log}')
    procs += [start_node(name, env, folder, config=config, extra_files=files,
                         params={'use_sim_time': 'true'}) for name in ('metrics', 'targets')]
    procs.append(start_node('controller', env, folder, config=config, extra_files=files))

    def by_step():
        out = {}
        for m in probe.messages(TOPIC_JOINT_STATES):
            out.setdefault((m.header.stamp.sec * 10**9 + m.header.stamp.nanosec) // 10**7,
                           (tuple(m.name), tuple(m.position)))
        return out
    try:
        assert wait_for(lambda: len(by_step()) >= steps, timeout=180), \
            [log_text(p)[-1500:] for p in procs]
    finally:
        codes = stop(*procs)
        probe.close()
    assert codes == [0, 0, 0, 0], [log_text(p)[-1500:] for p in procs]
    return by_step()
