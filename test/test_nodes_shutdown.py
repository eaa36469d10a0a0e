"""A Ctrl-C that lands while a callback publishes ends the node quietly (base.QuietNode): the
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
from arm_selforg.nodes import base

class Probe(base.QuietNode if sys.argv[1] == 'quiet' else Node):
    def __init__(self):
        super().__init__('shutdown_probe')
        self.pub = self.create_publisher(Float64, 'x', 10)
        self.create_timer(0.05, self.tick)

    def tick(self):
        self.context.try_shutdown()        # as rclpy's SIGINT handler does, mid-callback
        self.pub.publish(Float64(data=1.0))

    def on_shutdown(self):
        pass

sys.exit(base.run('shutdown_probe', Probe, [sys.argv[0]]))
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
