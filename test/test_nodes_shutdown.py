"""A Ctrl-C that lands while a callback publishes ends the node quietly (suite_node.QuietNode): the
publish fails because the context is gone, and the executor would log that with a traceback
as FATAL. Deterministic: the callback itself shuts the context down before it publishes."""
import subprocess
import sys

import pytest

pytestmark = pytest.mark.ros

SCRIPT = '''
import sys
from std_msgs.msg import Float64
from rclpy.node import Node
from arm_selforg.nodes import entry, suite_node

class Probe(suite_node.QuietNode if sys.argv[1] == 'quiet' else Node):
    def __init__(self):
        super().__init__('shutdown_probe')
        self.pub = self.create_publisher(Float64, 'x', 10)
        self.create_timer(0.05, self.tick)

    def tick(self):
        self.context.try_shutdown()        # as rclpy's SIGINT handler does, mid-callback
        self.pub.publish(Float64(data=1.0))

    def on_shutdown(self):
        pass

sys.exit(entry.run('shutdown_probe', Probe, [sys.argv[0]]))
'''


@pytest.mark.parametrize('kind', ['quiet', 'plain'])
def test_a_callback_cut_by_shutdown_ends_quietly(ros_env, kind):
    res = subprocess.run([sys.executable, '-c', SCRIPT, kind], env=ros_env, capture_output=True,
                         text=True, timeout=60)
    out = res.stdout + res.stderr
    if kind == 'plain':      # the failure this guards against, so the check can fail
        assert 'FATAL' in out and "Exception in 'timers' callback" in out, out
        return
    assert res.returncode == 0, out
    assert 'Traceback' not in out and 'FATAL' not in out and 'context is invalid' not in out, out


@pytest.mark.parametrize('node', ['controller', 'metrics'])
def test_a_node_stopped_while_it_starts_exits_quietly(ros_env, node):
    """SIGINT during the imports, around rclpy.init and while the node is built (a signal
    before rclpy's handler was lost: the node ran on): each time a prompt exit 0 and no
    traceback. up stops the siblings of a node that failed at start this way."""
    import os
    import signal
    import time
    config = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                          'config', 'ed.yaml')
    for delay in (0.3, 0.8, 1.5, 3.0):
        proc = subprocess.Popen([sys.executable, '-m', f'arm_selforg.nodes.{node}',
                                 '--ros-args', '--params-file', config], env=ros_env,
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        time.sleep(delay)
        proc.send_signal(signal.SIGINT)
        try:
            out, _ = proc.communicate(timeout=30)
        except subprocess.TimeoutExpired:
            proc.kill()
            pytest.fail(f'{node} signalled {delay} s after exec did not stop: '
                        f'{proc.communicate()[0][-2000:]}')
        assert proc.returncode == 0, (delay, out[-2000:])
        assert 'Traceback' not in out and 'FATAL' not in out, (delay, out[-2000:])


HUNG_DESTROY = '''
import ctypes, sys, time
from arm_selforg.nodes import entry

class Node:
    def destroy_node(self):
        ctypes.PyDLL(None).sleep(60)    # a C call that keeps the GIL, as the rclpy hang did

entry.DESTROY_WAIT_S = 0.5
t0 = time.monotonic()
entry.destroy_bounded(Node())
print('returned after', time.monotonic() - t0)
'''


def test_a_destroy_that_holds_the_gil_is_cut_at_the_bound():
    """The hang seen after lockstep runs: rclpy's destroy never returned and held the GIL, so
    a Python thread could not bound it. The watchdog ends the process, stacks printed."""
    res = subprocess.run([sys.executable, '-c', HUNG_DESTROY], capture_output=True, text=True,
                         timeout=30)
    assert res.returncode == 1, (res.returncode, res.stdout, res.stderr)
    assert 'returned after' not in res.stdout
    assert 'Timeout' in res.stderr and 'destroy_node' in res.stderr, res.stderr
