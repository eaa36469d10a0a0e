"""The drivers share one command side (nodes/arm_driver.py: ArmDriver, issue 20 item 6): each
driver module holds only its plant, and the stale-command rule is one for both."""
import inspect
from types import SimpleNamespace

from arm_selforg.nodes.arm_driver import ArmDriver
from arm_selforg.nodes.mock_arm_driver import MockArmDriver
from arm_selforg.nodes.mujoco_arm_driver import MujocoArmDriver


def test_each_driver_is_only_its_plant():
    for cls in (MockArmDriver, MujocoArmDriver):
        assert cls.__bases__ == (ArmDriver,)
        own = {n for n, v in vars(cls).items() if inspect.isfunction(v)}
        assert own == {'__init__', 'advance', 'fill'}, (cls.__name__, own)


def driver(timeout, last_cmd_ns):
    warned = []
    return SimpleNamespace(cfg={'command_timeout': timeout}, last_cmd_ns=last_cmd_ns,
                           cmd=[0.5, -0.5], zero=lambda: [0.0, 0.0], warned=warned,
                           warn=lambda key, text, period=2.0: warned.append(key))


def test_a_stale_command_is_zeroed_after_command_timeout_and_held_with_0():
    """command_timeout s without a command: zero velocity and a warning (none before any
    command came); 0: the last command is held, as forward_command_controller does."""
    s = 1_000_000_000
    d = driver(0.1, 10 * s)
    assert ArmDriver.command_at(d, 10 * s + s // 20) == [0.5, -0.5] and not d.warned
    assert ArmDriver.command_at(d, 11 * s) == [0.0, 0.0] and d.warned == ['stale']
    d = driver(0.1, None)
    assert ArmDriver.command_at(d, 11 * s) == [0.0, 0.0] and not d.warned
    d = driver(0.0, 10 * s)
    assert ArmDriver.command_at(d, 1000 * s) == [0.5, -0.5] and not d.warned
