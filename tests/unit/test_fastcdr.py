"""biped_common.fastcdr: exact against rclpy.serialization, and robust on arbitrary bytes.

* Every encoder's bytes deserialize with rclpy to the same field values (floats bit for bit), and
  are the canonical bytes of the message (rosbags re-serialization: zero padding).
* Every decoder reads rclpy-serialized messages to the same values, bit for bit.
* Property (hypothesis, like tests/unit/test_property_conversions.py): arbitrary bytes,
  truncated or corrupted messages give either a well-formed result or a ``CdrError`` -- a
  ``MessageError`` with a message, which the node callbacks count as bad input; no other
  exception escapes.
"""

from __future__ import annotations

import math
import struct

import pytest
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import WrenchStamped
from hypothesis import HealthCheck, example, given, settings, strategies as st
from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.typesys import Stores, get_typestore
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from biped_common import fastcdr
from biped_common.conversions import MessageError, fill_joint_state, set_stamp
from biped_common.topics import CONTACT_POINT_NAMES
from biped_model.params import JOINT_NAMES

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
#: 100 examples per property (with the explicit @example edge cases): every strategy branch
#: (names, lengths, NaN payloads, -0.0, subnormals) is still drawn several times; 300 cost ~3x
SETTINGS = settings(max_examples=100, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow])
ANY = st.floats(allow_nan=True, allow_infinity=True)
#: NaNs with payloads and signs, -0.0, subnormals: bit patterns must survive
BITS = st.integers(0, 2 ** 64 - 1).map(lambda b: struct.unpack('<d', struct.pack('<Q', b))[0])
VALUE = st.one_of(ANY, BITS, st.sampled_from([0.0, -0.0, 5e-324, 1e308]))
TEXT = st.text(max_size=12).filter(lambda s: '\x00' not in s)
NS = st.integers(0, 2 ** 31 * 10 ** 9 - 1)


def bits(x: float) -> bytes:
    return struct.pack('<d', x)


def same_floats(a, b) -> bool:
    return len(a) == len(b) and all(bits(float(x)) == bits(float(y)) for x, y in zip(a, b))


def canonical(data: bytes, typename: str) -> bytes:
    """rosbags' re-serialization (zero padding); bytes after the message are dropped (rclpy's
    ``serialize_message`` leaves up to 8, which ``Typestore.deserialize_cdr`` refuses)."""
    assert data[:2] == b'\x00\x01'
    msgdef = TYPESTORE.get_msgdef(typename)
    msg, _ = msgdef.deserialize_cdr_le(memoryview(data)[4:], 0, msgdef.cls, TYPESTORE)
    return bytes(TYPESTORE.serialize_cdr(msg, typename))


def ns_of(stamp) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


# ----------------------------------------------------------------------------- exactness
@SETTINGS
@given(NS, st.lists(TEXT, max_size=7), st.data(), TEXT)
def test_joint_state_encoder_and_decoder_match_rclpy(ns, names, data, frame_id):
    n = len(names)
    fields = [data.draw(st.one_of(st.just([]), st.lists(VALUE, min_size=n, max_size=n)))
              for _ in range(3)]
    enc = fastcdr.encode_joint_state(ns, names, *fields, frame_id=frame_id)
    msg = deserialize_message(enc, JointState)
    assert ns_of(msg.header.stamp) == ns and msg.header.frame_id == frame_id
    assert list(msg.name) == names
    for got, want in zip((msg.position, msg.velocity, msg.effort), fields):
        assert same_floats(got, want)
    assert enc == canonical(enc, 'sensor_msgs/msg/JointState')
    ref = fill_joint_state(JointState(), ns, names, *fields)
    ref.header.frame_id = frame_id
    dec = fastcdr.decode_joint_state(bytes(serialize_message(ref)))
    assert ns_of(dec.header.stamp) == ns and dec.header.frame_id == frame_id
    assert dec.name == names
    for got, want in zip((dec.position, dec.velocity, dec.effort), fields):
        assert same_floats(got, want)
    assert canonical(bytes(serialize_message(ref)), 'sensor_msgs/msg/JointState') == enc


@SETTINGS
@given(NS, TEXT, st.lists(VALUE, min_size=6, max_size=6))
def test_wrench_encoder_and_decoder_match_rclpy(ns, frame_id, v):
    enc = fastcdr.encode_wrench_stamped(ns, frame_id, v[:3], v[3:])
    msg = deserialize_message(enc, WrenchStamped)
    w = msg.wrench
    assert ns_of(msg.header.stamp) == ns and msg.header.frame_id == frame_id
    assert same_floats([w.force.x, w.force.y, w.force.z, w.torque.x, w.torque.y, w.torque.z], v)
    assert enc == canonical(enc, 'geometry_msgs/msg/WrenchStamped')
    dec = fastcdr.decode_wrench_stamped(bytes(serialize_message(msg)))
    w = dec.wrench
    assert ns_of(dec.header.stamp) == ns and dec.header.frame_id == frame_id
    assert same_floats([w.force.x, w.force.y, w.force.z, w.torque.x, w.torque.y, w.torque.z], v)


@SETTINGS
@given(NS, TEXT, TEXT, st.lists(VALUE, min_size=13, max_size=13))
def test_odometry_encoder_and_decoder_match_rclpy(ns, frame, child, v):
    enc = fastcdr.encode_odometry(ns, frame, child, v[0:3], v[3:7], v[7:10], v[10:13])
    msg = deserialize_message(enc, Odometry)
    p, o = msg.pose.pose.position, msg.pose.pose.orientation
    lin, ang = msg.twist.twist.linear, msg.twist.twist.angular
    assert ns_of(msg.header.stamp) == ns
    assert (msg.header.frame_id, msg.child_frame_id) == (frame, child)
    assert same_floats([p.x, p.y, p.z, o.x, o.y, o.z, o.w, lin.x, lin.y, lin.z,
                        ang.x, ang.y, ang.z], v)
    assert not any(msg.pose.covariance) and not any(msg.twist.covariance)
    assert enc == canonical(enc, 'nav_msgs/msg/Odometry')
    msg.pose.covariance[7] = 3.5   # skipped by the decoder, but must be there
    dec = fastcdr.decode_odometry(bytes(serialize_message(msg)))
    p, o = dec.pose.pose.position, dec.pose.pose.orientation
    lin, ang = dec.twist.twist.linear, dec.twist.twist.angular
    assert (ns_of(dec.header.stamp), dec.header.frame_id, dec.child_frame_id) == (ns, frame,
                                                                                  child)
    assert same_floats([p.x, p.y, p.z, o.x, o.y, o.z, o.w, lin.x, lin.y, lin.z,
                        ang.x, ang.y, ang.z], v)


STATUSES = st.lists(st.tuples(st.integers(0, 255), TEXT, TEXT, TEXT,
                              st.lists(st.tuples(TEXT, TEXT), max_size=5)), max_size=4)


@SETTINGS
@given(NS, STATUSES, TEXT)
def test_diagnostic_array_encoder_and_decoder_match_rclpy(ns, statuses, frame_id):
    enc = fastcdr.encode_diagnostic_array(ns, statuses, frame_id)
    msg = deserialize_message(enc, DiagnosticArray)
    assert ns_of(msg.header.stamp) == ns and msg.header.frame_id == frame_id
    got = [(s.level[0], s.name, s.message, s.hardware_id, [(kv.key, kv.value) for kv in s.values])
           for s in msg.status]
    assert got == [(lv, n, m, h, list(kv)) for lv, n, m, h, kv in statuses]
    assert enc == canonical(enc, 'diagnostic_msgs/msg/DiagnosticArray')
    dec = fastcdr.decode_diagnostic_array(bytes(serialize_message(msg)))
    assert ns_of(dec.header.stamp) == ns and dec.header.frame_id == frame_id
    assert [(s.level, s.name, s.message, s.hardware_id,
             [(kv.key, kv.value) for kv in s.values]) for s in dec.status] == \
        [(bytes((lv,)), n, m, h, list(kv)) for lv, n, m, h, kv in statuses]


def test_level_as_bytes_and_clock():
    enc = fastcdr.encode_diagnostic_array(7, [(DiagnosticStatus.WARN, 'a', 'b', 'c', [])])
    assert deserialize_message(enc, DiagnosticArray).status[0].level == DiagnosticStatus.WARN
    clock = deserialize_message(fastcdr.encode_clock(3_000_000_007), Clock)
    assert (clock.clock.sec, clock.clock.nanosec) == (3, 7)
    ref = Clock(clock=Time(sec=12, nanosec=34))
    assert ns_of(fastcdr.decode_clock(bytes(serialize_message(ref))).clock) == 12_000_000_034


def test_lockstep_messages_as_the_nodes_send_them():
    """The simulator's contacts and the controller's command: names cached, empty arrays."""
    for names in (JOINT_NAMES, CONTACT_POINT_NAMES):
        for _ in range(2):  # the second call takes the cached name block
            enc = fastcdr.encode_joint_state(1_500_000, names, effort=[1.0] * len(names))
            ref = fill_joint_state(JointState(), 1_500_000, names, effort=[1.0] * len(names))
            assert canonical(bytes(serialize_message(ref)), 'sensor_msgs/msg/JointState') == enc
            assert fastcdr.leading_stamp_ns(enc) == 1_500_000


def test_decoded_objects_feed_the_conversions():
    from biped_common import conversions as cv
    enc = fastcdr.encode_joint_state(0, list(reversed(JOINT_NAMES)), [1, 2, 3, 4, 5, 6],
                                     [0] * 6, [0] * 6)
    pos, _, _ = cv.joint_state_arrays(fastcdr.decode_joint_state(enc), JOINT_NAMES)
    assert pos.tolist() == [6.0, 5.0, 4.0, 3.0, 2.0, 1.0]
    arr = DiagnosticArray()
    set_stamp(arr.header.stamp, 5)
    arr.status = [DiagnosticStatus(name='left_leg', message='swing',
                                   values=[KeyValue(key='contact', value='false')]),
                  DiagnosticStatus(name='right_leg', message='single_support')]
    dec = fastcdr.decode_diagnostic_array(bytes(serialize_message(arr)))
    assert cv.gait_phases(dec) == {'left': 'swing', 'right': 'single_support'}
    assert cv.gait_phase_from_msg(dec)['left']['contact'] is False


# ----------------------------------------------------------------------------- bad bytes
HDR = fastcdr.HEADER
DECODERS = sorted(fastcdr.DECODERS.items())


def check_result(typename: str, msg) -> None:
    """A decoded message is well formed: the field types a real message would have."""
    stamp = msg.clock if typename.endswith('Clock') else msg.header.stamp
    assert -2 ** 31 <= stamp.sec < 2 ** 31 and 0 <= stamp.nanosec < 2 ** 32
    if typename.endswith('JointState'):
        assert all(isinstance(n, str) for n in msg.name)
        for arr in (msg.position, msg.velocity, msg.effort):
            assert all(isinstance(x, float) for x in arr)
    elif typename.endswith('DiagnosticArray'):
        for s in msg.status:
            assert isinstance(s.level, bytes) and len(s.level) == 1
            assert all(isinstance(kv.key, str) and isinstance(kv.value, str) for kv in s.values)
    elif typename.endswith('Odometry'):
        assert isinstance(msg.pose.pose.orientation.w, float)
    elif typename.endswith('WrenchStamped'):
        assert isinstance(msg.wrench.torque.z, float)


def decoded_or_clear(typename: str, decode, data) -> object | None:
    try:
        msg = decode(data)
    except Exception as exc:  # noqa: BLE001 -- the property: only a clear MessageError
        assert isinstance(exc, fastcdr.CdrError) and isinstance(exc, MessageError), type(exc)
        assert isinstance(exc, ValueError) and str(exc).strip()
        return None
    check_result(typename, msg)
    return msg


@SETTINGS
@given(st.sampled_from(DECODERS), st.one_of(st.binary(max_size=400),
                                            st.binary(max_size=60).map(lambda b: HDR + b)))
@example(DECODERS[0], b'')
@example(DECODERS[0], b'\x00\x00\x00\x00' + bytes(40))              # big endian
@example(DECODERS[0], b'\x00\x01\x00\x00' + bytes(12) + b'\xff' * 4)  # huge name count
def test_arbitrary_bytes_decode_or_raise_cdr_error(decoder, data):
    typename, decode = decoder
    decoded_or_clear(typename, decode, data)


def valid_messages() -> dict[str, bytes]:
    return {
        'sensor_msgs/msg/JointState': fastcdr.encode_joint_state(
            1_000_000, JOINT_NAMES, [0.1] * 6, [0.2] * 6, [0.3] * 6),
        'geometry_msgs/msg/WrenchStamped': fastcdr.encode_wrench_stamped(
            5, 'l_sole', (1.0, 0.0, 80.0), (0.0, -0.5, 0.0)),
        'nav_msgs/msg/Odometry': fastcdr.encode_odometry(
            5, 'odom', 'base_link', (0.1, 0.0, 0.58), (0.0, 0.1, 0.0, 0.99), (0.3, 0, 0),
            (0, 0.1, 0)),
        'diagnostic_msgs/msg/DiagnosticArray': fastcdr.encode_diagnostic_array(
            5, [(0, 'left_leg', 'swing', 'left_foot_force', [('contact', 'false')]),
                (0, 'right_leg', 'single_support', 'right_foot_force', [])]),
        'rosgraph_msgs/msg/Clock': fastcdr.encode_clock(5),
    }


@pytest.mark.parametrize('typename', sorted(fastcdr.DECODERS))
def test_every_truncation_is_a_cdr_error(typename):
    data = valid_messages()[typename]
    decode = fastcdr.DECODERS[typename]
    decode(data)
    for n in range(len(data)):
        with pytest.raises(fastcdr.CdrError, match='undecodable'):
            decode(data[:n])
    decode(data + b'\x00' * 8)   # trailing bytes (rclpy leaves some) are ignored


@SETTINGS
@given(st.sampled_from(sorted(fastcdr.DECODERS)), st.data())
def test_corrupted_messages_decode_or_raise_cdr_error(typename, data):
    raw = bytearray(valid_messages()[typename])
    for _ in range(data.draw(st.integers(1, 4))):
        raw[data.draw(st.integers(0, len(raw) - 1))] = data.draw(st.integers(0, 255))
    cut = data.draw(st.integers(0, len(raw)))
    msg = decoded_or_clear(typename, fastcdr.DECODERS[typename], bytes(raw[:cut]))
    if msg is not None and typename.endswith('JointState'):
        # what the nodes then do with it: the conversions take or reject it clearly
        from biped_common import conversions as cv
        try:
            cv.joint_state_arrays(msg, JOINT_NAMES)
        except ValueError as exc:
            assert str(exc)


def test_specific_malformations_are_explained():
    js = valid_messages()['sensor_msgs/msg/JointState']
    with pytest.raises(MessageError, match='not little-endian'):
        fastcdr.decode_joint_state(b'\x00\x00' + js[2:])
    with pytest.raises(MessageError, match='expected CDR bytes'):
        fastcdr.decode_joint_state(None)
    bad_utf8 = HDR + bytes(8) + struct.pack('<I', 3) + b'\xff\xfe\x00'
    with pytest.raises(MessageError, match='not UTF-8'):
        fastcdr.decode_wrench_stamped(bad_utf8 + bytes(56))
    no_nul = HDR + bytes(8) + struct.pack('<I', 2) + b'ab'
    with pytest.raises(MessageError, match='not NUL-terminated'):
        fastcdr.decode_wrench_stamped(no_nul + bytes(56))
    with pytest.raises(MessageError, match='count 4294967295 exceeds'):
        fastcdr.decode_joint_state(HDR + bytes(8) + struct.pack('<I', 1) + bytes(4)
                                   + b'\xff' * 4)
    with pytest.raises(MessageError, match='no stamp'):
        fastcdr.leading_stamp_ns(HDR + bytes(7))
    assert fastcdr.leading_stamp_ns(js[:12]) == 1_000_000
    assert math.isnan(fastcdr.decode_wrench_stamped(fastcdr.encode_wrench_stamped(
        0, '', (math.nan, 0, 0), (0, 0, 0))).wrench.force.x)


def test_joint_state_names_seen_before_decode_like_new_ones():
    """The names-block shortcut (same bytes at the same alignment) must give what a full
    decode gives, for topics alternating in one process and frame ids shifting the padding."""
    sets = [list(JOINT_NAMES), ['l_heel', 'l_toe', 'r_heel', 'r_toe'], ['a', 'bb', 'ccc']]
    for rnd in range(3):
        for frame in ('', 'x', 'yy', 'zzz', 'base_link'):
            for names in sets:
                n = len(names)
                msg = JointState(name=names, position=[0.5 * rnd] * n, velocity=[], effort=[])
                msg.header.frame_id = frame
                got = fastcdr.decode_joint_state(serialize_message(msg))
                assert got.name == names and got.header.frame_id == frame
                assert got.position == [0.5 * rnd] * n and got.velocity == []
                got.name.append('mutated')   # a caller's list is its own


def test_light_messages_are_what_the_decoders_return():
    """fastcdr.make_* (the intra-process message form) == decode(encode(same arguments))."""
    cases = [
        ('joint_state', (7_000_123, list(JOINT_NAMES), [0.1, -2.5, 3, 0.0, 1e-300, 7.0],
                         [1.0] * 6, [math.pi] * 6)),
        ('joint_state', (5, ['a'], (), (), [2.0], 'frame')),
        ('wrench_stamped', (1_500_000_000, 'l_sole', (1.5, 0.0, -80.25), (0.0, 3, 0.0))),
        ('odometry', (2_000_000_001, 'odom', 'base_link', (0.1, 0.0, 0.8),
                      (0.0, 0.05, 0.0, 0.99875), (0.3, 0.0, -0.01), (0.0, 0.2, 0.0))),
        ('diagnostic_array', (3, [(b'\x00', 'left_leg', 'swing', 'left_foot_force',
                                   (('contact', 'false'), ('load_n', '0.0'))),
                                  (2, 'right_leg', 'single_support', 'right_foot_force', ())],
                              'f')),
    ]
    for kind, args in cases:
        made = getattr(fastcdr, f'make_{kind}')(*args)
        decoded = getattr(fastcdr, f'decode_{kind}')(getattr(fastcdr, f'encode_{kind}')(*args))
        assert made == decoded, kind
    pos = [1.0, 2.0]
    made = fastcdr.make_joint_state(1, ['a', 'b'], pos)
    assert made.position == pos and made.position is not pos   # never the caller's list
