"""Per-message costs of the loop's own code: fastcdr decoders / encoders / light messages and the
validation the nodes run on every input (no DDS, no rclpy).

    .venv/bin/python benchmarks/bench_messages.py [--number 20000] [--repeats 5]

Best of ``--repeats`` timeit rounds, in microseconds per call, for the messages of one tick as
the nodes build them (6 joints, 4 contact points, 2 gait-phase statuses with 5 values each).
"""

from __future__ import annotations

import argparse
import platform
import timeit

from biped_common import conversions as cv, fastcdr
from biped_model.params import JOINT_NAMES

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
        best = min(timeit.repeat(fn, number=args.number, repeat=args.repeats))
        print(f'| {name} | {best / args.number * 1e6:.2f} |')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
