"""``arm_selforg up``: starts the suite as separate processes, runs, prints the metrics; stops
on --duration, SIGINT or SIGTERM leaving no process and no Fast DDS shared-memory segment
behind; a bad configuration is one clear error before anything starts."""
import glob
import os
import re
import signal
import subprocess
import sys
import tempfile

import psutil
import pytest

from common import wait_for
from nodes_helpers import CONFIG


def shm_files_of(pids) -> set:
    """The Fast DDS segments of these processes' own participants (/dev/shm/fastdds_<16 hex>
    and its _el file). Port files (fastdds_port<N>) are left out: any participant on the
    machine may create or map them, and Fast DDS keeps them on purpose."""
    out = set()
    for pid in pids:
        try:
            with open(f'/proc/{pid}/maps', encoding='utf-8') as fh:
                out |= set(re.findall(r'(/dev/shm/fastdds_[0-9a-f]{16}(?:_el)?)\b', fh.read()))
        except OSError:
            pass
    return out


def mapped_by_anyone(path: str) -> bool:
    for maps in glob.glob('/proc/[0-9]*/maps'):
        try:
            with open(maps, encoding='utf-8') as fh:
                if path in fh.read():
                    return True
        except OSError:
            pass
    return False


def start_up(env, *args):
    """``arm_selforg up``; its stderr goes to a file (``proc.err_path``) so that the test can
    wait on what it says."""
    err = tempfile.NamedTemporaryFile('w', suffix='.err', delete=False)
    proc = subprocess.Popen([sys.executable, '-m', 'arm_selforg', 'up', '--no-record', *args],
                            env=env, stdout=subprocess.PIPE, stderr=err, text=True)
    proc.err_path = err.name
    err.close()
    return proc


def err_text(proc) -> str:
    with open(proc.err_path, encoding='utf-8', errors='replace') as fh:
        return fh.read()


def watch(proc, timeout=180.0):
    """Wait until the suite steps (``up`` says so once metrics saw a step); the nodes' pids
    and Fast DDS segments."""
    children = []

    def ready():
        nonlocal children
        try:
            children = psutil.Process(proc.pid).children(recursive=True)
        except psutil.NoSuchProcess:
            return False
        return len(children) >= 3 and len(shm_files_of([c.pid for c in children])) >= 3 and \
            'stepping after' in err_text(proc)
    assert wait_for(ready, timeout=timeout), err_text(proc)[-3000:]
    return children, shm_files_of([c.pid for c in children])


def assert_clean(children, segments):
    gone, alive = psutil.wait_procs(children, timeout=5)
    assert not alive, f'orphans: {alive}'
    left = [s for s in segments if os.path.exists(s) and not mapped_by_anyone(s)]
    assert not left, f'shared memory left behind: {left}'


@pytest.mark.ros
def test_up_runs_for_duration_prints_metrics_and_leaves_nothing(ros_env):
    proc = start_up(ros_env, '--config', f'{CONFIG}/ed.yaml', '--duration', '4',
                    '--set', 'time_mode=lockstep')
    children, segments = watch(proc)
    out, _ = proc.communicate(timeout=120)
    err = err_text(proc)
    assert proc.returncode == 0, err[-3000:]
    line = [s for s in out.splitlines() if s.startswith('metrics (ED)')]
    assert line, out
    steps = int(re.search(r'steps (\d+)', line[0]).group(1))
    assert steps > 400           # lockstep: far faster than 100 steps per second
    assert 'P_close' in line[0] and 'missed steps 0' in line[0]
    assert len(children) >= 3    # separate processes
    assert_clean(children, segments)


@pytest.mark.ros
@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_up_stops_on_signal_cleanly(ros_env, sig):
    proc = start_up(ros_env, '--config', f'{CONFIG}/tp.yaml')
    children, segments = watch(proc)
    proc.send_signal(sig)
    out, _ = proc.communicate(timeout=60)
    err = err_text(proc)
    assert proc.returncode == 0, err[-3000:]
    assert re.search(r'metrics \(TP\): steps [1-9]\d*', out), out + err[-2000:]
    assert_clean(children, segments)
    assert not quiet_stop_violations(err), err[-3000:]


@pytest.mark.ros
def test_a_killed_node_stops_the_run_and_up_removes_the_segment_it_left(ros_env):
    """SIGKILL gives a node no chance to close its participant: its Fast DDS segment stays
    in /dev/shm until someone removes it. up stops the run naming the node and removes it."""
    proc = start_up(ros_env, '--config', f'{CONFIG}/ed.yaml')
    children, segments = watch(proc)
    (controller,) = [c for c in children if 'arm_selforg.nodes.controller' in c.cmdline()]
    own = {f.path[:-len('_el')] for f in controller.open_files()   # its lock files
           if re.fullmatch(r'/dev/shm/fastdds_[0-9a-f]{16}_el', f.path)}
    assert own
    os.kill(controller.pid, signal.SIGKILL)
    out, _ = proc.communicate(timeout=60)
    err = err_text(proc)
    assert proc.returncode == 1, err[-3000:]
    assert 'controller exited with status -9; stopping' in err, err[-3000:]
    left = re.search(r'controller stopped with status -9; it left its shared memory \((.*)\): '
                     r'removed', err)
    assert left and set(left.group(1).split(', ')) == own, err[-3000:]
    assert_clean(children, segments)


NOT_QUIET = ('Traceback', 'FATAL', 'context is invalid', 'RCLError', 'did not stop in time')


def quiet_stop_violations(text: str) -> list[str]:
    """Lines of a node's output that a normal Ctrl-C must not produce."""
    return [line for line in text.splitlines() if any(w in line for w in NOT_QUIET)]


def test_up_bad_configuration_is_one_line_before_start(tmp_path):
    res = subprocess.run([sys.executable, '-m', 'arm_selforg', 'up', '--no-record', '--config',
                          f'{CONFIG}/ed.yaml', '--set', 'kappa_v=-1.0'],
                         capture_output=True, text=True, timeout=60)
    assert res.returncode == 2
    assert 'kappa_v' in res.stderr and 'Traceback' not in res.stderr
    res = subprocess.run([sys.executable, '-m', 'arm_selforg', 'up', '--no-record', '--config',
                          f'{CONFIG}/ed.yaml', '--set', 'time_mode=warp'],
                         capture_output=True, text=True, timeout=60)
    assert res.returncode == 2 and 'time_mode' in res.stderr


CHILD = """
import faulthandler, signal, sys, time
faulthandler.register(signal.SIGUSR1)    # as the nodes: SIGUSR1 prints the stacks
log = sys.argv[1]
def note(what):
    with open(log, 'a') as fh:
        fh.write(f'{what} {time.monotonic()}\\n')
def on_int(*_):
    note('int')
    time.sleep(0.4)             # a node's summary and destroy take about this long
    note('exit')
    sys.exit(0)
signal.signal(signal.SIGINT, signal.SIG_IGN if sys.argv[2] == 'deaf' else on_int)
note('ready')
while True:
    time.sleep(0.01)
"""


def start_child(path, kind='node'):
    proc = subprocess.Popen([sys.executable, '-c', CHILD, str(path), kind],
                            start_new_session=True)
    assert wait_for(lambda: path.exists() and 'ready' in path.read_text(), timeout=30)
    return proc


def events(path) -> dict:
    return {w: float(t) for w, t in (line.split() for line in path.read_text().splitlines())}


def test_up_stops_its_nodes_one_after_another(tmp_path):
    """Each node gets its SIGINT once the one before it has exited (Fast DDS can hang in the
    destroy of participants that leave together: docs/CHOICES.md, "a node's exit")."""
    from arm_selforg.commands.up import stop_in_order
    logs = [tmp_path / f'{i}.log' for i in range(3)]
    procs = [start_child(path) for path in logs]
    stop_in_order(procs)
    assert [p.returncode for p in procs] == [0, 0, 0]
    got = [events(path) for path in logs]
    for before, after in zip(got, got[1:]):
        assert after['int'] >= before['exit'], got


def test_up_escalates_to_sigterm_for_a_node_deaf_to_sigint(tmp_path, monkeypatch, capsys):
    from arm_selforg.commands import up
    monkeypatch.setattr(up, 'GRACE_S', 0.5)
    deaf = start_child(tmp_path / 'deaf.log', 'deaf')
    up.stop(deaf)
    assert deaf.returncode == -signal.SIGTERM
    assert 'did not stop in time: SIGTERM' in capsys.readouterr().err


def test_the_watchdog_calls_a_run_stuck_once_no_step_arrives_for_its_limit():
    from arm_selforg.commands.up import Watchdog
    dog = Watchdog(limit=5.0)
    assert dog.stuck(100.0) == ''              # nothing before the first step
    dog.update(10, 0.0)
    dog.update(20, 4.0)
    assert dog.stuck(8.9) == ''                # 4.9 s since the count last grew
    dog.update(20, 9.0)                        # the same count again is no progress
    assert 'no new step reached metrics for 5.0 s' in dog.stuck(9.0)
    assert 'last step count 20' in dog.stuck(9.0)
    done = Watchdog(limit=5.0, max_steps=20)   # stepping stopped on purpose at max_steps
    done.update(20, 0.0)
    assert done.finished() and done.stuck(60.0) == ''
    assert Watchdog(limit=0.0).stuck(1e9) == ''   # 0: off


@pytest.mark.ros
def test_up_exits_non_zero_naming_the_reason_when_a_node_makes_no_progress(ros_env):
    proc = start_up(ros_env, '--config', f'{CONFIG}/ed.yaml', '--duration', '120',
                    '--watchdog', '3')
    children, segments = watch(proc)
    controller = [c for c in children if 'arm_selforg.nodes.controller' in ' '.join(c.cmdline())]
    assert controller, children
    controller[0].suspend()                    # SIGSTOP: alive, but makes no progress
    out, _ = proc.communicate(timeout=90)
    err = err_text(proc)
    assert proc.returncode == 1, err[-3000:]
    assert re.search(r'no new step reached metrics for 3\.\d s \(--watchdog 3; last step count '
                     r'\d+\); controller stopped \(SIGSTOP\); stopping', err), err[-3000:]
    assert 'metrics (ED): steps' in out        # the summary of what ran is still printed
    assert_clean(children, segments)


@pytest.mark.ros
def test_ctrl_c_stops_every_node_without_a_traceback(ros_env, tmp_path):
    """Issue 11: a normal Ctrl-C gave intermittent 'publisher's context is invalid' tracebacks
    (a timer publishing as the context went down). Each node stopped mid-run three times:
    controller, targets, metrics (up, three times), mock_arm_driver and the external controller
    (up --mock-driver), the recorder (stopped by up at the end of --duration, the same
    SIGINT), and the player of that bag."""
    for i in range(3):
        extra = ['--mock-driver', '--config', f'{CONFIG}/external.yaml'] if i == 1 else []
        proc = start_up(ros_env, '--config', f'{CONFIG}/ed.yaml', *extra)
        watch(proc)
        proc.send_signal(signal.SIGINT)
        proc.communicate(timeout=60)
        err = err_text(proc)
        assert proc.returncode == 0 and not quiet_stop_violations(err), err[-3000:]
    # the player, stopped while it publishes
    rec = subprocess.run([sys.executable, '-m', 'arm_selforg', 'up', '--record',
                          str(tmp_path / 'played'), '--duration', '3'], env=ros_env,
                         capture_output=True, text=True, timeout=240)
    assert rec.returncode == 0 and not quiet_stop_violations(rec.stderr), rec.stderr[-3000:]
    from sensor_msgs.msg import JointState
    from arm_selforg.graph.topics import TOPIC_JOINT_STATES
    from nodes_helpers import Probe
    probe = Probe(ros_env)
    probe.subscribe(JointState, TOPIC_JOINT_STATES)
    try:
        play = subprocess.Popen([sys.executable, '-m', 'arm_selforg', 'play',
                                 str(tmp_path / 'played'), '--rate', '0.2'], env=ros_env,
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        # stopped once it publishes (the bag's 3 s take 15 s at --rate 0.2)
        assert wait_for(lambda: len(probe.messages(TOPIC_JOINT_STATES)) >= 5
                        or play.poll() is not None, timeout=60)
        assert play.poll() is None, play.communicate()[0][-3000:]
        play.send_signal(signal.SIGINT)
        out, _ = play.communicate(timeout=60)
    finally:
        probe.close()
    # 130: playback interrupted before the end (128 + SIGINT, as a shell reports it)
    assert play.returncode == 130 and not quiet_stop_violations(out), out[-3000:]


def test_up_at_max_steps_stops_once_the_recorder_has_every_row(ros_env, tmp_path):
    """Lockstep with max_steps: up stops when metrics saw the last step, but only after the
    recorder took in every row of each stream too (it lags metrics, and takes the streams at
    their own paces: without the wait a 20,000-step UR5 run lost its last 1,139 rows of each,
    and waiting for the internals rows alone a Panda run still lost 1,592 of /hand)."""
    from arm_selforg.bag.reader import BagReader
    steps = 12_000
    bag = str(tmp_path / 'bag')
    res = subprocess.run([sys.executable, '-m', 'arm_selforg', 'up', '--config',
                          f'{CONFIG}/ed.yaml', '--set', 'time_mode=lockstep', '--set',
                          f'max_steps={steps}', '--record', bag, '--duration', '300'],
                         env=ros_env, capture_output=True, text=True, timeout=400)
    assert res.returncode == 0, res.stderr[-3000:]
    assert f'max_steps {steps} reached metrics' in res.stderr
    counts = {name: info.message_count for name, info in BagReader(bag).topics().items()}
    for topic in ('/controller/internals', '/hand', '/joint_states'):
        assert counts[topic] == steps, (topic, counts)
