"""Replay regression on the committed reference bags (bags/reference/, see bags/README.md).

The recorded sensor data of each run are fed, message by message, through today's gait-phase
detector and controller (the very functions the nodes call, through the same message
conversion). They must reproduce the recorded /gait_phase exactly and /joint_commands to within
COMMAND_TOLERANCE_NM, since the loop is deterministic; the detector over /foot_contacts alone
(biped-analyze's recomputation) must give the recorded /heel_strike and /gait_phase. The bags'
metrics must keep the paper's result.

Each bag is decoded once per test process (``decoded``: the messages of every topic a test
here reads, in log-time order) and every test of the bag reads that list; the module is one
xdist group, so that one worker decodes each bag once (decoding is half the module's cost).
The cyclic garbage collector is paused while a bag is decoded: the ~10^5 messages kept alive
would set it off again and again, tracing the growing list each time (twice the cost of the
decoding itself). Once decoded, they are frozen (``gc.freeze``): they live as long as the
process, hold no reference cycles, and each later full collection would trace them again.
"""

from __future__ import annotations

import functools
import gc
from pathlib import Path

import numpy as np
import pytest
import yaml

from biped_analysis import analyze
from biped_analysis.analyze import analyze_bag
from biped_analysis.recompute import detector_params_of_run, recompute_phases
from biped_bag.bagio import open_bag, read_messages
from biped_common import topics
from biped_common.conversions import (
    foot_loads, gait_phase_from_msg, joint_state_arrays, odom_planar, stamp_to_ns, wrench_planar,
)
from biped_gait_phase.detector import GaitPhaseDetector
from biped_impedance_controller.controller import (
    ControllerInput, ControllerParams, WalkingController,
)
from biped_impedance_controller.gait import GaitParams
from biped_model.params import JOINT_NAMES

REFERENCE = Path(__file__).resolve().parents[2] / 'bags' / 'reference'
RUNS = ('flat_impedance', 'flat_computed_torque', 'uneven_impedance')
#: Bit for bit on the CPU that recorded the bags, not across CPUs: numpy and its OpenBLAS pick
#: their kernels by the CPU's instruction sets, which round differently (bags of an Intel Xeon
#: replayed on an AMD EPYC: up to 1.5e-10 N m off with impedance control, 2.7e-9 with computed
#: torque, every phase equal). A change to the control law moves the commands by orders of
#: magnitude more.
COMMAND_TOLERANCE_NM = 1e-6
REPLAY_TOPICS = (topics.JOINT_STATES, topics.GROUND_TRUTH_ODOM, topics.FOOT_WRENCH['left'],
                 topics.FOOT_WRENCH['right'], topics.FOOT_CONTACTS, topics.GAIT_PHASE,
                 topics.JOINT_COMMANDS)
#: every topic a test here reads: the replay's, the clock, and what analyze_bag reads
READ_TOPICS = frozenset(REPLAY_TOPICS + (topics.CLOCK,) + tuple(analyze.SERIES_TOPICS))

pytestmark = pytest.mark.xdist_group('reference_bags')


def bag(name: str) -> Path:
    path = REFERENCE / name
    if not (path / 'metadata.yaml').is_file():
        pytest.fail(f'reference bag {path} is missing (see bags/README.md to regenerate)')
    return path


@functools.lru_cache(maxsize=None)
def decoded(name: str) -> tuple[tuple[str, int, object], ...]:
    """``(topic, t_ns, msg)`` of READ_TOPICS in the bag ``name``, as ``read_messages`` yields
    them (log-time order); read and decoded once per process."""
    was_enabled = gc.isenabled()
    gc.disable()
    try:
        msgs = tuple(read_messages(bag(name), READ_TOPICS))
        gc.freeze()
        return msgs
    finally:
        if was_enabled:
            gc.enable()


def messages(name: str, wanted) -> list[tuple[str, int, object]]:
    """What ``read_messages(bag(name), wanted)`` yields, from the decoded bag."""
    wanted = set(wanted)
    assert wanted <= READ_TOPICS, wanted - READ_TOPICS
    return [m for m in decoded(name) if m[0] in wanted]


def decoded_read_messages(path, wanted):
    """``read_messages`` for analyze: a reference bag's directory (or ``open_bag``'s answer for
    it) and its topics, from the decoded bag."""
    path = Path(getattr(path, 'path', path)).resolve()
    name, = (name for name in RUNS if bag(name).resolve() == path)
    return iter(messages(name, wanted))


def by_stamp(name: str) -> dict[int, dict[str, object]]:
    steps: dict[int, dict[str, object]] = {}
    for topic, _t, msg in messages(name, REPLAY_TOPICS):
        steps.setdefault(stamp_to_ns(msg.header.stamp), {})[topic] = msg
    return steps


@pytest.mark.parametrize('name', RUNS)
def test_reference_bag_is_valid_rosbag2_mcap(name):
    info = open_bag(bag(name))
    assert info.version == 9
    meta = yaml.safe_load((bag(name) / 'metadata.yaml').read_text())
    assert meta['rosbag2_bagfile_information']['storage_identifier'] == 'mcap'
    counts = {t: i.count for t, i in info.topics.items()}
    n = counts[topics.JOINT_STATES]
    for t in (topics.FOOT_CONTACTS, topics.GAIT_PHASE, topics.JOINT_COMMANDS):
        assert counts[t] == n, f'{t}: {counts[t]} messages for {n} states'
    # /clock: state 0, then one per clock_period of simulated time (every state in the bags
    # made before the simulator had the parameter), and the last state
    clock = sorted({stamp_to_ns(m.clock) for _, _, m in messages(name, [topics.CLOCK])})
    states = sorted({stamp_to_ns(m.header.stamp)
                     for _, _, m in messages(name, [topics.JOINT_STATES])})
    assert clock[0] == 0 and clock[-1] == states[-1] and set(clock) <= set(states)
    gaps = set(np.diff(clock[:-1]))
    assert len(gaps) == 1 and 0 < clock[-1] - clock[-2] <= gaps.pop()


@pytest.mark.parametrize('name', RUNS)
def test_replay_reproduces_recorded_phases_and_commands(name):
    path = bag(name)
    run = yaml.safe_load((path / 'run.yaml').read_text())
    ctrl_params = run['parameters']['biped_impedance_controller']['ros__parameters']
    gait = GaitParams(**ctrl_params['gait'])
    controller = WalkingController(ControllerParams(mode=run['controller']), gait)
    detector = GaitPhaseDetector()
    steps = by_stamp(name)
    compared = 0
    worst = 0.0
    for stamp in sorted(steps):
        m = steps[stamp]
        if len(m) < 7:
            continue
        out = detector.update(stamp * 1e-9, *foot_loads(m[topics.FOOT_CONTACTS]))
        recorded_phase = gait_phase_from_msg(m[topics.GAIT_PHASE])
        for leg in ('left', 'right'):
            assert out.legs[leg].phase.value == recorded_phase[leg]['phase'], (stamp, leg)
        pos, vel, _ = joint_state_arrays(m[topics.JOINT_STATES], JOINT_NAMES)
        pose, twist = odom_planar(m[topics.GROUND_TRUTH_ODOM])
        wrench = {leg: np.array(wrench_planar(m[topics.FOOT_WRENCH[leg]]))
                  for leg in ('left', 'right')}
        phase = {leg: recorded_phase[leg]['phase'] for leg in ('left', 'right')}
        tau = controller.update(ControllerInput(stamp * 1e-9, np.concatenate([pose, pos]),
                                                np.concatenate([twist, vel]), wrench, phase))
        _, _, recorded_tau = joint_state_arrays(m[topics.JOINT_COMMANDS], JOINT_NAMES)
        off = float(np.max(np.abs(tau - recorded_tau)))
        assert off <= COMMAND_TOLERANCE_NM, (stamp, tau, recorded_tau)
        worst = max(worst, off)
        compared += 1
    assert compared > 1000
    print(f'{name}: {compared} commands, at most {worst:.3g} N m from the recorded ones')


def test_reference_metrics_keep_the_papers_result(monkeypatch):
    # analyze_bag itself, on the messages read_messages gives it, decoded once for the module
    monkeypatch.setattr(analyze, 'read_messages', decoded_read_messages)
    flat = analyze_bag(bag('flat_impedance'))
    assert flat['steps'] >= 10 and not flat['fallen']
    assert all(s['liftoffs'] == 0 for s in flat['strikes'])
    uneven = analyze_bag(bag('uneven_impedance'))
    assert not uneven['fallen'] and all(s['liftoffs'] == 0 for s in uneven['strikes'])
    ct = analyze_bag(bag('flat_computed_torque'))
    assert ct['strikes'] and ct['strikes'][0]['liftoffs'] >= 1
    # smooth laws: nothing clipped before any fall (the old baseline clipped 84 % of its ticks)
    for metrics in (flat, uneven, ct):
        assert metrics['torque_at_limit_fraction'] < 0.01
    assert max(s['peak_force_n'] for s in flat['strikes']) < \
        max(s['peak_force_n'] for s in ct['strikes'])


@pytest.fixture
def decoded_reads(monkeypatch):
    """analyze reads the bags through ``messages``: decoded once for the module."""
    monkeypatch.setattr(analyze, 'read_messages', decoded_read_messages)


def test_the_complete_bag_is_complete(decoded_reads):
    """Exit 0 and the old values: the last strike, which the run's end cut, is marked (its
    values are those of the part the run recorded) but the bag is complete."""
    complete = analyze_bag(bag('flat_impedance'))
    assert complete['complete'] is True and complete['warnings'] == [] and not complete['gaps']
    assert complete['steps'] == 11 and complete['fallen'] is False
    first = complete['strikes'][0]
    assert (first['peak_force_n'], first['max_compression_m']) == (152.16, 0.00495)
    assert all(s['complete'] for s in complete['strikes'][:10])
    last = complete['strikes'][10]
    assert last['complete'] is False and 'run ended' in last['incomplete']
    assert last['peak_force_n'] == 123.7 and last['weight_acceptance_s'] is None


@pytest.mark.parametrize('name, count', [('flat_impedance', 11), ('flat_computed_torque', 2)])
def test_recomputed_phases_and_strikes_equal_the_recorded_ones(decoded_reads, name, count):
    """The gait-phase node's detector over the recorded /foot_contacts gives the recorded
    /heel_strike, bit for bit, and the recorded /gait_phase of every sample (the computed-
    torque run bounces: liftoffs in weight acceptance, a fall)."""
    series = analyze._load_series(bag(name))
    params = detector_params_of_run(analyze.load_run_info(bag(name)))
    phase_t, phase, strikes = recompute_phases(series['contacts_ns'], series['force'], params)
    assert len(strikes) == count and strikes == series['strikes']
    np.testing.assert_array_equal(phase_t, series['phase_t'])
    assert phase == series['phase']
