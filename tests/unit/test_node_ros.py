"""The status topic every node publishes has one shape: biped_common.node_ros.status_array."""

from __future__ import annotations

import numpy as np

from biped_common.conversions import diagnostic_values, stamp_to_ns
from biped_common.health import Level
from biped_common.node_ros import status_array
from biped_gait_phase.detector import DetectorParams
from biped_gait_phase.supervisor import GaitPhaseCore
from biped_impedance_controller.supervisor import ControllerStatus
from biped_sim.run_events import SimStatus


def test_a_mapping_and_pairs_of_values_give_the_same_status():
    values = {'steps': 3, 'lost': True, 'quiet_s': 0.1, 'median_us': np.float64(2.5),
              'mode': 'lockstep'}
    by_map = status_array('node_a', ControllerStatus(1_500_000_000, Level.WARN, 'why', values))
    by_pairs = status_array('node_a', SimStatus(Level.WARN, 'why', 1_500_000_000,
                                                list(values.items())))
    for arr in (by_map, by_pairs):
        assert stamp_to_ns(arr.header.stamp) == 1_500_000_000 and len(arr.status) == 1
        status = arr.status[0]
        assert (status.level, status.name, status.hardware_id, status.message) == (
            bytes((1,)), 'node_a', 'node_a', 'why')
        assert diagnostic_values(status) == {'steps': '3', 'lost': 'true', 'quiet_s': '0.1',
                                             'median_us': '2.5', 'mode': 'lockstep'}


def test_the_gait_phase_status_goes_out_in_the_same_shape():
    arr = status_array('biped_gait_phase', GaitPhaseCore(DetectorParams()).status())
    values = diagnostic_values(arr.status[0])
    assert values['state_lost'] == 'false' and values['samples'] == '0'
    assert arr.status[0].level == bytes((0,)) and arr.status[0].message == 'ok'
