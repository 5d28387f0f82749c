"""A fallen map cell's run ends a while after its fall, with the metrics of the whole run."""

from biped_bringup.core_loop import run_core_loop
from biped_bringup.footing import (
    AFTER_FALL_S, cell_parameters, footing_metrics, run_footing_cell, stop_after_fall,
)
from biped_sim.ground import GroundProfile
import numpy as np


def test_stop_after_fall_waits_after_the_first_down_tick():
    stop = stop_after_fall(GroundProfile(((0.1, -0.02),)), after_s=0.5)
    up, down = np.array([0.0, 0.58, 0.0]), np.array([0.2, 0.3, 0.0])
    assert not stop(1.0, up)
    assert not stop(1.1, down)      # x 0.2: ground -0.02, hip 0.32 above it: down
    assert not stop(1.5, up)        # back up does not reset the fall
    assert stop(1.6, up)
    pitched = stop_after_fall(GroundProfile(()), after_s=0.0)
    assert pitched(0.5, np.array([0.0, 0.58, -0.8]))


def test_a_cell_that_falls_stops_early_with_the_metrics_of_the_whole_run():
    # computed torque falls at ~1.6 s on 'spaced' (tests of the core loop)
    duration = 2.4
    sc, mode, nodes = cell_parameters({}, 'spaced', 'computed_torque', 0)
    log, ctrl = run_core_loop(sc, mode, duration, overrides=nodes)
    whole = footing_metrics(log, ctrl)
    assert whole['fallen'] and whole['fall_time_s'] + AFTER_FALL_S < duration
    early = run_footing_cell({}, 'spaced', 'computed_torque', duration, 0)
    assert early == whole
