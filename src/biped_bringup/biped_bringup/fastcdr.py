"""Fast CDR decoding / encoding of the lockstep messages with ``struct`` (pure: no rclpy).

Why: rclpy turns every received message into Python message objects whose setters check each
element; measured here (rclpy 7.1.6), ``deserialize_message`` costs 102 us for a
nav_msgs/Odometry (two float64[36] covariances), 41 us for a WrenchStamped, 22 us for a
JointState -- about 230 us of the controller's inputs per 1 ms tick, more than its control law.
A subscription created with ``raw=True`` hands over the serialized bytes instead; the decoders
below read only the fields the nodes use, into light objects with the same attribute names as
the messages (``msg.header.stamp.sec``, ``msg.pose.pose.position.x``, ``msg.status[0].values``),
so the duck-typed readers of :mod:`biped_common.conversions` work on them unchanged. The encoders
write complete messages for ``Publisher.publish(bytes)``.

Format: ROS 2 CDR = XCDR1 little endian: a 4-byte encapsulation header ``00 01 00 00``, then
every primitive aligned to its size relative to the end of that header; strings are
``uint32 length (with the NUL) + bytes + NUL``; sequences ``uint32 count + elements``.
Padding is written as zeros (Fast CDR leaves it uninitialised, so compare canonical bytes).
This module is proposed for ``biped_common/cdr.py`` (issue 6); tests compare it with
``rclpy.serialization`` field by field.
"""

from __future__ import annotations

import struct
from types import SimpleNamespace as _NS
from typing import Sequence

HEADER = b'\x00\x01\x00\x00'
_U32 = struct.Struct('<I')
_TIME = struct.Struct('<iI')
_D3 = struct.Struct('<3d')
_D4 = struct.Struct('<4d')
_D6 = struct.Struct('<6d')
_ZERO36 = bytes(36 * 8)


class CdrError(ValueError):
    """Bytes that are not the expected CDR message."""


# ----------------------------------------------------------------------------- decoding
class _Reader:
    __slots__ = ('buf', 'pos')

    def __init__(self, data: bytes) -> None:
        if len(data) < 4 or data[1] != 1:
            raise CdrError('not little-endian CDR (encapsulation header)')
        self.buf = memoryview(data)[4:]
        self.pos = 0

    def align(self, n: int) -> None:
        self.pos += (-self.pos) % n

    def u32(self) -> int:
        self.align(4)
        (v,) = _U32.unpack_from(self.buf, self.pos)
        self.pos += 4
        return v

    def time(self) -> _NS:
        self.align(4)
        sec, nanosec = _TIME.unpack_from(self.buf, self.pos)
        self.pos += 8
        return _NS(sec=sec, nanosec=nanosec)

    def string(self) -> str:
        n = self.u32()
        s = bytes(self.buf[self.pos:self.pos + n - 1]).decode() if n else ''
        self.pos += n
        return s

    def doubles(self, fmt: struct.Struct) -> tuple[float, ...]:
        self.align(8)
        v = fmt.unpack_from(self.buf, self.pos)
        self.pos += fmt.size
        return v

    def double_seq(self) -> list[float]:
        n = self.u32()
        if n == 0:
            return []
        self.align(8)
        v = struct.unpack_from(f'<{n}d', self.buf, self.pos)
        self.pos += 8 * n
        return list(v)

    def header(self) -> _NS:
        stamp = self.time()
        return _NS(stamp=stamp, frame_id=self.string())


def decode_joint_state(data: bytes) -> _NS:
    """sensor_msgs/JointState -> object with header, name, position, velocity, effort."""
    r = _Reader(data)
    header = r.header()
    names = [r.string() for _ in range(r.u32())]
    return _NS(header=header, name=names, position=r.double_seq(), velocity=r.double_seq(),
               effort=r.double_seq())


def decode_wrench_stamped(data: bytes) -> _NS:
    """geometry_msgs/WrenchStamped -> object with header, wrench.force/torque x, y, z."""
    r = _Reader(data)
    header = r.header()
    f = r.doubles(_D3)
    t = r.doubles(_D3)
    return _NS(header=header, wrench=_NS(force=_NS(x=f[0], y=f[1], z=f[2]),
                                         torque=_NS(x=t[0], y=t[1], z=t[2])))


def decode_odometry(data: bytes) -> _NS:
    """nav_msgs/Odometry -> object with header, child_frame_id, pose.pose, twist.twist
    (covariances skipped)."""
    r = _Reader(data)
    header = r.header()
    child = r.string()
    p = r.doubles(_D3)
    o = r.doubles(_D4)
    r.pos += 36 * 8
    lin = r.doubles(_D3)
    ang = r.doubles(_D3)
    pose = _NS(position=_NS(x=p[0], y=p[1], z=p[2]),
               orientation=_NS(x=o[0], y=o[1], z=o[2], w=o[3]))
    twist = _NS(linear=_NS(x=lin[0], y=lin[1], z=lin[2]),
                angular=_NS(x=ang[0], y=ang[1], z=ang[2]))
    return _NS(header=header, child_frame_id=child, pose=_NS(pose=pose),
               twist=_NS(twist=twist))


def decode_diagnostic_array(data: bytes) -> _NS:
    """diagnostic_msgs/DiagnosticArray -> object with header and status[] (level, name,
    message, hardware_id, values[] with key, value)."""
    r = _Reader(data)
    header = r.header()
    statuses = []
    for _ in range(r.u32()):
        level = bytes(r.buf[r.pos:r.pos + 1])
        r.pos += 1
        name, message, hw = r.string(), r.string(), r.string()
        values = [_NS(key=r.string(), value=r.string()) for _ in range(r.u32())]
        statuses.append(_NS(level=level, name=name, message=message, hardware_id=hw,
                            values=values))
    return _NS(header=header, status=statuses)


#: message type name -> decoder
DECODERS = {
    'sensor_msgs/msg/JointState': decode_joint_state,
    'geometry_msgs/msg/WrenchStamped': decode_wrench_stamped,
    'nav_msgs/msg/Odometry': decode_odometry,
    'diagnostic_msgs/msg/DiagnosticArray': decode_diagnostic_array,
}


# ----------------------------------------------------------------------------- encoding
class _Writer:
    __slots__ = ('parts', 'pos')

    def __init__(self) -> None:
        self.parts: list[bytes] = [HEADER]
        self.pos = 0

    def align(self, n: int) -> None:
        pad = (-self.pos) % n
        if pad:
            self.parts.append(bytes(pad))
            self.pos += pad

    def raw(self, b: bytes) -> None:
        self.parts.append(b)
        self.pos += len(b)

    def u32(self, v: int) -> None:
        self.align(4)
        self.raw(_U32.pack(v))

    def time_ns(self, ns: int) -> None:
        self.align(4)
        self.raw(_TIME.pack(*divmod(int(ns), 1_000_000_000)))

    def string(self, s: str) -> None:
        b = s.encode() + b'\x00'
        self.u32(len(b))
        self.raw(b)

    def doubles(self, fmt: struct.Struct, values: Sequence[float]) -> None:
        self.align(8)
        self.raw(fmt.pack(*values))

    def double_seq(self, values: Sequence[float]) -> None:
        n = len(values)
        self.u32(n)
        if n:
            self.align(8)
            self.raw(struct.pack(f'<{n}d', *values))

    def getvalue(self) -> bytes:
        return b''.join(self.parts)


def encode_clock(ns: int) -> bytes:
    """rosgraph_msgs/Clock."""
    w = _Writer()
    w.time_ns(ns)
    return w.getvalue()


def encode_joint_state(ns: int, names: Sequence[str], position: Sequence[float] = (),
                       velocity: Sequence[float] = (), effort: Sequence[float] = (),
                       frame_id: str = '') -> bytes:
    """sensor_msgs/JointState."""
    w = _Writer()
    w.time_ns(ns)
    w.string(frame_id)
    w.u32(len(names))
    for n in names:
        w.string(n)
    for seq in (position, velocity, effort):
        w.double_seq([float(x) for x in seq])
    return w.getvalue()


def encode_wrench_stamped(ns: int, frame_id: str, force: Sequence[float],
                          torque: Sequence[float]) -> bytes:
    """geometry_msgs/WrenchStamped."""
    w = _Writer()
    w.time_ns(ns)
    w.string(frame_id)
    w.doubles(_D6, [*force, *torque])
    return w.getvalue()


def encode_odometry(ns: int, frame_id: str, child_frame_id: str, position: Sequence[float],
                    orientation: Sequence[float], linear: Sequence[float],
                    angular: Sequence[float]) -> bytes:
    """nav_msgs/Odometry with zero covariances."""
    w = _Writer()
    w.time_ns(ns)
    w.string(frame_id)
    w.string(child_frame_id)
    w.doubles(_D3, position)
    w.doubles(_D4, orientation)
    w.raw(_ZERO36)
    w.doubles(_D6, [*linear, *angular])
    w.raw(_ZERO36)
    return w.getvalue()
