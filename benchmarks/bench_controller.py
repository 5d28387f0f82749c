"""Controller compute per control tick (goal: p99 <= 200 us), per control mode.

The inputs of a pure closed-loop run (biped_bringup.core_loop) are recorded, then a fresh
WalkingController is timed on them, tick by tick, with two clocks: wall (perf_counter) and the
thread's CPU time (thread_time_ns), which leaves out the time other processes of a loaded
machine take from us. The last column is the p99 over ticks of each tick's minimum CPU time
over the repeats: what the tick's own work costs, without random interference.

    .venv/bin/python benchmarks/bench_controller.py [--duration 6] [--repeats 3]
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np

from biped_bringup.scenarios import get_scenario
from biped_gait_phase.detector import GaitPhaseDetector
from biped_impedance_controller.controller import (
    ControllerInput, ControllerParams, WalkingController,
)
from biped_sim.simulator import Simulator


def record_inputs(mode: str, duration: float) -> list[ControllerInput]:
    scenario = get_scenario('flat')
    sim = Simulator(ground=scenario.ground)
    detector = GaitPhaseDetector()
    controller = WalkingController(ControllerParams(mode=mode), scenario.gait)
    inputs = []
    for _ in range(int(round(duration / sim.params.control_period))):
        r = sim.contact_reading()
        out = detector.update(sim.t, r.foot_load('left'), r.foot_load('right'))
        phase = {leg: out.legs[leg].phase.value for leg in ('left', 'right')}
        inp = ControllerInput(sim.t, sim.q, sim.v, {k: v.copy() for k, v in r.wrench.items()},
                              phase)
        inputs.append(inp)
        sim.advance(controller.update(inp))
    return inputs


def time_controller(mode: str, inputs: list[ControllerInput]) -> tuple[np.ndarray, np.ndarray]:
    controller = WalkingController(ControllerParams(mode=mode), get_scenario('flat').gait)
    wall, cpu = [], []
    for inp in inputs:
        w0, c0 = time.perf_counter_ns(), time.thread_time_ns()
        controller.update(inp)
        cpu.append(time.thread_time_ns() - c0)
        wall.append(time.perf_counter_ns() - w0)
    return np.array(wall[100:]) / 1e3, np.array(cpu[100:]) / 1e3   # skip the first ticks


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    p.add_argument('--duration', type=float, default=6.0)
    p.add_argument('--repeats', type=int, default=3)
    args = p.parse_args()
    print(f'machine: {platform.machine()}, {os.cpu_count()} cores, Python '
          f'{platform.python_version()}, load average {os.getloadavg()[0]:.1f}')
    print(f'medians over {args.repeats} repeats; us per tick')
    print('| mode | ticks | wall median | wall p99 | CPU median | CPU p99 | per-tick floor p99 |')
    print('|---|---|---|---|---|---|---|')
    for mode, duration in (('impedance', args.duration),
                           ('impedance_no_modulation', args.duration),
                           ('computed_torque', 1.5)):   # the baseline falls after ~1.9 s
        inputs = record_inputs(mode, duration)
        runs = [time_controller(mode, inputs) for _ in range(args.repeats)]
        stat = {name: np.median([f(r[i]) for r in runs]) for name, i, f in (
            ('wm', 0, np.median), ('wp', 0, lambda a: np.percentile(a, 99)),
            ('cm', 1, np.median), ('cp', 1, lambda a: np.percentile(a, 99)))}
        # The same tick's cheapest CPU time over the repeats: the work the tick itself needs,
        # without the interrupts and cache misses that other processes cause at random ticks.
        floor = np.min([r[1] for r in runs], axis=0)
        print(f"| {mode} | {len(runs[0][0])} | {stat['wm']:.0f} | {stat['wp']:.0f} | "
              f"{stat['cm']:.0f} | {stat['cp']:.0f} | {np.percentile(floor, 99):.0f} |")


if __name__ == '__main__':
    main()
