"""The footing axes on the three-process system: the same cell as the pure loop, tick for tick.

Sensor noise and delay (applied by the simulator node where it takes its reading), pad
stiffness, the paper-literal modulation and a base-mass mismatch, all off their defaults: the
recorded /joint_commands equal the pure loop's torques and biped-analyze's metrics equal
footing_metrics, so a map cell made with the core backend speaks for the ROS system.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np

from ros_helpers import patient_sets

BIN = Path(sys.executable).parent
DURATION = 1.2   # s: standing, the first swing and its strike (~0.9 s)
OVERRIDES = {
    'biped_sim': {'sensor.noise_n': 2.0, 'sensor.delay_ms': 2.0, 'sensor.seed': 5,
                  'pad.k_v': 25000.0},
    'biped_impedance_controller': {'model_base_mass_error_pct': 10.0,
                                   'modulation': 'paper_literal'},
}
SHORT = {'biped_sim': 'sim', 'biped_impedance_controller': 'controller'}


def test_core_cell_equals_the_ros_walk_with_every_new_axis_off_its_default(tmp_path, ros_env):
    from biped_analysis.analyze import analyze_bag
    from biped_bag.bagio import read_messages
    from biped_bringup.core_loop import run_core_loop
    from biped_bringup.footing import footing_metrics, metrics_from_analysis
    from biped_bringup.scenarios import get_scenario
    from biped_common import topics
    from biped_common.conversions import stamp_to_ns

    sets = [f'--set={SHORT[node]}:{name}:={value}'
            for node, values in OVERRIDES.items() for name, value in values.items()]
    bag = tmp_path / 'cell'
    proc = subprocess.run(
        [str(BIN / 'biped-walk'), '--scenario', 'flat', '--controller', 'impedance',
         '--duration', str(DURATION), '--bag', str(bag), '--json', '--quiet', *sets,
         *patient_sets()],
        env=ros_env, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]

    log, controller = run_core_loop(get_scenario('flat'), 'impedance', DURATION,
                                    overrides=OVERRIDES)
    commands = {stamp_to_ns(m.header.stamp): np.asarray(m.effort)
                for _, _, m in read_messages(bag, [topics.JOINT_COMMANDS])}
    stamps = sorted(commands)[:len(log.tau)]
    assert len(stamps) == len(log.tau)
    assert max(np.abs(commands[s] - tau).max() for s, tau in zip(stamps, log.tau)) < 1e-9
    ros = metrics_from_analysis(analyze_bag(bag))
    core = footing_metrics(log, controller)
    assert ros['steps'] == 1
    assert ros == {**core, 'controller_strikes': None}
