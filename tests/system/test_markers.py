"""Robot markers: pure geometry (markers.py) and the node against a replayed synthetic bag."""

from __future__ import annotations

import json
import math
import time

import numpy as np
import pytest

from biped_analysis.markers import (MarkerParams, StatePairer, foot_point_heights,
                                    robot_markers)
from biped_model.dynamics import BipedModel
from biped_model.kinematics import leg_inverse_kinematics
from biped_model.params import RobotParams

PRM = RobotParams()


def _q(base=(0.3, 0.58, 0.05), left=(0.25, 0.006, 0.0), right=(0.38, 0.04, 0.1)) -> np.ndarray:
    return np.array([*base, *leg_inverse_kinematics(PRM, base, left),
                     *leg_inverse_kinematics(PRM, base, right)])


def _by_ns(specs):
    return {(s.ns, s.id): s for s in specs}


def test_links_follow_the_kinematics_in_each_legs_plane():
    q = _q()
    pts = BipedModel().joint_positions(q)
    params = MarkerParams(leg_offset_y_m=0.07)
    m = _by_ns(robot_markers(pts, [80.0, 80.0, 0.0, 0.0], [0.004, 0.004, 0.0, 0.0], params))
    left = m[('left_leg', 0)]
    assert left.kind == 'line_strip' and len(left.points) == 6
    names = ('hip', 'l_knee', 'l_ankle', 'l_heel', 'l_toe', 'l_ankle')
    for p, name in zip(left.points, names):
        assert p[1] == 0.07
        assert (p[0], p[2]) == pytest.approx(tuple(pts[name]), abs=1e-12)
    right = m[('right_leg', 0)]
    assert {p[1] for p in right.points} == {-0.07}
    # link lengths survive the drawing (thigh, shank): the geometry is not distorted
    hip, knee, ankle = (np.array([p[0], p[2]]) for p in right.points[:3])
    assert np.linalg.norm(knee - hip) == pytest.approx(PRM.thigh_length)
    assert np.linalg.norm(ankle - knee) == pytest.approx(PRM.shank_length)
    torso = m[('torso', 0)]
    top = np.array([torso.points[1][0], torso.points[1][2]])
    assert np.linalg.norm(top - np.array([q[0], q[1]])) == pytest.approx(PRM.base_length)


def test_force_arrows_scale_with_the_pad_force_and_vanish_without_contact():
    pts = BipedModel().joint_positions(_q())
    scale = 0.001
    forces = [120.0, 40.0, 0.0, 0.0]
    m = _by_ns(robot_markers(pts, forces, [0.006, 0.002, 0.0, 0.0],
                             MarkerParams(force_scale_m_per_n=scale)))
    for i, (name, f) in enumerate(zip(('l_heel', 'l_toe', 'r_heel', 'r_toe'), forces)):
        arrow = m[('forces', i)]
        start, end = arrow.points
        assert (start[0], start[2]) == pytest.approx(tuple(pts[name]))
        assert end[0] == start[0] and end[1] == start[1]  # vertical: f_v only
        assert end[2] - start[2] == pytest.approx(f * scale)
        assert arrow.delete == (f == 0.0)
    feet = m[('feet', 0)]
    assert feet.kind == 'sphere_list' and len(feet.points) == 4
    assert feet.colors[0] == feet.colors[1] != feet.colors[2] == feet.colors[3]


def test_ground_strip_has_the_steps_of_the_profile():
    params = MarkerParams(ground_step_x=(0.2, 0.4), ground_step_height=(-0.01, 0.01),
                          ground_x_min_m=0.0, ground_x_max_m=1.0)
    pts = BipedModel().joint_positions(_q())
    ground = _by_ns(robot_markers(pts, [0.0] * 4, [0.0] * 4, params))[('ground', 0)]
    xz = [(p[0], p[2]) for p in ground.points]
    assert xz == [(0.0, 0.0), (0.2, 0.0), (0.2, -0.01), (0.4, -0.01), (0.4, 0.01), (1.0, 0.01)]
    assert not any(s.ns == 'ground' for s in robot_markers(pts, [0.0] * 4, [0.0] * 4, params,
                                                           with_ground=False))


def test_foot_heights_above_stepped_ground():
    pts = BipedModel().joint_positions(_q(left=(0.3, 0.006, 0.0)))
    h = foot_point_heights(pts, ((0.2, -0.01),))
    assert h[0] == pytest.approx(0.016) and h[1] == pytest.approx(0.016)


@pytest.mark.parametrize('kwargs, word', [
    (dict(publish_every=0), 'publish_every'),
    (dict(force_scale_m_per_n=-1.0), 'force_scale_m_per_n'),
    (dict(ground_step_x=(0.1,), ground_step_height=()), 'ground_step_height'),
    (dict(ground_step_x=(0.3, 0.1), ground_step_height=(0.0, 0.0)), 'ground_step_x'),
    (dict(ground_x_min_m=1.0, ground_x_max_m=0.0), 'ground_x_max_m'),
])
def test_params_reject_bad_values_naming_them(kwargs, word):
    with pytest.raises(ValueError, match=word):
        MarkerParams(**kwargs)


def test_pairer_pairs_by_stamp_counts_each_state_once_and_decimates():
    pairer = StatePairer(('a', 'b', 'c'), publish_every=3)
    out = []
    for k in [0, 0, 1, 2, 3, 4, 5, 6]:  # stamp 0 twice: the start-up re-publication
        order = ('c', 'a', 'b') if k % 2 else ('a', 'b', 'c')
        for topic in order:
            got = pairer.offer(topic, k, (topic, k))
            if got is not None:
                out.append(k)
                assert got == {t: (t, k) for t in 'abc'}
    assert out == [0, 3, 6]
    assert pairer.paired == 7
    assert pairer.offer('a', 2, None) is None  # older than the last state: dropped


def test_foxglove_layout_is_valid_and_uses_real_topics(repo_root):
    from biped_common import topics
    layout = json.loads((repo_root / 'config' / 'foxglove_layout.json').read_text())
    assert set(layout) >= {'configById', 'layout'}
    panels = layout['configById']
    kinds = {key.split('!')[0] for key in panels}
    assert {'3D', 'Plot', 'StateTransitions'} <= kinds
    known = {topics.FOOT_CONTACTS, topics.GAIT_PHASE, topics.JOINT_STATES,
             topics.GROUND_TRUTH_ODOM, '/robot_markers', '/foot_heights', topics.HEEL_STRIKE}
    text = json.dumps(panels)
    used = {p['value'].split('.')[0] for cfg in panels.values() for p in cfg.get('paths', [])}
    assert used and used <= known, used
    assert '/robot_markers' in text

    def leaves(node):
        if isinstance(node, str):
            yield node
        else:
            yield from leaves(node['first'])
            yield from leaves(node['second'])
    assert set(leaves(layout['layout'])) == set(panels)


# ----------------------------------------------------------------------------- the node

def test_spec_to_marker_fills_the_message():
    from std_msgs.msg import Header
    from visualization_msgs.msg import Marker

    from biped_analysis.markers_node import spec_to_marker
    pts = BipedModel().joint_positions(_q())
    specs = robot_markers(pts, [50.0, 0.0, 0.0, 0.0], [0.003, 0.0, 0.0, 0.0])
    header = Header(frame_id='odom')
    msgs = [spec_to_marker(s, header) for s in specs]
    kinds = {(m.ns, m.id): (m.type, m.action) for m in msgs}
    assert kinds[('left_leg', 0)] == (Marker.LINE_STRIP, Marker.ADD)
    assert kinds[('feet', 0)] == (Marker.SPHERE_LIST, Marker.ADD)
    assert kinds[('forces', 0)] == (Marker.ARROW, Marker.ADD)
    assert kinds[('forces', 1)] == (Marker.ARROW, Marker.DELETE)
    assert all(m.header.frame_id == 'odom' and m.pose.orientation.w == 1.0 for m in msgs)


def test_node_publishes_markers_from_a_replayed_bag(tmp_path, ros_env):
    from ros_helpers import NodeProcess, RosProbe, reliable, ros_args, stamp_ns
    from sensor_msgs.msg import JointState
    from test_plot import DT, DURATION, write_synthetic_walk
    from visualization_msgs.msg import MarkerArray

    bag = write_synthetic_walk(tmp_path / 'walk')
    every = 10
    n_states = int(round(DURATION / DT)) + 1
    node = NodeProcess('biped_markers_node', ros_args({'publish_every': every}), ros_env,
                       tmp_path / 'logs')
    player = None
    try:
        with RosProbe(ros_env) as probe:
            markers = probe.collect('/robot_markers', MarkerArray, reliable())
            heights = probe.collect('/foot_heights', JointState, reliable())
            inputs = ('/joint_states', '/ground_truth/odom', '/foot_contacts')

            def node_subscribed() -> bool:
                return all(any(i.node_name == 'biped_markers'
                               for i in probe.node.get_subscriptions_info_by_topic(t))
                           for t in inputs)
            probe.spin_until(node_subscribed, 20.0, 'the node to subscribe', [node])
            player = NodeProcess('biped-play', [str(bag), '--wait-subscribers', '10'],
                                 ros_env, tmp_path / 'logs')
            probe.spin_until(lambda: player.poll() is not None, 40.0, 'the replay to end',
                             [node])
            # what the node sent is through: both outputs, and 0.5 s without a new one
            end = time.monotonic() + 10.0
            while time.monotonic() < end:
                seen = (len(markers), len(heights))
                probe.spin_for(0.5)
                if (len(markers), len(heights)) == seen and seen[0] == seen[1]:
                    break
            assert player.poll() == 0, player.stderr()
            # Best-effort input may drop a sample on a loaded machine (by design: a viewer
            # never holds back the loop); the decimation then keeps about 1 in `every`.
            expected = math.ceil(n_states / every)
            assert 0.8 * expected <= len(markers) <= expected, len(markers)
            stamps = []
            for arr in markers:
                ns_map = {(m.ns, m.id): m for m in arr.markers}
                leg = ns_map[('left_leg', 0)]
                assert leg.header.frame_id == 'odom'
                stamp = stamp_ns(leg)
                stamps.append(stamp)
                # the synthetic base moves at 0.1 m/s at 0.58 m: the hip is drawn there
                hip = leg.points[0]
                assert (hip.x, hip.z) == pytest.approx((0.1 * stamp * 1e-9, 0.58), abs=1e-9)
                assert ('ground', 0) in ns_map
            gaps = np.diff(stamps) / (DT * 1e9)
            assert np.all(gaps >= every - 1e-6), 'published more often than every state'
            assert np.median(gaps) == pytest.approx(every)
            assert len(heights) == len(markers)
            assert min(min(h.position[:4]) for h in heights) == pytest.approx(0.006, abs=1e-6)
    finally:
        if player is not None:
            player.stop()
        node.stop()


def test_node_rejects_a_bad_parameter_with_one_line(ros_env):
    from ros_helpers import ros_args, run_to_exit
    res = run_to_exit('biped_markers_node', ros_args({'publish_every': 0}), ros_env)
    assert res.returncode == 2, res.stderr
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert lines[-1].startswith("error: parameter 'publish_every' = 0"), res.stderr
    assert 'Traceback' not in res.stderr


def test_node_skips_absurd_states_and_stays_up(ros_env, tmp_path):
    """1e308 joint angles took the node down (math domain error in the kinematics) and NaN
    ones were drawn as NaN points: both are skipped with a warning."""
    from nav_msgs.msg import Odometry
    from ros_helpers import NodeProcess, RosProbe, reliable, ros_args, stamp_ns
    from sensor_msgs.msg import JointState
    from visualization_msgs.msg import MarkerArray

    from biped_common import topics
    from biped_common.conversions import fill_joint_state, fill_odom
    from biped_model.params import JOINT_NAMES

    def send(pubs, ns: int, angle: float) -> None:
        pubs[0].publish(fill_joint_state(JointState(), ns, JOINT_NAMES, position=[angle] * 6,
                                         velocity=[0.0] * 6, effort=[0.0] * 6))
        pubs[1].publish(fill_odom(Odometry(), ns, 'odom', 'base_link', (0.0, 0.58, 0.0),
                                  (0.0, 0.0, 0.0)))
        pubs[2].publish(fill_joint_state(JointState(), ns, topics.CONTACT_POINT_NAMES,
                                         position=[0.0] * 4, velocity=[0.0] * 4,
                                         effort=[0.0] * 4))

    with NodeProcess('biped_markers_node', ros_args({'publish_every': 1}), ros_env,
                     tmp_path) as node, RosProbe(ros_env) as p:
        markers = p.collect('/robot_markers', MarkerArray, reliable())
        pubs = [p.node.create_publisher(t, topic, reliable()) for topic, t in (
            (topics.JOINT_STATES, JointState), (topics.GROUND_TRUTH_ODOM, Odometry),
            (topics.FOOT_CONTACTS, JointState))]
        p.spin_until(lambda: all(pub.get_subscription_count() for pub in pubs), 20.0,
                     'the node to subscribe', [node])
        p.spin_for(0.5)   # matched here; the (best-effort) reader's side of discovery too
        # (best-effort input: a sample may be lost, so each kind is sent until it showed)
        good: set[int] = set()
        k = 0
        deadline = time.monotonic() + 20.0
        while not ('is not finite or beyond' in node.stderr() and markers):
            assert time.monotonic() < deadline and node.poll() is None, node.stderr()
            k += 3
            send(pubs, k * 1_000_000, 1.0e308)
            send(pubs, (k + 1) * 1_000_000, math.nan)
            send(pubs, (k + 2) * 1_000_000, 0.1)
            good.add((k + 2) * 1_000_000)
            p.spin_for(0.05)
        assert node.poll() is None, node.stderr()
        log = node.stderr()
    assert {stamp_ns(m.markers[0]) for m in markers} <= good   # only the sane states drawn
    assert 'Traceback' not in log
