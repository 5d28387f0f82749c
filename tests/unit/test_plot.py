"""biped-plot: figures from a synthetic bag written here (kinematics, forces, phases known).

The synthetic walk places the feet with the leg inverse kinematics on prescribed sole paths, so
the foot heights the plotter recovers from /joint_states + /ground_truth/odom can be checked
against the prescription; pad forces, phases and strikes are written as the real nodes would.
"""

from __future__ import annotations

import math
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
import yaml
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from nav_msgs.msg import Odometry
from PIL import Image
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState

from biped_bag import bagio
from biped_analysis import figures as F
from biped_analysis import plot
from biped_common import topics
from biped_common.conversions import fill_joint_state, fill_odom, set_stamp
from biped_model.kinematics import leg_inverse_kinematics
from biped_model.params import JOINT_NAMES, RobotParams

DT = 0.002                  # state period of the synthetic walk [s] (coarser than 1 kHz: fast)
DURATION = 1.6              # [s]
SWING = {'left': (0.2, 0.6), 'right': (0.8, 1.2)}
STEP_HEIGHT = 0.03          # swing apex above the resting sole [m]
REST_Z = 0.006              # resting sole height: 10 mm pad compressed by 4 mm [m]
PEAK = {'left': 250.0, 'right': 300.0}   # impact force spike of each strike [N]
RELIABLE = bagio.make_qos(reliability=1, durability=2, history=1, depth=100)


def sole_height(leg: str, t: float) -> float:
    """The prescribed sole-centre height [m] of ``leg`` at ``t``."""
    a, b = SWING[leg]
    if a <= t < b:
        return REST_Z + STEP_HEIGHT * math.sin(math.pi * (t - a) / (b - a))
    return REST_Z


def _phase(leg: str, t: float) -> str:
    a, b = SWING[leg]
    if a <= t < b:
        return 'swing'
    if b <= t < b + 0.1:
        return 'weight_acceptance'
    return 'single_support'


def _forces(leg: str, t: float, bounce: bool) -> tuple[float, float, float]:
    """(heel force, toe force, compression) of one foot."""
    a, b = SWING[leg]
    if a <= t < b:
        return 0.0, 0.0, 0.0
    if bounce and leg == 'right' and b + 0.01 <= t < b + 0.02:
        return 0.0, 0.0, 0.0  # the foot leaves the ground for 10 ms: one liftoff
    if b <= t < b + DT * 1.5:
        return PEAK[leg], 0.0, 0.004
    return 78.0, 78.0, 0.004


def write_synthetic_walk(path: Path, *, controller: str = 'impedance', scenario: str = 'flat',
                         ground: tuple[tuple[float, float], ...] = (), bounce: bool = False,
                         skip_topics: tuple[str, ...] = (), strikes: bool = True) -> Path:
    """A bag + run.yaml like biped-walk's, with the synthetic walk; returns ``path``."""
    prm = RobotParams()
    writer = bagio.BagWriter(path)
    types = {topics.JOINT_STATES: 'sensor_msgs/msg/JointState',
             topics.GROUND_TRUTH_ODOM: 'nav_msgs/msg/Odometry',
             topics.FOOT_CONTACTS: 'sensor_msgs/msg/JointState',
             topics.GAIT_PHASE: 'diagnostic_msgs/msg/DiagnosticArray',
             topics.HEEL_STRIKE: 'diagnostic_msgs/msg/DiagnosticArray'}
    for topic, mtype in types.items():
        if topic not in skip_topics:
            writer.add_topic(topic, mtype, [RELIABLE])

    def put(topic: str, ns: int, msg) -> None:
        if topic not in skip_topics:
            writer.write(topic, ns, serialize_message(msg))

    n = int(round(DURATION / DT))
    for k in range(-1, n + 1):  # k = -1: state 0 published twice, as at start-up
        t = max(k, 0) * DT
        ns = int(round(t * 1e9))
        xb = 0.1 * t
        base = (xb, 0.58, 0.0)
        q = []
        for leg, x0 in (('left', -0.02), ('right', 0.02)):
            a, b = SWING[leg]
            x = x0 + 0.1 * min(max((t - a) / (b - a), 0.0), 1.0)
            q += leg_inverse_kinematics(prm, base, (x, sole_height(leg, t), 0.0))
        put(topics.JOINT_STATES, ns, fill_joint_state(JointState(), ns, JOINT_NAMES, q,
                                                      [0.0] * 6, [0.0] * 6))
        put(topics.GROUND_TRUTH_ODOM, ns, fill_odom(Odometry(), ns, 'odom', 'base_link',
                                                    base, (0.1, 0.0, 0.0)))
        fl, fr = _forces('left', t, bounce), _forces('right', t, bounce)
        contacts = fill_joint_state(JointState(), ns, topics.CONTACT_POINT_NAMES,
                                    [fl[2], fl[2], fr[2], fr[2]], [0.0] * 4,
                                    [fl[0], fl[1], fr[0], fr[1]])
        put(topics.FOOT_CONTACTS, ns, contacts)
        arr = DiagnosticArray()
        set_stamp(arr.header.stamp, ns)
        arr.status = [DiagnosticStatus(name=topics.LEG_STATUS_NAME[leg], message=_phase(leg, t),
                                       values=[KeyValue(key='contact', value='true')])
                      for leg in ('left', 'right')]
        put(topics.GAIT_PHASE, ns, arr)
        for leg in ('left', 'right'):
            if strikes and k >= 0 and abs(t - SWING[leg][1] - 0.01) < DT / 2:
                ev = DiagnosticArray()
                set_stamp(ev.header.stamp, ns)
                ev.status = [DiagnosticStatus(
                    name=topics.LEG_STATUS_NAME[leg], message='heel_strike',
                    values=[KeyValue(key='t_strike_s', value=repr(SWING[leg][1])),
                            KeyValue(key='load_n', value='40.0')])]
                put(topics.HEEL_STRIKE, ns, ev)
    writer.close()
    run_yaml = {'scenario': scenario, 'controller': controller, 'duration_s': DURATION,
                'parameters': {'biped_sim': {'ros__parameters': {
                    'ground_step_x': [g[0] for g in ground],
                    'ground_step_height': [g[1] for g in ground]}}}}
    (path / 'run.yaml').write_text(yaml.safe_dump(run_yaml))
    return path


@pytest.fixture(scope='module')
def flat_bag(tmp_path_factory) -> Path:
    return write_synthetic_walk(tmp_path_factory.mktemp('bags') / 'flat_imp', bounce=True)


@pytest.fixture(scope='module')
def ct_bag(tmp_path_factory) -> Path:
    return write_synthetic_walk(tmp_path_factory.mktemp('bags') / 'ct',
                                controller='computed_torque')


@pytest.fixture(scope='module')
def flat_run(flat_bag):
    return plot.load_run(flat_bag)


@pytest.fixture(scope='module')
def ct_run(ct_bag):
    return plot.load_run(ct_bag)


def _labels(fig) -> set[str]:
    out = set()
    for ax in fig.axes:
        out |= {ax.get_xlabel(), ax.get_ylabel()}
    return out - {''}


# ----------------------------------------------------------------------------- loading


def test_load_recovers_prescribed_foot_heights(flat_run):
    run = flat_run
    n = int(round(DURATION / DT)) + 1
    assert len(run.t) == n, 're-published state 0 must count once'
    assert run.t[0] == 0.0 and run.t[-1] == pytest.approx(DURATION)
    assert run.complete and run.gaps == ()
    for prefix, leg in (('l', 'left'), ('r', 'right')):
        want = np.array([sole_height(leg, t) for t in run.t])
        np.testing.assert_allclose(run.points[f'{prefix}_sole'][:, 1], want, atol=1e-9)
    apex = int(np.argmax(run.points['l_sole'][:, 1]))
    assert run.t[apex] == pytest.approx(0.4, abs=DT)
    assert [(s.leg, s.t) for s in run.strikes] == [('left', 0.6), ('right', 1.2)]
    assert run.fall_time_s is None
    assert run.controller == 'impedance' and run.scenario == 'flat'


def test_peak_forces_and_liftoffs_of_the_strikes(flat_run):
    assert F.strike_peak_forces(flat_run) == pytest.approx([PEAK['left'], PEAK['right']])
    left, right = flat_run.strikes
    assert F.count_liftoffs(flat_run, left) == 0
    assert F.count_liftoffs(flat_run, right) == 1
    assert F.weight_acceptance_end(flat_run, left) == pytest.approx(0.7, abs=DT)


def test_ground_helpers_match_the_simulator_profile():
    from biped_sim.ground import GroundProfile
    steps = ((0.15, -0.01), (0.35, 0.01))
    profile = GroundProfile(steps)
    xs = np.linspace(-0.5, 1.0, 301)
    np.testing.assert_array_equal(F.ground_height(steps, xs), [profile.height(x) for x in xs])
    gx, gz = F.ground_polyline(steps, 0.0, 0.5)
    assert gx.tolist() == [0.0, 0.15, 0.15, 0.35, 0.35, 0.5]
    assert gz.tolist() == [0.0, 0.0, -0.01, -0.01, 0.01, 0.01]


def test_phase_intervals_tile_the_time_axis():
    t = np.arange(6) * 0.1
    codes = np.array([0, 0, 1, 1, 1, 2])
    iv = F.phase_intervals(t, codes)
    assert [c for _, _, c in iv] == [0, 1, 2]
    assert iv[0][0] == 0.0 and iv[-1][1] == pytest.approx(0.5)
    assert all(a[1] == b[0] for a, b in zip(iv, iv[1:]))


# ----------------------------------------------------------------------------- figures


def test_figures_have_labelled_axes_with_units(flat_run):
    fig3 = F.figure_foot_heights(flat_run)
    assert {'foot height z [mm]', 'time t [s]', 'phase'} <= _labels(fig3)
    fig4 = F.figure_impact(flat_run, 2)
    labels = _labels(fig4)
    assert {'time t [s]', 'height above\nground [mm]', 'vertical pad\nforce [N]'} <= labels
    assert 'Strike 2 (right foot' in fig4.axes[0].get_title()
    forces = F.figure_strike_forces(flat_run)
    assert {'time after strike [ms]', 'vertical pad force [N]'} <= _labels(forces)


def test_phases_are_shaded_in_the_phase_strip(flat_run):
    fig = F.figure_foot_heights(flat_run)
    strip = fig.axes[1]
    colors = {tuple(np.round(c.get_facecolor()[0], 3)) for c in strip.collections}
    from matplotlib.colors import to_rgba
    for phase in F.PHASES:
        assert tuple(np.round(to_rgba(F.PHASE_COLORS[phase]), 3)) in colors, phase


def test_close_view_defaults_to_strike_2_and_clamps(flat_run):
    assert F.select_strike(flat_run, 2)[1].leg == 'right'
    assert F.select_strike(flat_run, 9)[0] == 2
    with pytest.raises(ValueError):
        F.select_strike(flat_run, 0)


def _assert_png(path: Path) -> None:
    with Image.open(path) as im:
        assert im.format == 'PNG' and im.size[0] > 500 and im.size[1] > 250


def test_cli_writes_the_pngs(flat_bag, tmp_path):
    out = tmp_path / 'figs'
    assert plot.main([str(flat_bag), '--out', str(out)]) == 0
    names = sorted(p.name for p in out.iterdir())
    assert names == ['fig3_foot_heights.png', 'fig4_impact.png', 'pad_forces_strikes.png']
    for name in names:
        _assert_png(out / name)


def test_ct_run_is_fig5_and_uneven_run_gets_fig6(ct_run, tmp_path):
    """Which figures a run gets (the CLI writes what figure_plan lists, test_cli_writes_the_pngs
    shows); the two that no other test renders are rendered here."""
    ct_plan = dict(plot.figure_plan(ct_run))
    assert list(ct_plan) == ['fig3_foot_heights.png', 'fig5_impact_computed_torque.png',
                             'pad_forces_strikes.png']
    uneven = write_synthetic_walk(tmp_path / 'uneven', scenario='uneven',
                                  ground=((0.05, -0.01), (0.12, 0.01)))
    run = plot.load_run(uneven)
    assert run.ground_steps == ((0.05, -0.01), (0.12, 0.01))
    plan = dict(plot.figure_plan(run))
    assert list(plan) == ['fig3_foot_heights.png', 'fig4_impact.png', 'fig6_uneven_walk.png',
                          'pad_forces_strikes.png']
    fig6 = plan['fig6_uneven_walk.png']()
    assert {'horizontal position x [m]', 'height z [mm]', 'foot height z [mm]'} <= _labels(fig6)
    for name, fig in (('fig5.png', ct_plan['fig5_impact_computed_torque.png']()),
                      ('fig6.png', fig6)):
        F.save_figure(fig, tmp_path / name)
        _assert_png(tmp_path / name)


def test_compare_writes_one_png_with_both_runs(flat_bag, ct_bag, flat_run, ct_run, tmp_path):
    out = tmp_path / 'cmp'
    assert plot.main(['--compare', str(flat_bag), str(ct_bag), '--out', str(out)]) == 0
    files = list(out.glob('compare_*.png'))
    assert len(files) == 1
    _assert_png(files[0])
    fig = F.figure_compare(flat_run, ct_run, 2)
    titles = ' '.join(ax.get_title() for ax in fig.axes)
    assert 'flat / impedance' in titles and 'flat / computed_torque' in titles
    assert 'peak foot load [N]' in _labels(fig)


def test_animation_is_a_small_gif(flat_run, tmp_path):
    from biped_analysis.animate import frame_indices, write_gif
    idx = frame_indices(flat_run.t, fps=10.0)
    assert len(idx) == 17 and idx[0] == 0 and idx[-1] == len(flat_run.t) - 1
    path = tmp_path / 'walk.gif'
    frames = write_gif(flat_run, path, fps=10.0)
    assert frames == 17
    with Image.open(path) as im:
        assert im.format == 'GIF' and im.n_frames == 17
    assert path.stat().st_size < 3_000_000


# ----------------------------------------------------------------------------- errors


def _run_cli(*args: str) -> subprocess.CompletedProcess:
    """The biped-plot executable in its own process (its entry point and exit code)."""
    exe = Path(sys.executable).parent / 'biped-plot'
    return subprocess.run([str(exe), *args], capture_output=True, text=True, timeout=120)


@pytest.fixture
def run_main(capsys):
    """``plot.main(argv)`` in this process, as a finished process: what the executable does
    but its start-up (an exception escaping main fails the test, as a traceback would)."""
    def run(*args: str) -> subprocess.CompletedProcess:
        capsys.readouterr()
        try:
            code = plot.main(list(args))
        except SystemExit as exc:   # argparse's own usage errors
            code = exc.code
        out = capsys.readouterr()
        return subprocess.CompletedProcess(['biped-plot', *args], code, out.out, out.err)
    return run


def _one_clean_line(res: subprocess.CompletedProcess) -> str:
    assert res.returncode != 0
    assert 'Traceback' not in res.stderr
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, res.stderr
    assert lines[0].startswith('biped-plot: error: ')
    return lines[0]


def test_missing_bag_is_one_line(tmp_path):
    line = _one_clean_line(_run_cli(str(tmp_path / 'nope')))
    assert 'no such bag directory' in line


def test_truncated_bag_is_one_line(flat_bag, tmp_path, run_main):
    import shutil
    bag = tmp_path / 'broken'
    shutil.copytree(flat_bag, bag)
    mcap = next(bag.glob('*.mcap'))
    data = mcap.read_bytes()
    mcap.write_bytes(data[:len(data) // 2])
    line = _one_clean_line(run_main(str(bag)))
    assert 'truncated' in line


def test_bag_without_joint_states_names_the_topic(tmp_path, run_main):
    bag = write_synthetic_walk(tmp_path / 'partial', skip_topics=(topics.JOINT_STATES,))
    line = _one_clean_line(run_main(str(bag), '--out', str(tmp_path / 'o')))
    assert '/joint_states' in line


def test_run_without_strikes_still_plots_heights(tmp_path, run_main):
    bag = write_synthetic_walk(tmp_path / 'nostrike', strikes=False)
    with warnings.catch_warnings():
        warnings.simplefilter('error')   # its one line is the warning: no Python warning too
        res = run_main(str(bag), '--out', str(tmp_path / 'o'))
    assert res.returncode == 0, res.stderr
    assert 'no heel strike' in res.stderr
    assert (tmp_path / 'o' / 'fig3_foot_heights.png').is_file()


def test_fallen_run_is_cropped_after_the_fall(flat_run):
    import dataclasses
    fallen = dataclasses.replace(flat_run, fall_time_s=0.7)
    fig = F.figure_foot_heights(fallen)
    assert fig.axes[1].get_xlim()[1] == pytest.approx(1.1)
    assert 'fell at t = 0.70 s' in fig.axes[0].get_title()
    assert F.strikes_before_fall(fallen) == flat_run.strikes[:1]


def test_offline_markers_bag_reads_back_with_rosbags_and_mcap(flat_bag, flat_run, tmp_path):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    out = tmp_path / 'markers'
    every = 25
    count = plot.write_markers_bag(flat_run, out, every)
    assert count == math.ceil(len(flat_run.t) / every)
    arrays = [(t, m) for topic, t, m in bagio.read_messages(out, ['/robot_markers'])]
    assert len(arrays) == count
    for k, (t_ns, arr) in enumerate(arrays):
        i = k * every
        assert t_ns == round(flat_run.t[i] * 1e9)
        leg = {(m.ns, m.id): m for m in arr.markers}[('left_leg', 0)]
        assert leg.header.frame_id == 'odom' and leg.type == 4
        assert (leg.points[0].x, leg.points[0].z) == pytest.approx(tuple(flat_run.q[i, :2]))
    with open(next(out.glob('*.mcap')), 'rb') as f:
        decoded = [(c.topic, m) for _s, c, _r, m in
                   make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages()]
    heights = [m for topic, m in decoded if topic == '/foot_heights']
    assert len(heights) == count
    assert min(min(h.position) for h in heights) == pytest.approx(REST_Z, abs=1e-9)


@pytest.mark.parametrize('option', [['--fps', '1e300'], ['--speed', '1e-300'], ['--fps', '0'],
                                    ['--speed', '1e300']])
def test_gif_rates_out_of_range_are_usage_errors_before_any_png(flat_bag, tmp_path, option,
                                                                run_main):
    out = tmp_path / 'o'
    res = run_main(str(flat_bag), '--animate', *option, '--out', str(out))
    assert res.returncode == 2
    line = _one_clean_line(res)
    assert option[0] in line and 'must be in' in line
    assert not out.exists()


def test_frame_count_is_bounded_whatever_the_rates():
    from biped_analysis.animate import frame_indices
    t = np.linspace(0.0, 10.0, 5001)
    for fps, speed in ((1e300, 1.0), (20.0, 1e-300), (1e-300, 1e-300)):
        idx = frame_indices(t, fps, speed)   # used to raise "Maximum allowed size exceeded"
        assert 1 <= len(idx) <= 600 and idx[0] == 0


def test_existing_markers_dir_is_refused_before_any_png(flat_bag, tmp_path, run_main):
    out = tmp_path / 'o'
    (out / 'markers').mkdir(parents=True)
    res = run_main(str(flat_bag), '--markers', '--out', str(out))
    assert res.returncode == 2
    assert 'markers exists already' in _one_clean_line(res)
    assert [p.name for p in out.iterdir()] == ['markers']
