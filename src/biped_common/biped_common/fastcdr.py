"""Fast CDR decoding / encoding of the lockstep messages with ``struct`` (pure: no rclpy).

Why: rclpy turns every received message into Python message objects whose setters check each
element, and every published one back; measured (rclpy 7.1.6) ``deserialize_message`` costs
~100 us for a nav_msgs/Odometry (two float64[36] covariances), ~45 us for a WrenchStamped, ~25 us
for a JointState, and serializing the two-status /gait_phase DiagnosticArray ~70 us -- more, per
1 ms tick, than the control law. The nodes therefore subscribe to their hot-path topics with
``raw=True`` (the callback gets the serialized bytes), decode them here, and publish bytes
written here (``Publisher.publish(bytes)``); node parameter ``fast_cdr: false`` switches back to
rclpy messages (docs/performance.md).

Against rosbags' serde (``Typestore.deserialize_cdr`` / ``serialize_cdr``, Stores.ROS2_JAZZY,
already a dependency), on the messages of one tick (JointState x2, WrenchStamped x2, Odometry,
the /gait_phase DiagnosticArray), CPU time: decoding 61 us here against 83 us, encoding 34 us
against 81 us (rosbags' message objects built from the same values) -- ~70 us per 1 ms tick,
7 % of the control period, so this module stays (benchmarks/bench_messages.py,
benchmarks/RESULTS_messages.md).

Decoders return light objects with the attribute names of the messages (``msg.header.stamp.sec``,
``msg.pose.pose.position.x``, ``msg.status[0].values[0].key``), so the duck-typed readers of
:mod:`biped_common.conversions` work on them unchanged. Values are exact: every float64 is
``struct``-unpacked from its 8 bytes (bit-identical, NaN payloads and -0.0 included); nothing is
validated beyond the wire format -- that is the readers' job, as for rclpy messages. Bytes that
are not a well-formed little-endian CDR message of the type (truncated, a count or string length
running past the end, a string without its NUL, invalid UTF-8, big-endian or XCDR2
encapsulation) raise :class:`CdrError`, a :class:`biped_common.conversions.MessageError`, which
the node callbacks count and log as bad input like any other unreadable message. Bytes after the
message are ignored (rclpy's own serialization leaves some).

Format: ROS 2 CDR = XCDR1 little endian: a 4-byte encapsulation header ``00 01 00 00``, then
every primitive aligned to its size relative to the end of that header; strings are
``uint32 length (with the NUL) + bytes + NUL``; sequences ``uint32 count + elements`` (an empty
sequence is not followed by alignment). Encoders write the padding as zeros (Fast CDR leaves it
uninitialised, so compare messages as canonical bytes, see tests/system/test_determinism.py).
``tests/unit/test_fastcdr.py`` checks every encoder and decoder against ``rclpy.serialization``.
"""

from __future__ import annotations

import struct
from types import SimpleNamespace as _NS
from typing import Any, Callable, Sequence

from biped_common.conversions import MessageError

HEADER = b'\x00\x01\x00\x00'
_U32 = struct.Struct('<I')
_TIME = struct.Struct('<iI')
_D3 = struct.Struct('<3d')
_D4 = struct.Struct('<4d')
_D6 = struct.Struct('<6d')
_ZERO36 = bytes(36 * 8)
_NS_PER_S = 1_000_000_000
#: smallest wire size of one element: a string (length), a DiagnosticStatus (level, 3 string
#: lengths, values count), a KeyValue (2 string lengths) -- bounds a count before looping
_MIN_STRING, _MIN_STATUS, _MIN_KEY_VALUE = 4, 20, 8


class CdrError(MessageError):
    """Bytes that are not a well-formed CDR message of the expected type (a MessageError)."""


# ----------------------------------------------------------------------------- decoding
class _Reader:
    __slots__ = ('buf', 'pos', 'end')

    def __init__(self, data: bytes) -> None:
        try:
            view = memoryview(data)
        except TypeError:
            raise CdrError(f'expected CDR bytes, got {type(data).__name__}') from None
        if len(view) < 4 or view[0] != 0 or view[1] != 1:
            raise CdrError(f'not little-endian XCDR1 (encapsulation {bytes(view[:4]).hex()!r})')
        self.buf = view[4:]
        self.pos = 0
        self.end = len(self.buf)

    def need(self, n: int, what: str) -> None:
        if self.pos + n > self.end:
            self.short(n, what)

    def short(self, n: int, what: str) -> None:
        raise CdrError(f'truncated: {what} needs {n} bytes at offset {self.pos}, '
                       f'{max(self.end - self.pos, 0)} left')

    def align(self, n: int) -> None:
        self.pos += (-self.pos) % n

    def u32(self) -> int:
        self.pos += (-self.pos) % 4
        pos = self.pos
        if pos + 4 > self.end:
            self.short(4, 'uint32')
        self.pos = pos + 4
        return _U32.unpack_from(self.buf, pos)[0]

    def count(self, min_size: int, what: str) -> int:
        """A sequence length that the remaining bytes can hold (``min_size`` per element)."""
        n = self.u32()
        if n * min_size > self.end - self.pos:
            raise CdrError(f'{what}: count {n} exceeds the {self.end - self.pos} bytes left')
        return n

    def time(self) -> _NS:
        self.align(4)
        self.need(8, 'time')
        sec, nanosec = _TIME.unpack_from(self.buf, self.pos)
        self.pos += 8
        return _NS(sec=sec, nanosec=nanosec)

    def string(self) -> str:
        pos = self.pos   # u32() inlined: a DiagnosticArray holds some 30 strings
        pos += (-pos) % 4
        if pos + 4 > self.end:
            self.short(4, 'uint32')
        n = _U32.unpack_from(self.buf, pos)[0]
        pos += 4
        self.pos = pos
        if n == 0:  # not what Fast CDR writes for '' (length 1), but unambiguous
            return ''
        end = pos + n - 1
        if end >= self.end:
            self.short(n, 'string')
        buf = self.buf
        if buf[end]:
            raise CdrError(f'string at offset {pos - 4} is not NUL-terminated')
        try:
            s = str(buf[pos:end], 'utf-8')
        except UnicodeDecodeError as exc:
            raise CdrError(f'string at offset {pos - 4} is not UTF-8 ({exc.reason})') from None
        self.pos = end + 1
        return s

    def octet(self) -> bytes:
        self.need(1, 'octet')
        v = bytes(self.buf[self.pos:self.pos + 1])
        self.pos += 1
        return v

    def doubles(self, fmt: struct.Struct) -> tuple[float, ...]:
        self.align(8)
        self.need(fmt.size, 'float64 array')
        v = fmt.unpack_from(self.buf, self.pos)
        self.pos += fmt.size
        return v

    def skip_doubles(self, n: int) -> None:
        self.align(8)
        self.need(8 * n, 'float64 array')
        self.pos += 8 * n

    def double_seq(self) -> list[float]:
        n = self.u32()
        if n == 0:
            return []
        self.align(8)
        self.need(8 * n, f'float64[{n}]')
        v = struct.unpack_from(f'<{n}d', self.buf, self.pos)
        self.pos += 8 * n
        return list(v)

    def header(self) -> _NS:
        stamp = self.time()
        return _NS(stamp=stamp, frame_id=self.string())


def _decoder(typename: str) -> Callable[[Callable[[_Reader], Any]], Callable[[bytes], Any]]:
    """Turn ``read(reader)`` into ``decode(data)`` raising only :class:`CdrError`."""
    def wrap(read: Callable[[_Reader], Any]) -> Callable[[bytes], Any]:
        def decode(data: bytes) -> Any:
            try:
                return read(_Reader(data))
            except CdrError as exc:
                raise CdrError(f'undecodable {typename} ({_size(data)}): {exc}') from None
            except (struct.error, IndexError) as exc:  # defensive: need() checks first
                raise CdrError(f'undecodable {typename} ({_size(data)}): {exc}') from None
        decode.__name__ = read.__name__
        decode.__qualname__ = read.__qualname__
        decode.__doc__ = read.__doc__
        return decode
    return wrap


def _size(data: Any) -> str:
    try:
        return f'{len(data)} bytes'
    except TypeError:
        return type(data).__name__


#: JointState start offset of the names block % 8 -> [(its bytes, the names)], newest first
_JOINT_NAMES_SEEN: dict[int, list[tuple[bytes, tuple[str, ...]]]] = {}
_NAMES_SEEN_MAX = 4


@_decoder('sensor_msgs/msg/JointState')
def decode_joint_state(r: _Reader) -> _NS:
    """sensor_msgs/JointState bytes -> object with header, name, position, velocity, effort
    (lists). CdrError if the bytes are not one."""
    header = r.header()
    start = r.pos
    # A topic's names never change: a names block seen before (same bytes at the same start
    # offset modulo 8, which fixes the padding inside it) gives the names without decoding.
    seen = _JOINT_NAMES_SEEN.setdefault(start % 8, [])
    buf = r.buf
    for block, known in seen:
        if buf[start:start + len(block)] == block:
            r.pos = start + len(block)
            names = list(known)
            break
    else:
        names = [r.string() for _ in range(r.count(_MIN_STRING, 'name'))]
        seen.insert(0, (bytes(buf[start:r.pos]), tuple(names)))
        del seen[_NAMES_SEEN_MAX:]
    return _NS(header=header, name=names, position=r.double_seq(), velocity=r.double_seq(),
               effort=r.double_seq())


@_decoder('geometry_msgs/msg/WrenchStamped')
def decode_wrench_stamped(r: _Reader) -> _NS:
    """geometry_msgs/WrenchStamped bytes -> object with header, wrench.force/torque x, y, z."""
    header = r.header()
    f = r.doubles(_D3)
    t = r.doubles(_D3)
    return _NS(header=header, wrench=_NS(force=_NS(x=f[0], y=f[1], z=f[2]),
                                         torque=_NS(x=t[0], y=t[1], z=t[2])))


@_decoder('nav_msgs/msg/Odometry')
def decode_odometry(r: _Reader) -> _NS:
    """nav_msgs/Odometry bytes -> object with header, child_frame_id, pose.pose, twist.twist
    (the covariances are checked for presence and skipped)."""
    header = r.header()
    child = r.string()
    p = r.doubles(_D3)
    o = r.doubles(_D4)
    r.skip_doubles(36)
    lin = r.doubles(_D3)
    ang = r.doubles(_D3)
    r.skip_doubles(36)
    pose = _NS(position=_NS(x=p[0], y=p[1], z=p[2]),
               orientation=_NS(x=o[0], y=o[1], z=o[2], w=o[3]))
    twist = _NS(linear=_NS(x=lin[0], y=lin[1], z=lin[2]),
                angular=_NS(x=ang[0], y=ang[1], z=ang[2]))
    return _NS(header=header, child_frame_id=child, pose=_NS(pose=pose),
               twist=_NS(twist=twist))


@_decoder('diagnostic_msgs/msg/DiagnosticArray')
def decode_diagnostic_array(r: _Reader) -> _NS:
    """diagnostic_msgs/DiagnosticArray bytes -> object with header and status[] (level as a
    1-byte ``bytes`` like rclpy's, name, message, hardware_id, values[] with key, value)."""
    header = r.header()
    statuses = []
    for _ in range(r.count(_MIN_STATUS, 'status')):
        level = r.octet()
        name, message, hw = r.string(), r.string(), r.string()
        values = [_NS(key=r.string(), value=r.string())
                  for _ in range(r.count(_MIN_KEY_VALUE, 'values'))]
        statuses.append(_NS(level=level, name=name, message=message, hardware_id=hw,
                            values=values))
    return _NS(header=header, status=statuses)


@_decoder('rosgraph_msgs/msg/Clock')
def decode_clock(r: _Reader) -> _NS:
    """rosgraph_msgs/Clock bytes -> object with clock.sec, clock.nanosec."""
    return _NS(clock=r.time())


def leading_stamp_ns(data: bytes) -> int:
    """The stamp [ns] every message here starts with (header.stamp, Clock.clock), read without
    decoding the rest: an undecodable message can still be matched to its step. CdrError if
    not even that is there."""
    try:
        r = _Reader(data)
        t = r.time()
    except CdrError as exc:
        raise CdrError(f'no stamp ({_size(data)}): {exc}') from None
    return t.sec * _NS_PER_S + t.nanosec


#: message type name -> decoder
DECODERS: dict[str, Callable[[bytes], Any]] = {
    'sensor_msgs/msg/JointState': decode_joint_state,
    'geometry_msgs/msg/WrenchStamped': decode_wrench_stamped,
    'nav_msgs/msg/Odometry': decode_odometry,
    'diagnostic_msgs/msg/DiagnosticArray': decode_diagnostic_array,
    'rosgraph_msgs/msg/Clock': decode_clock,
}


# ----------------------------------------------------------------------------- encoding
_PAD = bytes(8)


class _Writer(bytearray):
    """The message being written, encapsulation header included (offsets count after it)."""

    __slots__ = ()

    def __init__(self) -> None:
        super().__init__(HEADER)

    def align(self, n: int) -> None:
        pad = (4 - len(self)) % n
        if pad:
            self += _PAD[:pad]

    def u32(self, v: int) -> None:
        pad = -len(self) % 4
        if pad:
            self += _PAD[:pad]
        self += _U32.pack(v)

    def time_ns(self, ns: int) -> None:
        self.align(4)
        self += _TIME.pack(*divmod(int(ns), _NS_PER_S))

    def string(self, s: str) -> None:
        b = s.encode()
        self.u32(len(b) + 1)
        self += b
        self.append(0)

    def doubles(self, fmt: struct.Struct, values: Sequence[float]) -> None:
        self.align(8)
        self += fmt.pack(*values)

    def double_seq(self, values: Sequence[float]) -> None:
        n = len(values)
        self.u32(n)
        if n:
            self.align(8)
            self += struct.pack(f'<{n}d', *values)


_PREFIX_CACHE: dict[tuple[str, tuple[str, ...]], bytes] = {}


def _joint_state_prefix(frame_id: str, names: Sequence[str]) -> bytes:
    """The bytes of a JointState between the stamp and the first array (frame_id, names); the
    same for every message of a publisher, so cached."""
    key = (frame_id, tuple(names))
    hit = _PREFIX_CACHE.get(key)
    if hit is None:
        w = _Writer()
        w.time_ns(0)
        w.string(frame_id)
        w.u32(len(key[1]))
        for n in key[1]:
            w.string(n)
        hit = bytes(w[12:])
        if len(_PREFIX_CACHE) < 64:
            _PREFIX_CACHE[key] = hit
    return hit


def encode_clock(ns: int) -> bytes:
    """rosgraph_msgs/Clock at ``ns`` [ns]."""
    return HEADER + _TIME.pack(*divmod(int(ns), _NS_PER_S))


def encode_joint_state(ns: int, names: Sequence[str], position: Sequence[float] = (),
                       velocity: Sequence[float] = (), effort: Sequence[float] = (),
                       frame_id: str = '') -> bytes:
    """sensor_msgs/JointState stamped ``ns`` [ns]; the arrays as given (floats)."""
    w = _Writer()
    w.time_ns(ns)
    w += _joint_state_prefix(frame_id, names)
    w.double_seq(position)
    w.double_seq(velocity)
    w.double_seq(effort)
    return bytes(w)


def encode_wrench_stamped(ns: int, frame_id: str, force: Sequence[float],
                          torque: Sequence[float]) -> bytes:
    """geometry_msgs/WrenchStamped stamped ``ns`` [ns]."""
    w = _Writer()
    w.time_ns(ns)
    w.string(frame_id)
    w.doubles(_D6, [*force, *torque])
    return bytes(w)


def encode_odometry(ns: int, frame_id: str, child_frame_id: str, position: Sequence[float],
                    orientation: Sequence[float], linear: Sequence[float],
                    angular: Sequence[float]) -> bytes:
    """nav_msgs/Odometry stamped ``ns`` [ns] with zero covariances; orientation (x, y, z, w)."""
    w = _Writer()
    w.time_ns(ns)
    w.string(frame_id)
    w.string(child_frame_id)
    w.doubles(_D3, position)
    w.doubles(_D4, orientation)
    w += _ZERO36
    w.doubles(_D6, [*linear, *angular])
    w += _ZERO36
    return bytes(w)


#: one status of :func:`encode_diagnostic_array`: (level, name, message, hardware_id,
#: [(key, value), ...]); level an int 0..255 or a 1-byte ``bytes`` (DiagnosticStatus.OK is b'\0')
Status = tuple[Any, str, str, str, Sequence[tuple[str, str]]]


def encode_diagnostic_array(ns: int, statuses: Sequence[Status], frame_id: str = '') -> bytes:
    """diagnostic_msgs/DiagnosticArray stamped ``ns`` [ns]."""
    w = _Writer()
    w.time_ns(ns)
    w.string(frame_id)
    w.u32(len(statuses))
    for level, name, message, hardware_id, values in statuses:
        w += level if isinstance(level, bytes) else bytes((level,))
        w.string(name)
        w.string(message)
        w.string(hardware_id)
        w.u32(len(values))
        for key, value in values:
            w.string(key)
            w.string(value)
    return bytes(w)


# ----------------------------------------------------------------------------- light messages
# What the decoders above return, built directly from the values an encoder is given: the
# message form of intra-process delivery (biped_common.intra_ros), which, like rclcpp's, hands
# the subscriber a message instead of bytes to decode. ``make_x(*args) == decode_x(encode_x(
# *args))`` for every ``x`` (tests/unit/test_fastcdr.py); the lists are fresh, never the caller's.

def _header(ns: int, frame_id: str) -> _NS:
    sec, nanosec = divmod(int(ns), _NS_PER_S)
    return _NS(stamp=_NS(sec=sec, nanosec=nanosec), frame_id=frame_id)


def make_joint_state(ns: int, names: Sequence[str], position: Sequence[float] = (),
                     velocity: Sequence[float] = (), effort: Sequence[float] = (),
                     frame_id: str = '') -> _NS:
    """:func:`decode_joint_state` of :func:`encode_joint_state` with these arguments."""
    return _NS(header=_header(ns, frame_id), name=list(names),
               position=list(map(float, position)), velocity=list(map(float, velocity)),
               effort=list(map(float, effort)))


def make_wrench_stamped(ns: int, frame_id: str, force: Sequence[float],
                        torque: Sequence[float]) -> _NS:
    """:func:`decode_wrench_stamped` of :func:`encode_wrench_stamped` with these arguments."""
    fx, fy, fz = map(float, force)
    tx, ty, tz = map(float, torque)
    return _NS(header=_header(ns, frame_id), wrench=_NS(force=_NS(x=fx, y=fy, z=fz),
                                                        torque=_NS(x=tx, y=ty, z=tz)))


def make_odometry(ns: int, frame_id: str, child_frame_id: str, position: Sequence[float],
                  orientation: Sequence[float], linear: Sequence[float],
                  angular: Sequence[float]) -> _NS:
    """:func:`decode_odometry` of :func:`encode_odometry` with these arguments."""
    px, py, pz = map(float, position)
    ox, oy, oz, ow = map(float, orientation)
    lx, ly, lz = map(float, linear)
    ax, ay, az = map(float, angular)
    pose = _NS(position=_NS(x=px, y=py, z=pz), orientation=_NS(x=ox, y=oy, z=oz, w=ow))
    twist = _NS(linear=_NS(x=lx, y=ly, z=lz), angular=_NS(x=ax, y=ay, z=az))
    return _NS(header=_header(ns, frame_id), child_frame_id=child_frame_id,
               pose=_NS(pose=pose), twist=_NS(twist=twist))


def make_diagnostic_array(ns: int, statuses: Sequence[Status], frame_id: str = '') -> _NS:
    """:func:`decode_diagnostic_array` of :func:`encode_diagnostic_array` with these
    arguments."""
    return _NS(header=_header(ns, frame_id), status=[
        _NS(level=level if isinstance(level, bytes) else bytes((level,)), name=name,
            message=message, hardware_id=hardware_id,
            values=[_NS(key=k, value=v) for k, v in values])
        for level, name, message, hardware_id, values in statuses])
