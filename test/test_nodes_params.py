"""The suite's JointState (names, units, the alpha/beta mapping), YAML loading, parameter
descriptors, what each node declares, ``ros2 param dump`` round trips, rejected and accepted
runtime changes, and start-up errors naming the parameter."""
import math

import pytest
import yaml

from arm_selforg.graph import internals
from arm_selforg.graph.topics import JOINT_NAMES, TOPIC_HAND, TOPIC_INTERNALS, TOPIC_JOINT_STATES

from common import wait_for
from conftest import free_domain
from nodes_helpers import Probe, log_text, start_node, stop

pytestmark = pytest.mark.ros


@pytest.fixture
def suite(ros_env, tmp_path):
    """targets + controller (real time) with the TP preset, and a probe."""
    from geometry_msgs.msg import PointStamped
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray
    probe = Probe(ros_env)
    probe.subscribe(JointState, TOPIC_JOINT_STATES)
    probe.subscribe(PointStamped, TOPIC_HAND)
    probe.subscribe(Float64MultiArray, TOPIC_INTERNALS)
    procs = [start_node('targets', ros_env, tmp_path, config='tp.yaml',
                        params={'use_sim_time': 'true'}),
             start_node('controller', ros_env, tmp_path, config='tp.yaml')]
    yield probe, procs
    codes = stop(*procs)
    probe.close()
    assert codes == [0, 0], [log_text(p)[-2000:] for p in procs]


def test_joint_states_names_units_and_yaml(suite):
    probe, (targets, controller) = suite
    assert wait_for(lambda: len(probe.messages(TOPIC_JOINT_STATES)) >= 150 and
                    len(probe.messages(TOPIC_HAND)) >= 150, timeout=60), \
        log_text(controller)[-2000:]
    js = probe.messages(TOPIC_JOINT_STATES)
    hands = {(h.header.stamp.sec, h.header.stamp.nanosec): h.point
             for h in probe.messages(TOPIC_HAND)}
    # the YAML is the TP preset: its Table 1 row reached the node
    variant, kappa_v, tau_t, s_r = probe.get_parameters('controller', 'variant', 'kappa_v',
                                                        'tau_T', 's_R')
    assert (variant, kappa_v, tau_t) == ('TP', 4.3, 4.0)
    assert s_r == 1.0     # derived (sqrt(3/n) L/2) and declared with its value
    matched = 0
    for msg in js:
        assert list(msg.name) == list(JOINT_NAMES)
        assert len(msg.position) == 2 and len(msg.velocity) == 2
        # velocity in rad/s: d alpha/dt = T(v_alpha), bounded by kappa_v
        assert all(abs(v) <= kappa_v + 1e-12 for v in msg.velocity)
        # positions in rad with shoulder = alpha, elbow = pi - beta: the hand of Eqs. (1)-(2)
        # is l1 e(q1) + l2 e(q1 + q2)
        q1, q2 = msg.position
        hand = hands.get((msg.header.stamp.sec, msg.header.stamp.nanosec))
        if hand is not None:
            matched += 1
            assert hand.x == pytest.approx(math.cos(q1) + math.cos(q1 + q2), abs=1e-9)
            assert hand.y == pytest.approx(math.sin(q1) + math.sin(q1 + q2), abs=1e-9)
    assert matched >= 100
    stamps = [m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in js]
    assert all(b > a for a, b in zip(stamps, stamps[1:]))          # stamped, increasing
    assert stamps[1] - stamps[0] == pytest.approx(0.01, abs=1e-6)  # sim time step = dt
    arm_moved = max(abs(m.position[0] - js[0].position[0]) for m in js)
    assert arm_moved > 1e-3
    row = probe.messages(TOPIC_INTERNALS)[-1]
    assert row.layout.dim[0].label.split(',') == internals.labels(('f_TP', 'U_T'), 3)
    assert internals.Decoder().decode(row.data, row.layout.dim[0].label).E_t == 0.05 * 17.0
    # descriptors carry unit, source and range; an exclusive bound is the next double
    d_kappa, d_variant = probe.describe('controller', 'kappa_v', 'variant')
    assert '[rad/s]' in d_kappa.description and 'Table 1' in d_kappa.description
    assert d_kappa.floating_point_range[0].from_value == 1e-3    # it stalls below
    assert '[0.001, 1000.0] rad/s' == d_kappa.additional_constraints
    assert 'range: the largest joint speed' in d_kappa.description
    assert d_variant.read_only and 'ED, TP, AT' in d_variant.description


def test_parameter_changes_rejected_with_reason_or_applied_next_step(suite):
    probe, (targets, controller) = suite
    assert wait_for(lambda: len(probe.messages(TOPIC_JOINT_STATES)) >= 50, timeout=60)
    bad = probe.set_parameters('controller', kappa_v=-1.0)[0]
    assert not bad.successful and 'kappa_v' in bad.reason
    bad = probe.set_parameters('controller', tau_f=0.0)[0]   # (0, 1e6]: 0 is excluded
    assert not bad.successful and 'tau_f' in bad.reason and 'out of range' in bad.reason
    bad = probe.set_parameters('controller', variant='XX')[0]
    assert not bad.successful and 'read-only' in bad.reason.lower()
    bad = probe.set_parameters('controller', integrator='leapfrog')[0]
    assert not bad.successful and 'euler' in bad.reason
    bad = probe.set_parameters('controller', sigma_v=-0.1)[0]   # noise amplitudes are >= 0
    assert not bad.successful and 'sigma_v' in bad.reason and 'out of range' in bad.reason
    assert probe.get_parameters('controller', 'kappa_v') == [4.3]
    # a valid change of a dynamics parameter takes effect on the next step
    ok = probe.set_parameters('controller', kappa_v=0.5)[0]
    assert ok.successful, ok.reason
    n = len(probe.messages(TOPIC_JOINT_STATES))
    assert wait_for(lambda: len(probe.messages(TOPIC_JOINT_STATES)) >= n + 100, timeout=30)
    after = probe.messages(TOPIC_JOINT_STATES)[n + 2:]
    assert all(abs(v) <= 0.5 + 1e-12 for m in after for v in m.velocity)
    assert controller.poll() is None and targets.poll() is None


def test_each_node_declares_only_what_it_uses_and_its_dump_restarts_it(
        ros_env, tmp_path, suite):
    """targets has the objects' parameters (no kappa_v), the controller the arm's and TP's
    (no v_max, no ED's mu_U_m), metrics none of the model; a node's dump, fed back as its
    only --params-file, starts it with the same parameters."""
    probe, (targets, controller) = suite
    assert wait_for(lambda: len(probe.messages(TOPIC_JOINT_STATES)) >= 10, timeout=60)
    t_dump, c_dump = probe.dump('targets'), probe.dump('controller')
    assert {'n_targets', 'v_max', 'seed', 'r_area'} <= set(t_dump)
    assert not {'kappa_v', 'U_m', 'tau_f'} & set(t_dump)
    assert {'kappa_v', 'tau_f', 'tau_T', 'v_tar_max', 's_R', 'time_mode', 'seed', 'sigma_v',
            'noise_seed'} <= set(c_dump)
    assert not {'v_max', 'mu_U_m', 'lockstep_window'} & set(c_dump)
    for name, dump in (('controller', c_dump), ('targets', t_dump)):
        folder = tmp_path / f'dump_{name}'
        folder.mkdir()
        f = folder / 'dump.yaml'
        f.write_text(yaml.safe_dump({f'/{name}': {'ros__parameters': dump}}))
        other = dict(ros_env, ROS_DOMAIN_ID=str(free_domain()))   # no cross-talk
        again = Probe(other, f'probe_dump_{name}')
        proc = start_node(name, other, folder, config=str(f))
        try:
            assert wait_for(lambda: _dump_or_none(again, name), timeout=60), \
                log_text(proc)[-2000:]
            assert again.dump(name) == dump
        finally:
            codes = stop(proc)
            again.close()
        assert codes == [0], log_text(proc)[-2000:]


def _dump_or_none(probe, name):
    try:
        return probe.dump(name)
    except TimeoutError:
        return None


def test_a_variant_switch_by_p_says_which_values_it_kept(ros_env, tmp_path):
    """-p variant:=TP over ed.yaml: the node runs TP and logs the values it kept from the
    file that differ from TP's preset, and the ED parameters it ignored."""
    proc = start_node('controller', ros_env, tmp_path, params={'variant': 'TP'})
    try:
        assert wait_for(lambda: 'differs from the TP preset' in log_text(proc), timeout=60), \
            log_text(proc)[-2000:]
    finally:
        stop(proc)
    text = log_text(proc)
    assert 'tau_f = 1.2 (TP preset 6.0)' in text and 'kappa_v = 2.8 (TP preset 4.3)' in text
    assert 'variant TP has no mu_U_m: ignored' in text
    assert 'variant TP' in text


@pytest.mark.parametrize('override, name', [
    ({'variant': 'XX'}, 'variant'),
    ({'kappa_v': '-3.0'}, 'kappa_v'),
    ({'U_m': '17'}, 'U_m'),                     # an integer for a double
    ({'target_positions': '[0.1, 0.2]'}, 'target_positions'),   # 2 numbers for 3 objects
    ({'U_mm': '17.0'}, 'U_mm'),                 # a typo: unknown, with the closest name
])
def test_bad_yaml_value_is_a_clear_error_at_start(ros_env, tmp_path, override, name):
    proc = start_node('controller', ros_env, tmp_path, params=override)
    try:
        proc.wait(60)
    finally:
        stop(proc)
    text = log_text(proc)
    assert proc.returncode == 2, text[-2000:]
    assert f"'{name}'" in text and 'Traceback' not in text
    if name == 'U_mm':
        assert "did you mean 'U_m'" in text


def test_a_live_change_on_the_controller_reaches_metrics(ros_env, tmp_path):
    """U_m set on the running controller: metrics evaluates Eq. (9) with the new
    E_t = 0.05 U_m from the next row on (the rows carry it); v_max, which v_tar_max follows,
    is read-only on targets."""
    import json
    summary = tmp_path / 'metrics.json'
    procs = [start_node('targets', ros_env, tmp_path, params={'use_sim_time': 'true'}),
             start_node('metrics', ros_env, tmp_path,
                        params={'use_sim_time': 'true', 'summary_file': str(summary)}),
             start_node('controller', ros_env, tmp_path)]
    probe = Probe(ros_env)

    def e_t():
        try:
            return json.loads(summary.read_text())['E_t']
        except (OSError, ValueError, KeyError):
            return None
    try:
        assert wait_for(lambda: e_t() == 0.05 * 17.0, timeout=60), log_text(procs[1])[-2000:]
        ok = probe.set_parameters('controller', U_m=20.0)[0]
        assert ok.successful, ok.reason
        assert wait_for(lambda: e_t() == 0.05 * 20.0, timeout=30)
        bad = probe.set_parameters('targets', v_max=0.5)[0]
        assert not bad.successful and 'read-only' in bad.reason.lower()
    finally:
        codes = stop(*procs)
        probe.close()
    assert codes == [0, 0, 0], [log_text(p)[-2000:] for p in procs]


def test_optional_parameters_can_be_unset_and_set_again(ros_env, tmp_path):
    """Issue 11: unsetting an optional parameter removed it for good. A derived one
    (v_tar_max, derived from v_max) unset with NOT_SET (ros2 param delete) is derived again and
    stays declared; a list (DT's b_weights, unset in dt.yaml) is declared, set, unset with [],
    set again; a required one cannot be unset. metrics sees v_tar_max follow (it rides on every
    internals row)."""
    import json
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter
    summary = tmp_path / 'metrics.json'
    procs = [start_node('targets', ros_env, tmp_path, config='dt.yaml',
                        params={'use_sim_time': 'true'}),
             start_node('metrics', ros_env, tmp_path, config='dt.yaml',
                        params={'use_sim_time': 'true', 'summary_file': str(summary)}),
             start_node('controller', ros_env, tmp_path, config='dt.yaml')]
    probe = Probe(ros_env)

    def v_tar_max():
        try:
            return json.loads(summary.read_text())['v_tar_max']
        except (OSError, ValueError, KeyError):
            return None

    def unset(name):
        req = SetParameters.Request(parameters=[Parameter(name).to_parameter_msg()])
        return probe.call(SetParameters, '/controller/set_parameters', req).results[0]
    try:
        assert wait_for(lambda: v_tar_max() == 0.1, timeout=60), log_text(procs[1])[-2000:]
        assert probe.get_parameters('controller', 'b_weights') == [[]]   # declared, unset
        for value in ([1.0, 0.5, 0.25], [], [0.5, 0.5, 1.0]):
            res = probe.set_parameters('controller', b_weights=value)[0]
            assert res.successful, res.reason
            assert list(probe.get_parameters('controller', 'b_weights')[0]) == value
        assert probe.set_parameters('controller', v_tar_max=0.3)[0].successful
        assert wait_for(lambda: v_tar_max() == 0.3, timeout=30)
        res = unset('v_tar_max')
        assert res.successful, res.reason
        assert probe.get_parameters('controller', 'v_tar_max') == [0.1]   # derived again
        assert wait_for(lambda: v_tar_max() == 0.1, timeout=30)
        assert probe.set_parameters('controller', v_tar_max=0.2)[0].successful   # and again
        assert wait_for(lambda: v_tar_max() == 0.2, timeout=30)
        bad = probe.set_parameters('controller', b_weights=['a'])[0]
        assert not bad.successful and 'b_weights' in bad.reason
        required = unset('U_m')
        assert not required.successful
        assert probe.get_parameters('controller', 'U_m') == [17.0]
        assert 'b_weights' in log_text(procs[2]) and 'v_tar_max unset: 0.1' in log_text(procs[2])
    finally:
        codes = stop(*procs)
        probe.close()
    assert codes == [0, 0, 0], [log_text(p)[-2000:] for p in procs]
