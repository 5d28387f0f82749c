"""Pure core loop (simulator + detector + controller, no ROS): real-time factor and per-part cost.

    .venv/bin/python benchmarks/bench_core_loop.py [--duration 8] [--controller impedance]

Prints JSON: wall and CPU real-time factors (simulated s per wall s / per CPU s of this
process: the CPU figure is what one free core would give on a loaded machine), the same for
the loop alone (``rtf_loop_wall``: without ``setup_s``, building the gait plan) and the median /
p99 per tick of physics (one 1 ms control period = 2 physics steps), detector and controller.
Goal: real-time factor >= 5.
"""

from __future__ import annotations

import argparse
import json
import platform
import time

import numpy as np

from biped_bringup.core_loop import run_core_loop
from biped_bringup.scenarios import get_scenario


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    p.add_argument('--duration', type=float, default=8.0)
    p.add_argument('--scenario', default='flat')
    p.add_argument('--controller', default='impedance')
    args = p.parse_args()
    wall0, cpu0 = time.perf_counter(), time.process_time()
    log, ctl = run_core_loop(get_scenario(args.scenario), args.controller, args.duration,
                             record=False)
    wall, cpu = time.perf_counter() - wall0, time.process_time() - cpu0
    parts = {}
    for name, values in log.timing.items():
        a = np.asarray(values) * 1e6
        parts[name] = {'median_us': round(float(np.median(a)), 1),
                       'p99_us': round(float(np.percentile(a, 99)), 1)}
    per_tick = sum(v['median_us'] for v in parts.values())
    print(json.dumps({
        'machine': f'{platform.node()} {platform.machine()} python {platform.python_version()}',
        'scenario': args.scenario, 'controller': args.controller,
        'duration_s': args.duration, 'wall_s': round(wall, 2),
        'rtf_wall': round(args.duration / wall, 2), 'rtf_cpu': round(args.duration / cpu, 2),
        'setup_s': round(log.setup_s, 3),
        'rtf_loop_wall': round(args.duration / log.loop_s, 2),
        'rtf_from_medians': round(1000.0 / per_tick, 2), 'per_tick': parts,
        'strikes': len(ctl.strikes), 'fallen': ctl.fallen}, indent=1))


if __name__ == '__main__':
    main()
