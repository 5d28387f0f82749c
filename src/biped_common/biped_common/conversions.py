"""Message <-> numpy conversion for live (rclpy) and recorded (rosbags) messages alike.

Both libraries give messages the same field names, so every reader here is duck-typed and never
imports rclpy: the analysis of a bag and the live nodes share one code path. Writers fill a
message instance the caller created (``msg = JointState(); fill_joint_state(msg, ...)``), so the
module stays free of message-class imports too.

Planar conventions (docs/interfaces.md, REP 103): the base pitch ``theta`` is a right-handed
rotation about +y, i.e. the quaternion ``(x, y, z, w) = (0, sin(theta/2), 0, cos(theta/2))``;
the odometry twist is expressed in ``base_link``.
"""

from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np

from biped_common.topics import CONTACT_POINT_NAMES, LEG_STATUS_NAME

NS_PER_S = 1_000_000_000
_CONTACT_LIST = list(CONTACT_POINT_NAMES)
#: phase strings a /gait_phase status may carry (biped_gait_phase.detector.Phase values)
GAIT_PHASES = ('swing', 'weight_acceptance', 'single_support')


class MessageError(ValueError, KeyError):
    """A message that cannot be read: missing or duplicate names, wrong lengths, bad values.

    A ValueError with a one-line reason; it is also a KeyError so that callers written for the
    former ``KeyError`` of a missing name keep working.
    """

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0]) if self.args else ''


# ----------------------------------------------------------------------------- time stamps
def stamp_to_ns(stamp: Any) -> int:
    """builtin_interfaces/Time -> integer nanoseconds (exact; use it to pair stamps)."""
    return int(stamp.sec) * NS_PER_S + int(stamp.nanosec)


def checked_stamp_ns(stamp: Any) -> int:
    """:func:`stamp_to_ns` of an input's ``header.stamp``, MessageError unless it is a valid
    simulation time: ``nanosec`` in [0, 1e9) and not before t = 0 (rclpy's Time refuses a
    negative one, which took the node down)."""
    sec, nanosec = int(stamp.sec), int(stamp.nanosec)
    if not 0 <= nanosec < NS_PER_S:
        raise MessageError(f'header.stamp.nanosec = {nanosec} is not in [0, 1e9)')
    if sec < 0:
        raise MessageError(f'header.stamp.sec = {sec} is before t = 0')
    return sec * NS_PER_S + nanosec


def stamp_to_sec(stamp: Any) -> float:
    """builtin_interfaces/Time -> seconds (one correctly rounded division: 150 ms -> 0.15)."""
    return stamp_to_ns(stamp) / NS_PER_S


def set_stamp(stamp: Any, ns: int) -> None:
    """Write integer nanoseconds into a builtin_interfaces/Time (in place)."""
    sec, nanosec = divmod(int(ns), NS_PER_S)
    stamp.sec = sec
    stamp.nanosec = nanosec


def sec_to_ns(t: float) -> int:
    """Seconds -> nearest integer nanoseconds."""
    return int(round(t * NS_PER_S))


# ----------------------------------------------------------------------------- orientation
def pitch_to_quaternion(theta: float) -> tuple[float, float, float, float]:
    """Pitch about +y [rad] -> quaternion ``(x, y, z, w)``."""
    return (0.0, math.sin(0.5 * theta), 0.0, math.cos(0.5 * theta))


def quaternion_to_pitch(x: float, y: float, z: float, w: float) -> float:
    """Pitch about +y [rad] of a quaternion (exact for pure pitch; the y-Euler angle otherwise).

    Uses the full y-rotation angle ``2 atan2(y, w)`` for a pure pitch so that |theta| > pi/2 is
    recovered, falling back to the ZYX Euler pitch when x or z are not negligible.
    """
    if not all(math.isfinite(c) for c in (x, y, z, w)):
        return math.nan  # the Euler branch below would clamp a NaN to +-pi/2
    if abs(x) < 1e-12 and abs(z) < 1e-12:
        return math.atan2(math.sin(2.0 * math.atan2(y, w)), math.cos(2.0 * math.atan2(y, w)))
    s = 2.0 * (w * y - z * x)
    return math.asin(max(-1.0, min(1.0, s)))


def world_to_base_velocity(theta: float, vx: float, vz: float) -> tuple[float, float]:
    """World-frame planar velocity -> base_link frame (rotate by -theta about +y)."""
    c, s = math.cos(theta), math.sin(theta)
    return (c * vx - s * vz, s * vx + c * vz)


def base_to_world_velocity(theta: float, vx_b: float, vz_b: float) -> tuple[float, float]:
    """base_link-frame planar velocity -> world frame (rotate by theta about +y)."""
    c, s = math.cos(theta), math.sin(theta)
    return (c * vx_b + s * vz_b, -s * vx_b + c * vz_b)


# ----------------------------------------------------------------------------- readers
def name_index(names: Sequence[str], wanted: Sequence[str]) -> list[int]:
    """Indices of ``wanted`` in ``names``.

    Raises
    ------
    MessageError
        Naming the first wanted name that is missing, or a wanted name given twice (which of the
        two values is meant cannot be known).
    """
    lookup: dict[str, int] = {}
    twice = set()
    for i, n in enumerate(names):
        if n in lookup:
            twice.add(n)
        lookup[n] = i
    out = []
    for w in wanted:
        if w not in lookup:
            raise MessageError(f'name {w!r} not in message names {list(names)[:12]}')
        if w in twice:
            raise MessageError(f'name {w!r} appears more than once in the message names')
        out.append(lookup[w])
    return out


def _field_values(msg: Any, field_name: str, idx: list[int], n_names: int) -> np.ndarray:
    """``msg.<field_name>`` picked at ``idx``; NaN if empty; MessageError if the length or the
    values are wrong."""
    raw = getattr(msg, field_name)
    try:
        values = np.asarray(raw, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise MessageError(f'{field_name} holds non-numeric values') from None
    if values.ndim != 1:
        raise MessageError(f'{field_name} is not a flat array (shape {values.shape})')
    if not len(values):
        return np.full(len(idx), np.nan)
    if len(values) != n_names:
        raise MessageError(f'{field_name} has {len(values)} values for {n_names} names')
    return values[idx]


def joint_state_arrays(msg: Any, names: Sequence[str]
                       ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """sensor_msgs/JointState -> (position, velocity, effort) in the order of ``names``.

    A field the message leaves empty comes back as NaN; non-finite values pass through (the
    consumer decides). MessageError (a ValueError) for missing or repeated names and for a
    non-empty field whose length differs from the name count (sensor_msgs/JointState rule).
    """
    msg_names = list(msg.name)
    idx = name_index(msg_names, names)
    out = [_field_values(msg, f, idx, len(msg_names)) for f in ('position', 'velocity', 'effort')]
    return out[0], out[1], out[2]


def foot_contact_arrays(msg: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """/foot_contacts JointState -> (compression [m], rate [m/s], vertical force [N]), shape (4,)
    each, in the order l_heel, l_toe, r_heel, r_toe."""
    return joint_state_arrays(msg, CONTACT_POINT_NAMES)


def foot_loads(msg: Any) -> tuple[float, float]:
    """/foot_contacts JointState -> (left, right) foot load = heel + toe vertical force [N].

    MessageError (a ValueError) for missing contact names or an effort array whose length
    differs from the name count; a non-finite force passes through (the detector ignores it).
    """
    names = list(msg.name)
    effort = msg.effort
    if len(effort) != len(names):
        raise MessageError(f'effort has {len(effort)} values for {len(names)} names')
    if names == _CONTACT_LIST:  # the simulator's order: no look-up (every sample)
        idx = [0, 1, 2, 3]
    else:
        idx = name_index(names, CONTACT_POINT_NAMES)
    try:
        f = [float(effort[i]) for i in idx]
    except (TypeError, ValueError, OverflowError):
        raise MessageError('effort holds non-numeric values') from None
    return (f[0] + f[1], f[2] + f[3])


def wrench_planar(msg: Any) -> tuple[float, float, float]:
    """geometry_msgs/WrenchStamped (sole frame) -> (f_x [N], f_z [N], m_y [N m])."""
    w = msg.wrench
    try:
        return (float(w.force.x), float(w.force.z), float(w.torque.y))
    except (TypeError, ValueError, OverflowError):
        raise MessageError('wrench fields are not numbers') from None


def odom_planar(msg: Any) -> tuple[np.ndarray, np.ndarray]:
    """nav_msgs/Odometry -> (pose (x, z, theta), world velocity (vx, vz, theta_dot)).

    The message twist is in base_link; it is rotated back to the world frame here so that the
    result is the time derivative of the pose (the floating-base part of ``v``).
    """
    p = msg.pose.pose.position
    o = msg.pose.pose.orientation
    lin = msg.twist.twist.linear
    try:
        theta = quaternion_to_pitch(float(o.x), float(o.y), float(o.z), float(o.w))
        vx, vz = base_to_world_velocity(theta, float(lin.x), float(lin.z))
        return (np.array([float(p.x), float(p.z), theta]),
                np.array([vx, vz, float(msg.twist.twist.angular.y)]))
    except (TypeError, OverflowError):
        raise MessageError('odometry fields are not numbers') from None
    except ValueError:  # math.cos of an infinite pitch cannot happen; float('x') can
        raise MessageError('odometry fields are not numbers') from None


#: largest magnitude accepted in a state for control: positions [m, rad], velocities [m/s,
#: rad/s], pad forces [N] and moments [N m]. Beyond these a message is corrupt, not a state of
#: this robot, and the model's trigonometry would overflow (math domain error).
STATE_LIMITS = {'position': 1.0e3, 'velocity': 1.0e3, 'wrench': 1.0e6}


def checked_values(what: str, values: Any, length: int, limit: float) -> np.ndarray:
    """``values`` as a float array of ``length`` finite elements with ``|x| <= limit``.

    Raises
    ------
    MessageError
        Naming ``what`` and the first offending element.
    """
    try:
        arr = np.asarray(values, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise MessageError(f'{what}: not numbers') from None
    if arr.shape != (length,):
        raise MessageError(f'{what}: expected {length} values, got shape {arr.shape}')
    bad = np.flatnonzero(~np.isfinite(arr) | (np.abs(arr) > limit))
    if len(bad):
        i = int(bad[0])
        raise MessageError(f'{what}[{i}] = {float(arr[i])!r} is not finite or beyond '
                           f'+-{limit:g}')
    return arr


def controller_measurements(joint_states: Any, odom: Any, left_wrench: Any, right_wrench: Any,
                            gait_phase: Any, joint_names: Sequence[str]
                            ) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray],
                                       dict[str, str] | None]:
    """The five inputs of one control step -> ``(q, v, sole wrenches, phases)``, validated.

    ``q, v`` have shape (9,): base pose / world velocity from odometry, then the joints in
    ``joint_names`` order; every value finite and within :data:`STATE_LIMITS`; phases one of
    :data:`GAIT_PHASES` for both legs (``None`` when ``gait_phase`` is None: the phase input is
    missing). Anything else raises :class:`MessageError` (a ValueError) with the reason, so the
    controller never computes with a corrupt state.
    """
    pose, twist = odom_planar(odom)
    names = joint_states.name
    pos, vel = joint_states.position, joint_states.velocity
    n = 3 + len(joint_names)
    try:
        # The per-tick case (the simulator's own message: our names in our order, finite and
        # in range) in plain floats; anything else takes the general, explaining path below.
        fast = (list(names) == list(joint_names) and len(pos) == len(vel) == n - 3)
        if fast:
            qf = [float(x) for x in pose] + [float(x) for x in pos]
            vf = [float(x) for x in twist] + [float(x) for x in vel]
            wf = [wrench_planar(left_wrench), wrench_planar(right_wrench)]
            lim_q, lim_v, lim_w = (STATE_LIMITS[k] for k in ('position', 'velocity', 'wrench'))
            fast = (all(-lim_q <= x <= lim_q for x in qf)    # False for NaN too
                    and all(-lim_v <= x <= lim_v for x in vf)
                    and all(-lim_w <= x <= lim_w for w in wf for x in w))
    except (TypeError, ValueError, OverflowError, MessageError):
        fast = False
    if fast:
        q, v = np.array(qf), np.array(vf)
        wrench = {'left': np.array(wf[0]), 'right': np.array(wf[1])}
    else:
        pos, vel, _ = joint_state_arrays(joint_states, joint_names)
        q = checked_values('position (base x, z, pitch, joints)', np.concatenate([pose, pos]),
                           n, STATE_LIMITS['position'])
        v = checked_values('velocity (base, joints)', np.concatenate([twist, vel]), n,
                           STATE_LIMITS['velocity'])
        wrench = {leg: checked_values(f'{leg} foot wrench (f_x, f_z, m_y)', wrench_planar(msg),
                                      3, STATE_LIMITS['wrench'])
                  for leg, msg in (('left', left_wrench), ('right', right_wrench))}
    return q, v, wrench, (None if gait_phase is None else gait_phases(gait_phase))


def joint_command_efforts(msg: Any, names: Sequence[str]) -> np.ndarray:
    """/joint_commands JointState -> efforts in the order of ``names`` (no validation)."""
    idx = name_index(list(msg.name), names)
    effort = np.asarray(msg.effort, dtype=float)
    return effort[idx]


def validate_joint_command(msg: Any, names: Sequence[str]) -> tuple[np.ndarray | None, str]:
    """Check a /joint_commands message; return (efforts in ``names`` order, '') or (None, why).

    Rejected: duplicate, unknown or missing joint names, effort length different from the name
    count, non-finite efforts.
    """
    msg_names = list(msg.name)
    effort = msg.effort
    if msg_names == list(names) and len(effort) == len(names):
        # the controller's own message (our names, our order): only the values to check
        try:
            tau = [float(x) for x in effort]
        except (TypeError, ValueError, OverflowError):
            return None, 'non-numeric efforts'
        if all(math.isfinite(x) for x in tau):
            return np.array(tau), ''
        return None, f'non-finite efforts {tau}'
    if len(effort) != len(msg_names):
        return None, f'{len(effort)} efforts for {len(msg_names)} names'
    if len(set(msg_names)) != len(msg_names):
        dup = sorted({n for n in msg_names if msg_names.count(n) > 1})
        return None, f'duplicate joint names {dup}'
    wanted = set(names)
    unknown = [n for n in msg_names if n not in wanted]
    if unknown:
        return None, f'unknown joint names {unknown}'
    if len(msg_names) != len(names):
        missing = [n for n in names if n not in set(msg_names)]
        return None, f'missing joint names {missing}'
    lookup = {n: i for i, n in enumerate(msg_names)}
    tau = np.array([float(effort[lookup[n]]) for n in names])
    if not np.all(np.isfinite(tau)):
        return None, f'non-finite efforts {tau.tolist()}'
    return tau, ''


def gait_phases(msg: Any) -> dict[str, str]:
    """/gait_phase DiagnosticArray -> {'left': phase, 'right': phase}, validated for control.

    Raises
    ------
    MessageError
        A leg missing or given twice, or a phase that is not one of :data:`GAIT_PHASES`.
    """
    legs = {v: k for k, v in LEG_STATUS_NAME.items()}
    out: dict[str, str] = {}
    for status in msg.status:
        leg = legs.get(status.name)
        if leg is None:
            continue
        if leg in out:
            raise MessageError(f'/gait_phase reports {status.name!r} twice')
        phase = str(status.message)
        if phase not in GAIT_PHASES:
            raise MessageError(f'/gait_phase {status.name!r}: unknown phase {phase[:40]!r} '
                               f"(expected {', '.join(GAIT_PHASES)})")
        out[leg] = phase
    missing = [LEG_STATUS_NAME[leg] for leg in LEG_STATUS_NAME if leg not in out]
    if missing:
        raise MessageError(f'/gait_phase lacks the status of {missing}')
    return out


def gait_phase_from_msg(msg: Any) -> dict[str, dict[str, Any]]:
    """/gait_phase DiagnosticArray -> {'left': {...}, 'right': {...}}.

    Each leg dict has ``phase`` (str) and the typed values ``contact`` (bool), ``load_n``,
    ``time_in_phase_s`` (float), ``liftoffs`` and ``liftoffs_total`` (int) when present.
    """
    legs = {v: k for k, v in LEG_STATUS_NAME.items()}
    out: dict[str, dict[str, Any]] = {}
    for status in msg.status:
        leg = legs.get(status.name)
        if leg is None:
            continue
        entry: dict[str, Any] = {'phase': status.message}
        for kv in status.values:
            entry[kv.key] = _parse_value(kv.key, kv.value)
        out[leg] = entry
    return out


def heel_strikes_from_msg(msg: Any) -> list[tuple[str, float, float]]:
    """/heel_strike DiagnosticArray -> [(leg, t_strike_s, load_n), ...].

    MessageError (a ValueError) when a status lacks ``t_strike_s`` / ``load_n`` or they are not
    numbers.
    """
    legs = {v: k for k, v in LEG_STATUS_NAME.items()}
    events = []
    for status in msg.status:
        values = {kv.key: kv.value for kv in status.values}
        try:
            events.append((legs.get(status.name, status.name), float(values['t_strike_s']),
                           float(values['load_n'])))
        except KeyError as exc:
            raise MessageError(f'/heel_strike status {status.name!r} lacks {exc}') from None
        except ValueError:
            raise MessageError(f'/heel_strike status {status.name!r}: t_strike_s / load_n '
                               'are not numbers') from None
    return events


def _parse_value(key: str, text: str) -> Any:
    if key == 'contact':
        return text.strip().lower() == 'true'
    if key in ('liftoffs', 'liftoffs_total'):
        try:
            return int(text)
        except ValueError:
            raise MessageError(f'value {key!r} = {text[:40]!r} is not an integer') from None
    try:
        return float(text)
    except ValueError:
        return text


def diagnostic_values(status: Any) -> dict[str, str]:
    """DiagnosticStatus -> {key: value} (strings as published)."""
    return {kv.key: kv.value for kv in status.values}


# ----------------------------------------------------------------------------- writers
def _floats(values: Any) -> list[float]:
    # rosidl setters check every element is a float; numpy scalars are not
    return [float(v) for v in values]


def fill_joint_state(msg: Any, ns: int, names: Sequence[str], position: Any = (),
                     velocity: Any = (), effort: Any = ()) -> Any:
    """Fill a sensor_msgs/JointState (in place) and return it."""
    set_stamp(msg.header.stamp, ns)
    msg.name = list(names)
    msg.position = _floats(position)
    msg.velocity = _floats(velocity)
    msg.effort = _floats(effort)
    return msg


def fill_wrench(msg: Any, ns: int, frame_id: str, fx: float, fz: float, my: float) -> Any:
    """Fill a geometry_msgs/WrenchStamped with a planar sole-frame wrench (in place)."""
    set_stamp(msg.header.stamp, ns)
    msg.header.frame_id = frame_id
    w = msg.wrench
    w.force.x = float(fx)
    w.force.y = 0.0
    w.force.z = float(fz)
    w.torque.x = 0.0
    w.torque.y = float(my)
    w.torque.z = 0.0
    return msg


def fill_odom(msg: Any, ns: int, frame_id: str, child_frame_id: str, pose: Sequence[float],
              velocity: Sequence[float]) -> Any:
    """Fill a nav_msgs/Odometry from the planar base pose (x, z, theta) and its world-frame time
    derivative (vx, vz, theta_dot); the twist is written in the child (base_link) frame."""
    set_stamp(msg.header.stamp, ns)
    msg.header.frame_id = frame_id
    msg.child_frame_id = child_frame_id
    x, z, theta = (float(v) for v in pose[:3])
    p = msg.pose.pose.position
    p.x, p.y, p.z = x, 0.0, z
    qx, qy, qz, qw = pitch_to_quaternion(theta)
    o = msg.pose.pose.orientation
    o.x, o.y, o.z, o.w = qx, qy, qz, qw
    vx_b, vz_b = world_to_base_velocity(theta, float(velocity[0]), float(velocity[1]))
    lin = msg.twist.twist.linear
    lin.x, lin.y, lin.z = vx_b, 0.0, vz_b
    ang = msg.twist.twist.angular
    ang.x, ang.y, ang.z = 0.0, float(velocity[2]), 0.0
    return msg


def key_values(kv_class: type, items: Sequence[tuple[str, Any]]) -> list[Any]:
    """[(key, value), ...] -> list of diagnostic_msgs/KeyValue (values rendered as strings)."""
    out = []
    for key, value in items:
        if isinstance(value, bool):
            text = 'true' if value else 'false'
        elif isinstance(value, float):
            text = repr(float(value))   # (a numpy float's repr names its type)
        else:
            text = str(value)
        out.append(kv_class(key=key, value=text))
    return out
