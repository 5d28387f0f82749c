"""Per-message costs of the loop's own code: fastcdr decoders / encoders / light messages and the
validation the nodes run on every input (no DDS, no rclpy), and the same messages through
rosbags' CDR serde (``Typestore.deserialize_cdr`` / ``serialize_cdr``, Stores.ROS2_JAZZY).

    .venv/bin/python benchmarks/bench_messages.py [--number 20000] [--repeats 5]

Best of ``--repeats`` timeit rounds, in microseconds of CPU time per call, for the messages of
one tick as the nodes build them (6 joints, 4 contact points, 2 gait-phase statuses with 5
values each).
rosbags' encode includes building its message object from the same values (what a node
publishing through it would do); both encoders' bytes are checked equal first.
"""

from __future__ import annotations

import argparse
import platform
import time
import timeit

from biped_common import conversions as cv, fastcdr
from biped_model.params import JOINT_NAMES

#: CPU time of this process: on a loaded machine wall time measures the other processes
CLOCK = time.process_time

ODOM = (1000, 'odom', 'base_link', (0.1, 0.0, 0.8), (0.0, 0.05, 0.0, 0.99875), (0.1, 0.0, 0.01),
        (0.0, 0.02, 0.0))
WRENCH = (1000, 'l_sole', (1.0, 0.0, 50.0), (0.0, 2.0, 0.0))
JOINTS = (1000, list(JOINT_NAMES), [0.1] * 6, [0.2] * 6, [0.3] * 6)
COMMAND = (1000, list(JOINT_NAMES), (), (), [1.0] * 6)
PHASE = (1000, [(b'\x00', side + '_leg', phase, side + '_foot_force',
                 (('contact', c), ('load_n', load), ('time_in_phase_s', '0.1'),
                  ('liftoffs', '0'), ('liftoffs_total', '0')))
                for side, phase, c, load in (('left', 'swing', 'false', '0.0'),
                                             ('right', 'single_support', 'true', '100.0'))])


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    p.add_argument('--number', type=int, default=20000)
    p.add_argument('--repeats', type=int, default=5)
    args = p.parse_args()
    if args.number < 1 or args.repeats < 1:
        p.error('--number and --repeats must be >= 1')
    data = {k: getattr(fastcdr, f'encode_{t}')(*a) for k, t, a in (
        ('joints', 'joint_state', JOINTS), ('command', 'joint_state', COMMAND),
        ('odom', 'odometry', ODOM), ('wrench', 'wrench_stamped', WRENCH),
        ('phase', 'diagnostic_array', PHASE))}
    msgs = {k: getattr(fastcdr, f'decode_{t}')(data[k]) for k, t in (
        ('joints', 'joint_state'), ('command', 'joint_state'), ('odom', 'odometry'),
        ('wrench', 'wrench_stamped'), ('phase', 'diagnostic_array'))}
    cases = [
        ('decode JointState (6 joints)', lambda: fastcdr.decode_joint_state(data['joints'])),
        ('decode Odometry', lambda: fastcdr.decode_odometry(data['odom'])),
        ('decode WrenchStamped', lambda: fastcdr.decode_wrench_stamped(data['wrench'])),
        ('decode DiagnosticArray (/gait_phase)',
         lambda: fastcdr.decode_diagnostic_array(data['phase'])),
        ('encode JointState', lambda: fastcdr.encode_joint_state(*JOINTS)),
        ('encode Odometry', lambda: fastcdr.encode_odometry(*ODOM)),
        ('encode WrenchStamped', lambda: fastcdr.encode_wrench_stamped(*WRENCH)),
        ('encode DiagnosticArray', lambda: fastcdr.encode_diagnostic_array(*PHASE)),
        ('make JointState (light message)', lambda: fastcdr.make_joint_state(*JOINTS)),
        ('make Odometry', lambda: fastcdr.make_odometry(*ODOM)),
        ('make WrenchStamped', lambda: fastcdr.make_wrench_stamped(*WRENCH)),
        ('make DiagnosticArray', lambda: fastcdr.make_diagnostic_array(*PHASE)),
        ('controller_measurements (5 inputs)', lambda: cv.controller_measurements(
            msgs['joints'], msgs['odom'], msgs['wrench'], msgs['wrench'], msgs['phase'],
            JOINT_NAMES)),
        ('validate_joint_command', lambda: cv.validate_joint_command(msgs['command'],
                                                                     JOINT_NAMES)),
    ]
    print(f'python {platform.python_version()}, {platform.machine()}; best of {args.repeats} x '
          f'{args.number} calls')
    print('| what | us per call |\n|---|---|')
    for name, fn in cases:
        best = min(timeit.repeat(fn, number=args.number, repeat=args.repeats, timer=CLOCK))
        print(f'| {name} | {best / args.number * 1e6:.2f} |')
    print()
    print('| message | fastcdr decode | rosbags deserialize_cdr | fastcdr encode | '
          'rosbags build + serialize_cdr |\n|---|---|---|---|---|')
    total = [0.0] * 4
    for name, row in rosbags_cases(data).items():
        best = [min(timeit.repeat(fn, number=args.number, repeat=args.repeats, timer=CLOCK))
                / args.number * 1e6 for fn in row]
        total = [a + b for a, b in zip(total, best)]
        print(f'| {name} | ' + ' | '.join(f'{b:.2f}' for b in best) + ' |')
    print('| one tick (JointState x2, WrenchStamped x2, Odometry, DiagnosticArray; each decoded '
          'once, encoded once) | ' + ' | '.join(f'{t:.1f}' for t in total) + ' |')
    return 0


def rosbags_cases(data: dict[str, bytes]) -> dict[str, tuple]:
    """(fastcdr decode, rosbags decode, fastcdr encode, rosbags encode) per message; the tick's
    messages counted as often as one tick publishes them (JointState: state and command)."""
    from rosbags.typesys import Stores, get_typestore
    ts = get_typestore(Stores.ROS2_JAZZY)
    T = ts.types
    Time, Header = T['builtin_interfaces/msg/Time'], T['std_msgs/msg/Header']
    import numpy as np

    def header(ns: int, frame: str):
        return Header(Time(ns // 10**9, ns % 10**9), frame)

    def js(ns, names, pos, vel, eff):
        return T['sensor_msgs/msg/JointState'](header(ns, ''), list(names), np.array(pos, float),
                                               np.array(vel, float), np.array(eff, float))

    def wrench(ns, frame, f, t):
        V3, W = T['geometry_msgs/msg/Vector3'], T['geometry_msgs/msg/Wrench']
        return T['geometry_msgs/msg/WrenchStamped'](header(ns, frame), W(V3(*f), V3(*t)))

    def odom(ns, frame, child, p, q, v, w):
        G = 'geometry_msgs/msg/'
        pose = T[G + 'PoseWithCovariance'](T[G + 'Pose'](T[G + 'Point'](*p), T[G + 'Quaternion'](
            *q)), np.zeros(36))
        twist = T[G + 'TwistWithCovariance'](T[G + 'Twist'](T[G + 'Vector3'](*v), T[G + 'Vector3'](
            *w)), np.zeros(36))
        return T['nav_msgs/msg/Odometry'](header(ns, frame), child, pose, twist)

    def phase(ns, statuses):
        D = 'diagnostic_msgs/msg/'
        return T[D + 'DiagnosticArray'](header(ns, ''), [
            T[D + 'DiagnosticStatus'](level, name, message, hw, [T[D + 'KeyValue'](k, v)
                                                                 for k, v in values])
            for level, name, message, hw, values in statuses])

    kinds = {
        'JointState (6 joints) x2': ('joints', 'joint_state', 'sensor_msgs/msg/JointState',
                                     lambda: js(*JOINTS), JOINTS, 2),
        'WrenchStamped x2': ('wrench', 'wrench_stamped', 'geometry_msgs/msg/WrenchStamped',
                             lambda: wrench(*WRENCH), WRENCH, 2),
        'Odometry': ('odom', 'odometry', 'nav_msgs/msg/Odometry', lambda: odom(*ODOM), ODOM, 1),
        'DiagnosticArray (/gait_phase)': ('phase', 'diagnostic_array',
                                          'diagnostic_msgs/msg/DiagnosticArray',
                                          lambda: phase(PHASE[0], [(int.from_bytes(s[0], 'little'),
                                                                    *s[1:]) for s in PHASE[1]]),
                                          PHASE, 1),
    }
    rows = {}
    for name, (key, kind, msgtype, build, args, times) in kinds.items():
        raw = data[key]
        enc = getattr(fastcdr, f'encode_{kind}')
        dec = getattr(fastcdr, f'decode_{kind}')
        ours = bytes(ts.serialize_cdr(build(), msgtype))
        assert ours == enc(*args), f'{name}: rosbags and fastcdr bytes differ'
        ts.deserialize_cdr(raw, msgtype)

        def rep(fn, n=times):
            return (lambda: [fn() for _ in range(n)]) if n > 1 else fn
        rows[name] = (rep(lambda d=dec, r=raw: d(r)),
                      rep(lambda r=raw, m=msgtype: ts.deserialize_cdr(r, m)),
                      rep(lambda e=enc, a=args: e(*a)),
                      rep(lambda b=build, m=msgtype: ts.serialize_cdr(b(), m)))
    return rows


if __name__ == '__main__':
    raise SystemExit(main())
