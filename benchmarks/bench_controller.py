"""Controller compute per control tick (issue 4 goal: p99 <= 200 us), per control mode.

Runs the pure closed loop (biped_bringup.core_loop) and times WalkingController.update alone.

    .venv/bin/python benchmarks/bench_controller.py [--duration 8] [--repeats 3]
"""

from __future__ import annotations

import argparse
import os
import platform

import numpy as np

from biped_bringup.core_loop import run_core_loop
from biped_bringup.scenarios import get_scenario


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    p.add_argument('--duration', type=float, default=8.0)
    p.add_argument('--repeats', type=int, default=3)
    args = p.parse_args()
    print(f'machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, '
          f'Python {platform.python_version()}, load {os.getloadavg()[0]:.1f}')
    print('| mode | ticks | median [us] | p99 [us] | max [us] |')
    print('|---|---|---|---|---|')
    for mode, duration in (('impedance', args.duration),
                           ('impedance_no_modulation', args.duration),
                           ('computed_torque', 1.5)):   # CT falls after ~1.8 s
        samples = []
        for _ in range(args.repeats):
            log, _ = run_core_loop(get_scenario('flat'), mode, duration, record=False)
            samples.append(np.array(log.timing['controller'][100:]) * 1e6)  # skip warm-up
        med = np.median([np.median(s) for s in samples])
        p99 = np.median([np.percentile(s, 99) for s in samples])
        mx = np.median([s.max() for s in samples])
        print(f'| {mode} | {len(samples[0])} | {med:.0f} | {p99:.0f} | {mx:.0f} |')


if __name__ == '__main__':
    main()
