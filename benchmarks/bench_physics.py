#!/usr/bin/env python3
"""Physics-core benchmark: simulated seconds per wall second at the default step, and accuracy.

Scenarios (flat ground, the paper's robot and pads, joint PD hold at the standing posture,
torques computed in plain floats once per 1 ms control period so that the cost is the physics):

* ``stand``: start in :func:`biped_sim.simulator.standing_state` (centre of mass over the feet),
  hold for ``--duration`` s;
* ``drop``: the same posture released 2 cm above the pads (impact, then standing).

Prints the median (and min/max) over ``--repeats`` runs of the wall-clock and CPU real-time
factor, the cost of one physics step, and the accuracy of the default step against a 10x smaller
step on the drop scenario. Usage::

    .venv/bin/python benchmarks/bench_physics.py [--repeats 5] [--duration 2.0]
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time

import numpy as np

from biped_sim.simulator import SimParams, Simulator, standing_state

KP = (2000.0, 2000.0, 300.0) * 2   # N m/rad: hip, knee, ankle per leg
KD = (20.0, 20.0, 1.5) * 2         # N m s/rad


def make_sim(params: SimParams, drop: float) -> tuple[Simulator, list[float]]:
    """Simulator at the balanced standing posture, raised by ``drop`` [m]."""
    sim = Simulator(params=params)
    q0, v0 = standing_state(sim.model, sim.pad, sim.ground, base_x=None,
                            gravity=params.gravity)
    q = q0.copy()
    q[1] += drop
    sim.reset(q, v0)
    return sim, q0[3:].tolist()


def run(params: SimParams, drop: float, duration: float, record: bool = False):
    """Run one scenario; returns (wall s, cpu s, trajectory or None)."""
    sim, qref = make_sim(params, drop)
    n = int(round(duration / params.control_period))
    log = [] if record else None
    wall0, cpu0 = time.perf_counter(), time.process_time()
    for _ in range(n):
        q, v = sim._q, sim._v  # plain lists: keep the controller cost out of the measurement
        tau = [KP[j] * (qref[j] - q[3 + j]) - KD[j] * v[3 + j] for j in range(6)]
        sim.advance(tau)
        if record:
            r = sim.contact_reading()
            log.append(np.r_[sim.q, r.vertical_force, r.horizontal_force])
    wall, cpu = time.perf_counter() - wall0, time.process_time() - cpu0
    return wall, cpu, (np.array(log) if record else None)


def accuracy(params: SimParams, duration: float) -> dict[str, float]:
    """Drop scenario at ``params.dt`` versus ``dt / 10`` (same control period)."""
    fine = SimParams(dt=params.dt / 10, steps_per_control=params.steps_per_control * 10,
                     torque_limit=params.torque_limit, gravity=params.gravity,
                     implicit_stiffness=params.implicit_stiffness)
    a = run(params, 0.02, duration, record=True)[2]
    b = run(fine, 0.02, duration, record=True)[2]
    d = np.abs(a - b)
    settled = int(round(0.5 / params.control_period))
    return {
        'max |dz_b| [mm]': 1e3 * d[:, 1].max(),
        'max |dx_b| [mm]': 1e3 * d[:, 0].max(),
        'max |dtheta| [mrad] (base+joints)': 1e3 * d[:, 2:9].max(),
        'final max |dq| [mm or mrad]': 1e3 * d[-1, :9].max(),
        'max |dF_v| [N] (peak ref %.0f N)' % b[:, 9:13].max(): d[:, 9:13].max(),
        'rms |dF_v| [N]': float(np.sqrt((d[:, 9:13] ** 2).mean())),
        'max |dF_v| after 0.5 s [N]': d[settled:, 9:13].max(),
        'max |dF_h| [N]': d[:, 13:15].max(),
        'max |dF_h| after 0.5 s [N]': d[settled:, 13:15].max(),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--repeats', type=int, default=5)
    parser.add_argument('--duration', type=float, default=2.0, help='simulated seconds per run')
    parser.add_argument('--dt', type=float, default=None, help='physics step [s]')
    parser.add_argument('--steps-per-control', type=int, default=None)
    parser.add_argument('--no-accuracy', action='store_true')
    args = parser.parse_args()
    params = SimParams()
    if args.dt is not None or args.steps_per_control is not None:
        spc = args.steps_per_control or params.steps_per_control
        params = SimParams(dt=args.dt or params.control_period / spc, steps_per_control=spc)
    print(f'machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, '
          f'Python {platform.python_version()}, load average {os.getloadavg()[0]:.2f}')
    print(f'dt = {params.dt * 1e3:.3f} ms, steps_per_control = {params.steps_per_control}, '
          f'duration = {args.duration} s, repeats = {args.repeats}')
    steps = int(round(args.duration / params.dt))
    for name, drop in (('stand', 0.0), ('drop', 0.02)):
        walls, cpus = [], []
        for _ in range(args.repeats):
            wall, cpu, _ = run(params, drop, args.duration)
            walls.append(wall)
            cpus.append(cpu)
        med_w, med_c = statistics.median(walls), statistics.median(cpus)
        print(f'{name:5s}: real-time factor median {args.duration / med_w:5.1f}x wall '
              f'(min {args.duration / max(walls):.1f}, max {args.duration / min(walls):.1f}), '
              f'{args.duration / med_c:5.1f}x cpu; {1e6 * med_w / steps:5.1f} us per step')
    if not args.no_accuracy:
        print('accuracy, drop scenario, default step vs 10x smaller step:')
        for key, value in accuracy(params, args.duration).items():
            print(f'  {key:40s} {value:8.3f}')


if __name__ == '__main__':
    main()
