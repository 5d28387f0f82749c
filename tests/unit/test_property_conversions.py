"""Bad input, systematically: property-based tests (hypothesis) of every conversion from
messages and parameters into the pure modules.

The property everywhere: arbitrary arrays, lengths, NaN / inf, huge values, empty or repeated
names give either a clear rejection -- a ValueError (``MessageError`` for messages) whose text
names the problem -- or a valid result (right shape, finite where the contract says so); no other
exception type ever escapes, so no subscriber callback can die on a message. Messages are
duck-typed stand-ins (``SimpleNamespace`` with the ROS field names), which is what the readers
accept from rclpy and rosbags alike; they can hold what a corrupt or foreign publisher could send.
"""

from __future__ import annotations

import copy
import math
from types import SimpleNamespace as NS

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, example, given, settings, strategies as st

from biped_common import conversions as cv
from biped_common.topics import CONTACT_POINT_NAMES, LEG_STATUS_NAME
from biped_gait_phase.detector import DetectorParams, GaitPhaseDetector, Phase
from biped_impedance_controller.controller import (ControllerInput, ControllerParams,
                                                   WalkingController)
from biped_impedance_controller.gait import GaitParams
from biped_model.kinematics import standing_configuration
from biped_model.params import JOINT_NAMES, RobotParams
from biped_sim.contact import PadParams
from biped_sim.ground import GroundProfile

SETTINGS = settings(max_examples=300, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow])
#: any float: NaN, +-inf, huge, subnormal, -0.0
ANY = st.floats(allow_nan=True, allow_infinity=True)
HUGE = st.sampled_from([1e308, -1e308, 1e300, 1e19, -1e19, 5e-324])
VALUE = st.one_of(ANY, HUGE, st.floats(-10.0, 10.0))
NAME = st.one_of(st.sampled_from(list(JOINT_NAMES) + list(CONTACT_POINT_NAMES) + ['', ' ']),
                 st.text(max_size=12))


def clear(exc: BaseException) -> None:
    """A rejection must be a ValueError carrying a message."""
    assert isinstance(exc, ValueError), type(exc)
    assert str(exc).strip(), 'empty message'


def joint_state(names, position, velocity, effort) -> NS:
    return NS(header=NS(stamp=NS(sec=0, nanosec=0)), name=list(names), position=list(position),
              velocity=list(velocity), effort=list(effort))


@st.composite
def joint_state_msgs(draw, wanted=JOINT_NAMES):
    """Mostly plausible JointStates: the wanted names shuffled, sometimes one missing, doubled or
    replaced, extra names, and fields of the right, a wrong, or zero length."""
    names = list(draw(st.permutations(list(wanted))))
    mutation = draw(st.sampled_from(['none', 'none', 'drop', 'dup', 'extra', 'replace']))
    if mutation == 'drop':
        names.pop(draw(st.integers(0, len(names) - 1)))
    elif mutation == 'dup':
        names.append(draw(st.sampled_from(names)))
    elif mutation == 'extra':
        names += draw(st.lists(NAME, max_size=3))
    elif mutation == 'replace':
        names[draw(st.integers(0, len(names) - 1))] = draw(NAME)
    n = len(names)

    def field():
        length = draw(st.sampled_from([n, n, n, 0, max(n - 1, 0), n + 1]))
        return draw(st.lists(VALUE, min_size=length, max_size=length))
    return joint_state(names, field(), field(), field())


def same(a: float, b: float) -> bool:
    return (math.isnan(a) and math.isnan(b)) or a == b


# ----------------------------------------------------------------------------- readers
@SETTINGS
@given(joint_state_msgs())
def test_joint_state_arrays_valid_or_clear_rejection(msg):
    try:
        pos, vel, eff = cv.joint_state_arrays(msg, JOINT_NAMES)
    except Exception as exc:  # noqa: BLE001 -- the property: only a clear ValueError
        clear(exc)
        return
    index = {n: i for i, n in enumerate(msg.name)}
    for out, raw in ((pos, msg.position), (vel, msg.velocity), (eff, msg.effort)):
        assert out.shape == (6,)
        for j, name in enumerate(JOINT_NAMES):   # the value of that name, or NaN if empty
            assert same(float(out[j]), float(raw[index[name]]) if raw else math.nan)


@SETTINGS
@given(joint_state_msgs(CONTACT_POINT_NAMES))
def test_foot_loads_valid_or_clear_rejection(msg):
    try:
        left, right = cv.foot_loads(msg)
    except Exception as exc:  # noqa: BLE001
        clear(exc)
        return
    index = {n: i for i, n in enumerate(msg.name)}
    f = [float(msg.effort[index[n]]) for n in CONTACT_POINT_NAMES]
    assert same(left, f[0] + f[1]) and same(right, f[2] + f[3])


@SETTINGS
@given(joint_state_msgs())
@example(joint_state([], [], [], []))
@example(joint_state([''] * 6, [], [], [0.0] * 6))
def test_validate_joint_command_never_raises(msg):
    tau, why = cv.validate_joint_command(msg, JOINT_NAMES)
    acceptable = (sorted(msg.name) == sorted(JOINT_NAMES) and len(msg.effort) == 6
                  and all(math.isfinite(float(e)) for e in msg.effort))
    if tau is None:
        assert why and not acceptable
    else:
        assert acceptable and why == ''
        assert tau.shape == (6,) and np.all(np.isfinite(tau))
        assert tau.tolist() == [float(msg.effort[msg.name.index(n)]) for n in JOINT_NAMES]


@SETTINGS
@given(st.lists(VALUE, min_size=13, max_size=13))
def test_odom_and_wrench_readers_never_raise(v):
    odom = NS(pose=NS(pose=NS(position=NS(x=v[0], y=v[1], z=v[2]),
                              orientation=NS(x=v[3], y=v[4], z=v[5], w=v[6]))),
              twist=NS(twist=NS(linear=NS(x=v[7], y=0.0, z=v[8]),
                                angular=NS(x=0.0, y=v[9], z=0.0))))
    pose, twist = cv.odom_planar(odom)
    assert pose.shape == (3,) and twist.shape == (3,)
    theta = pose[2]
    quat_ok = all(math.isfinite(c) for c in v[3:7])
    assert math.isnan(theta) == (not quat_ok) or (quat_ok and v[3:7] == [0.0] * 4)
    if quat_ok:
        assert -math.pi <= theta <= math.pi or math.isnan(theta)
    wrench = NS(wrench=NS(force=NS(x=v[10], y=0.0, z=v[11]), torque=NS(x=0.0, y=v[12], z=0.0)))
    assert [same(a, b) for a, b in zip(cv.wrench_planar(wrench), v[10:13])] == [True] * 3


@SETTINGS
@given(st.floats(-math.pi, math.pi))
def test_pitch_quaternion_round_trip(theta):
    back = cv.quaternion_to_pitch(*cv.pitch_to_quaternion(theta))
    assert math.isclose(math.remainder(back - theta, 2 * math.pi), 0.0, abs_tol=1e-9)


STATUS_NAME = st.one_of(st.sampled_from(list(LEG_STATUS_NAME.values()) + ['', 'left']),
                        st.text(max_size=8))
PHASE = st.one_of(st.sampled_from(list(cv.GAIT_PHASES)), st.text(max_size=10))
KEY = st.one_of(st.sampled_from(['contact', 'load_n', 'time_in_phase_s', 'liftoffs',
                                 'liftoffs_total', 't_strike_s']), st.text(max_size=6))
TEXT = st.one_of(st.sampled_from(['true', 'false', '1', '-3', '0.5', 'nan', 'inf', '1e400']),
                 st.text(max_size=8))


@st.composite
def diagnostic_arrays(draw):
    statuses = draw(st.lists(st.tuples(STATUS_NAME, PHASE,
                                       st.lists(st.tuples(KEY, TEXT), max_size=6)),
                             max_size=4))
    return NS(header=NS(stamp=NS(sec=0, nanosec=0)),
              status=[NS(name=n, message=m, values=[NS(key=k, value=t) for k, t in kv])
                      for n, m, kv in statuses])


@SETTINGS
@given(diagnostic_arrays())
def test_diagnostic_readers_valid_or_clear_rejection(msg):
    try:
        phases = cv.gait_phases(msg)
    except Exception as exc:  # noqa: BLE001
        clear(exc)
    else:
        assert set(phases) == {'left', 'right'}
        assert set(phases.values()) <= set(cv.GAIT_PHASES)
    for reader in (cv.gait_phase_from_msg, cv.heel_strikes_from_msg):
        try:
            reader(msg)
        except Exception as exc:  # noqa: BLE001
            clear(exc)


# ----------------------------------------------------------------------------- controller path
Q_STAND = standing_configuration(RobotParams(), 0.58, (0.0, 0.0), (0.008, 0.008))
_PROTOTYPE: dict[str, WalkingController] = {}


def fresh_controller(mode: str) -> WalkingController:
    if mode not in _PROTOTYPE:
        _PROTOTYPE[mode] = WalkingController(ControllerParams(mode=mode))
    return copy.deepcopy(_PROTOTYPE[mode])   # 2 ms instead of planning the gait again


SCALE = st.sampled_from([0.0, 0.01, 0.3, 10.0, 1e3, 1e6, 1e300])


@st.composite
def controller_inputs(draw):
    """Five messages of one step around a standing robot, perturbed from nothing to absurd."""
    dq = np.array(draw(st.lists(st.floats(-1, 1), min_size=9, max_size=9))) * draw(SCALE)
    q = Q_STAND + dq
    v = np.array(draw(st.lists(st.floats(-1, 1), min_size=9, max_size=9))) * draw(SCALE)
    if draw(st.booleans()):                                  # poison one entry
        (q if draw(st.booleans()) else v)[draw(st.integers(0, 8))] = draw(ANY)
    js = joint_state(JOINT_NAMES, q[3:], v[3:], [0.0] * 6)
    if draw(st.integers(0, 9)) == 0:
        js = draw(joint_state_msgs())
    odom = cv.fill_odom(NS(header=NS(stamp=NS()), pose=NS(pose=NS(position=NS(),
                                                                  orientation=NS())),
                           twist=NS(twist=NS(linear=NS(), angular=NS()))),
                        0, 'odom', 'base_link', q[:3], v[:3]) if np.all(np.isfinite(q[:3])) \
        else NS(pose=NS(pose=NS(position=NS(x=q[0], y=0.0, z=q[1]),
                                orientation=NS(x=0.0, y=q[2], z=0.0, w=1.0))),
                twist=NS(twist=NS(linear=NS(x=v[0], y=0.0, z=v[1]),
                                  angular=NS(x=0.0, y=v[2], z=0.0))))
    force = draw(st.lists(st.one_of(st.floats(-500, 500), VALUE), min_size=6, max_size=6))
    wrenches = [NS(wrench=NS(force=NS(x=force[i], y=0.0, z=force[i + 1]),
                             torque=NS(x=0.0, y=force[i + 2], z=0.0))) for i in (0, 3)]
    phase = NS(status=[NS(name=LEG_STATUS_NAME[leg], message=draw(PHASE), values=[])
                       for leg in ('left', 'right')])
    if draw(st.integers(0, 9)) == 0:
        phase = draw(diagnostic_arrays())
    t = draw(st.one_of(st.floats(0.0, 20.0), ANY))
    return t, js, odom, wrenches, phase


@settings(max_examples=250, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(controller_inputs(), st.sampled_from(['impedance', 'computed_torque']))
def test_controller_path_rejects_clearly_or_returns_finite_torques(inputs, mode):
    """Messages -> controller_measurements -> WalkingController.update, as the node runs it."""
    t, js, odom, (lw, rw), phase = inputs
    try:
        q, v, wrench, phases = cv.controller_measurements(js, odom, lw, rw, phase, JOINT_NAMES)
    except Exception as exc:  # noqa: BLE001
        clear(exc)
        return
    assert q.shape == v.shape == (9,)
    for arr, limit in ((q, cv.STATE_LIMITS['position']), (v, cv.STATE_LIMITS['velocity'])):
        assert np.all(np.isfinite(arr)) and np.all(np.abs(arr) <= limit)
    assume(math.isfinite(t))    # the node builds t from an integer stamp: always finite
    ctrl = fresh_controller(mode)
    limit = ctrl.params.torque_limit
    # the first tick fixes the plan's start; the second sees the (perturbed) state
    ctrl.update(ControllerInput(0.0, Q_STAND, np.zeros(9), {'left': np.zeros(3),
                                                            'right': np.zeros(3)},
                                {'left': 'single_support', 'right': 'single_support'}))
    tau = ctrl.update(ControllerInput(abs(t), q, v, wrench, phases))
    assert tau.shape == (6,) and np.all(np.isfinite(tau)) and np.all(np.abs(tau) <= limit)


@pytest.mark.parametrize('bad', [math.nan, math.inf, 1e300])
def test_walking_controller_on_unvalidated_input_is_guarded_by_the_node(bad):
    """Without controller_measurements, update() meets the model's trigonometry with a huge or
    non-finite state and raises ValueError('math domain error') or LinAlgError: the node keeps
    both in its caught set, and this test documents why the validation sits in front."""
    ctrl = fresh_controller('impedance')
    q = Q_STAND.copy()
    q[5] = bad
    inp = ControllerInput(0.1, q, np.zeros(9), {'left': np.zeros(3), 'right': np.zeros(3)},
                          {'left': 'single_support', 'right': 'single_support'})
    try:
        tau = ctrl.update(inp)
    except (ValueError, ArithmeticError, np.linalg.LinAlgError):
        return
    assert tau.shape == (6,) and np.all(np.isfinite(tau))
    with pytest.raises(ValueError, match='not finite or beyond'):
        cv.checked_values('position', q, 9, cv.STATE_LIMITS['position'])


# ----------------------------------------------------------------------------- detector
@SETTINGS
@given(st.lists(st.tuples(st.one_of(st.floats(0.0, 5.0), ANY, HUGE), VALUE, VALUE),
                max_size=60))
def test_detector_update_never_raises_and_stays_consistent(samples):
    det = GaitPhaseDetector()
    last_t = None
    for t, left, right in samples:
        out = det.update(t, left, right)
        expect = (math.isfinite(t) and (last_t is None or t > last_t))
        assert out.accepted == expect
        if expect:
            last_t = t
        for leg in ('left', 'right'):
            s = out.legs[leg]
            assert isinstance(s.phase, Phase) and isinstance(s.contact, bool)
            assert not (s.time_in_phase_s < 0.0)
            assert s.liftoffs >= 0 and s.liftoffs_total >= s.liftoffs
        for strike in out.heel_strikes:
            assert math.isfinite(strike.t_strike) and math.isfinite(strike.load_n)
    st_ = det.stats
    assert st_.samples + st_.repeated + st_.out_of_order + st_.bad_stamp == len(samples)


# ----------------------------------------------------------------------------- parameter sets
def constructed_or_clear(cls, kwargs):
    try:
        return cls(**kwargs)
    except Exception as exc:  # noqa: BLE001
        clear(exc)
        assert cls.__name__ in str(exc) or any(k in str(exc) for k in kwargs), str(exc)
        return None


def floats_like(default):
    if isinstance(default, tuple):
        return st.lists(VALUE, min_size=0, max_size=5).map(tuple) | st.just(default)
    if isinstance(default, bool):
        return st.booleans()
    if isinstance(default, int):
        return st.integers(-10, 20000) | st.just(default)
    if isinstance(default, float):
        return VALUE | st.just(default)
    return st.text(max_size=10) | st.just(default)


def overrides(cls):
    defaults = {f: getattr(cls(), f) for f in cls.__dataclass_fields__ if not f.startswith('_')}
    return st.fixed_dictionaries({}, optional={k: floats_like(v) for k, v in defaults.items()})


def all_finite(obj) -> bool:
    for name in obj.__dataclass_fields__:
        value = getattr(obj, name)
        items = value if isinstance(value, tuple) else (value,)
        for x in items:
            if isinstance(x, float) and not math.isfinite(x):
                return False
    return True


@SETTINGS
@given(overrides(ControllerParams))
def test_controller_params_valid_or_clear(kwargs):
    p = constructed_or_clear(ControllerParams, kwargs)
    assert p is None or all_finite(p)


@SETTINGS
@given(overrides(GaitParams))
def test_gait_params_valid_or_clear(kwargs):
    p = constructed_or_clear(GaitParams, kwargs)
    assert p is None or all_finite(p)


@SETTINGS
@given(overrides(PadParams))
def test_pad_params_valid_or_clear(kwargs):
    p = constructed_or_clear(PadParams, kwargs)
    assert p is None or (all_finite(p) and min(p.alpha, p.k_v, p.k_h, p.b_h, p.t_pad) > 0)


@SETTINGS
@given(overrides(DetectorParams))
def test_detector_params_valid_or_clear(kwargs):
    p = constructed_or_clear(DetectorParams, kwargs)
    assert p is None or (all_finite(p) and p.make_threshold_n > p.break_threshold_n >= 0)


@SETTINGS
@given(st.lists(VALUE, max_size=6), st.lists(VALUE, max_size=6))
def test_ground_profile_valid_or_clear(xs, hs):
    try:
        g = GroundProfile.from_lists(xs, hs)
    except Exception as exc:  # noqa: BLE001
        clear(exc)
        return
    assert len(xs) == len(hs)
    starts = [x for x, _ in g.steps]
    assert starts == sorted(set(starts)) and all(abs(h) <= 1.0 for _, h in g.steps)
    for x in starts + [-1e9, 1e9]:
        assert math.isfinite(g.height(x))
