"""The footing maps' axes: sensor noise and delay, model mismatch, the unexpected ground step,
and the parameters the maps sweep. Defaults change nothing; each axis changes what it should."""

from __future__ import annotations

import functools

import numpy as np
import pytest

from biped_bringup.core_loop import core_setup, run_core_loop
from biped_bringup.scenarios import footfall_x, get_scenario, ground_step_before
from biped_impedance_controller.controller import ControllerParams, WalkingController
from biped_impedance_controller.gait import GaitParams
from biped_model.dynamics import BipedModel
from biped_sim.contact import PadParams
from biped_sim.sensors import ForceSensor, SensorParams, delay_ticks
from biped_sim.simulator import ContactReading, Simulator, standing_state

T = 0.95   # s: standing, the first swing and the first strike (~0.90 s)
SIM = 'biped_sim'
CTL = 'biped_impedance_controller'


def run(mode='impedance', scenario='flat', duration=T, **nodes):
    return run_core_loop(get_scenario(scenario), mode, duration, overrides=nodes)


def tau(result) -> np.ndarray:
    return np.asarray(result[0].tau)


@functools.lru_cache(maxsize=None)
def default_of(mode: str):
    """The run of ``mode`` with every parameter at its default (deterministic: run once)."""
    return run(mode)


@pytest.fixture(scope='module')
def default_run():
    return default_of('impedance')


def replay(result, scenario='flat') -> np.ndarray:
    """The positions a DEFAULT simulator goes through under the run's torques (open loop)."""
    log, _ = result
    setup = log.setup
    model = BipedModel()
    q0, _ = standing_state(model, setup.pad, setup.ground, base_x=None)
    sim = Simulator(model, setup.pad, setup.ground, setup.sim, q0=q0)
    qs = []
    for torque in log.tau:
        qs.append(sim.q)
        sim.advance(torque)
    return np.asarray(qs)


# ------------------------------------------------------------------ defaults change nothing
def test_every_new_parameter_at_its_default_changes_nothing(default_run):
    explicit = run(**{
        SIM: {'sensor.noise_n': 0.0, 'sensor.delay_ms': 0.0, 'sensor.seed': 0,
              'pad.k_v': 20000.0, 'pad.alpha': 0.5, 'pad.k_h': 150000.0, 'pad.b_h': 1000.0,
              'ground_step_x': [], 'ground_step_height': []},
        CTL: {'modulation': 'weight_acceptance', 'model_base_mass_error_pct': 0.0,
              'modulation_damping_ratio': 50.0, 'gait.touchdown_speed_m_s': 0.25,
              'ct_natural_frequency': [50.0, 50.0, 400.0],
              'ct_swing_natural_frequency': [100.0, 100.0, 400.0], 'ct_damping_ratio': 1.0}})
    assert np.array_equal(tau(explicit), tau(default_run))
    assert np.array_equal(np.asarray(explicit[0].q), np.asarray(default_run[0].q))
    assert explicit[0].setup == default_run[0].setup


def test_the_old_controller_overrides_argument_still_works(default_run):
    old = run_core_loop(get_scenario('flat'), 'impedance', T,
                        controller_overrides={'modulation_damping_ratio': 10.0})
    new = run(**{CTL: {'modulation_damping_ratio': 10.0}})
    assert np.array_equal(tau(old), tau(new))
    assert not np.array_equal(tau(new), tau(default_run))


@pytest.mark.parametrize('mode, nodes', [
    ('impedance', {SIM: {'pad.k_v': 30000.0}}),
    ('impedance', {SIM: {'pad.alpha': 1.0}}),
    ('impedance', {SIM: {'pad.k_h': 100000.0}}),
    ('impedance', {SIM: {'pad.b_h': 500.0}}),
    ('impedance', {CTL: {'gait.touchdown_speed_m_s': 0.4}}),
    ('impedance', {CTL: {'modulation': 'paper_literal'}}),
    ('computed_torque', {CTL: {'ct_swing_natural_frequency': [25.0, 25.0, 400.0]}}),
    ('computed_torque', {CTL: {'ct_natural_frequency': [40.0, 40.0, 400.0]}}),
], ids=lambda v: v if isinstance(v, str) else next(iter(next(iter(v.values())))))
def test_each_axis_off_its_default_changes_the_run(mode, nodes, default_run):
    base = default_run if mode == 'impedance' else default_of(mode)
    assert not np.array_equal(tau(run(mode, **nodes)), tau(base))


def test_overrides_reach_the_dataclasses_the_nodes_build():
    setup = core_setup(get_scenario('uneven'), 'impedance', {
        SIM: {'pad.k_v': 3e4, 'sensor.noise_n': 2, 'sensor.delay_ms': 5.0},
        CTL: {'gait.touchdown_speed_m_s': 0.3, 'modulation': 'paper_literal'},
        'biped_gait_phase': {'make_threshold_n': 12.0}})
    assert setup.pad == PadParams(k_v=3e4)
    assert setup.sensor == SensorParams(noise_n=2.0, delay_ms=5.0)
    assert setup.gait.touchdown_speed_m_s == 0.3
    assert setup.gait.step_length_m == 0.24           # the rest of the scenario's gait stays
    assert setup.ground == get_scenario('uneven').ground
    assert setup.controller.modulation == 'paper_literal'
    assert setup.detector.make_threshold_n == 12.0


# ------------------------------------------------------------------ the sensor model
def _reading(k: int) -> ContactReading:
    f = np.array([k, 10.0 + k, 20.0 + k, 30.0 + k], dtype=float)
    return ContactReading(compression=np.full(4, 1e-3 * k), compression_rate=np.zeros(4),
                          vertical_force=f, horizontal_force=np.array([0.5 * k, -0.5 * k]),
                          in_contact=np.ones(4, bool),
                          wrench={'left': np.array([0.5 * k, f[0] + f[1], 0.0]),
                                  'right': np.array([-0.5 * k, f[2] + f[3], 0.0])},
                          eq4_moment=np.zeros(2))


def test_delay_shifts_the_force_readings_by_whole_ticks():
    assert delay_ticks(3.0, 0.001) == 3 and delay_ticks(2.6, 0.001) == 3
    assert delay_ticks(0.4, 0.001) == 0
    sensor = ForceSensor(SensorParams(delay_ms=3.0), 0.001)
    for k in range(10):
        exact = _reading(k)
        out = sensor.read(k, exact)
        late = _reading(max(k - 3, 0))
        assert np.array_equal(out.vertical_force, late.vertical_force)
        assert np.array_equal(out.wrench['right'], late.wrench['right'])
        assert np.array_equal(out.horizontal_force, late.horizontal_force)
        # the pads' own state is the simulation's truth, never delayed
        assert np.array_equal(out.compression, exact.compression)
        assert sensor.read(k, exact) is out          # a state published twice: same reading


def test_noise_is_seeded_consistent_and_has_its_sigma():
    def series(seed):
        sensor = ForceSensor(SensorParams(noise_n=2.0, seed=seed), 0.001, lever_m=0.05)
        return [sensor.read(k, _reading(1)) for k in range(4000)]
    a, b, c = series(7), series(7), series(8)
    fa = np.array([r.vertical_force for r in a])
    assert np.array_equal(fa, np.array([r.vertical_force for r in b]))        # bit for bit
    assert not np.array_equal(fa, np.array([r.vertical_force for r in c]))
    noise = fa - _reading(1).vertical_force
    assert np.std(noise) == pytest.approx(2.0, rel=0.05) and abs(np.mean(noise)) < 0.1
    # each foot's wrench is what its noisy cells say: f_z = heel + toe, m_y = lever (heel - toe)
    w = np.array([r.wrench['left'] for r in a])
    assert np.allclose(w[:, 1], fa[:, 0] + fa[:, 1])
    assert np.allclose(w[:, 2], 0.05 * (noise[:, 0] - noise[:, 1]))


def test_ideal_sensor_passes_the_reading_through():
    exact = _reading(3)
    assert ForceSensor(SensorParams(), 0.001).read(0, exact) is exact


def test_sensor_noise_changes_what_the_controller_reads_never_the_physics(default_run):
    noisy = run(**{SIM: {'sensor.noise_n': 3.0, 'sensor.seed': 4}})
    assert not np.array_equal(tau(noisy), tau(default_run))
    # the same torques on a simulator without any sensor model give the very same motion
    assert np.array_equal(replay(noisy), np.asarray(noisy[0].q))
    # logged: the loads as read (noisy), the compressions as they are (exact)
    a, d = noisy[0].arrays(), default_run[0].arrays()
    assert np.array_equal(a['compression'][0], d['compression'][0])
    assert not np.array_equal(a['vertical_force'][0], d['vertical_force'][0])
    again = run(**{SIM: {'sensor.noise_n': 3.0, 'sensor.seed': 4}})
    assert np.array_equal(tau(again), tau(noisy))                  # reruns bit for bit


def test_sensor_delay_in_the_loop_delays_the_strike(default_run):
    """2 ms of sensor delay: the detector dates the first strike 2 ticks later (0.904 s, not
    0.902 s). (Longer delays change the walk itself: at 5 ms the delayed stance force in Eq. 17
    topples the robot in the pure loop, a point for the delay map.)"""
    base = default_run[0].heel_strikes
    late = run(**{SIM: {'sensor.delay_ms': 2.0}})[0].heel_strikes
    assert len(base) == len(late) == 1
    assert late[0][1] == pytest.approx(base[0][1] + 0.002, abs=1e-9)


# ------------------------------------------------------------------ model mismatch
def test_base_mass_mismatch_changes_the_controller_model_only(default_run):
    ctl = WalkingController(ControllerParams(model_base_mass_error_pct=20.0), GaitParams())
    assert ctl.model.params.base_mass == pytest.approx(12.0)
    assert ctl.plan.model.params == ctl.model.params   # planned for the mismatched robot
    assert ctl.weight == pytest.approx(18.0 * 9.81)
    off = run(**{CTL: {'model_base_mass_error_pct': -30.0}})
    assert off[1].model.params.base_mass == pytest.approx(7.0)
    assert not np.array_equal(tau(off), tau(default_run))
    # the simulated robot is the default one: its motion under those torques is reproduced
    assert np.array_equal(replay(off), np.asarray(off[0].q))
    with pytest.raises(ValueError, match='another robot model'):
        WalkingController(ControllerParams(model_base_mass_error_pct=20.0), GaitParams(),
                          plan=WalkingController().plan)


# ------------------------------------------------------------------ the unexpected step
def test_flat_gait_has_no_gap_for_a_step_edge():
    with pytest.raises(ValueError, match="no gap|needs a gap.*'spaced'"):
        ground_step_before(get_scenario('flat').gait, 2, 0.01)


@pytest.mark.parametrize('footfall', [1, 2, 3, 5])
def test_step_edge_lies_in_the_gap_before_the_chosen_footfall(footfall):
    gait = get_scenario('spaced').gait
    x, h = ground_step_before(gait, footfall, -0.03)
    assert h == -0.03
    feet = [0.0] + footfall_x(gait)
    for i, centre in enumerate(feet):          # no sole straddles the edge ...
        heel, toe = centre - 0.05, centre + 0.05
        assert not (heel <= x <= toe)
        # ... and exactly the chosen footfall and the later ones are beyond it
        assert (heel > x) == (i >= footfall)


def test_uneven_scenario_is_two_such_steps():
    gait = get_scenario('uneven').gait
    assert get_scenario('uneven').ground.steps == (
        ground_step_before(gait, 2, -0.01), ground_step_before(gait, 3, 0.01))


def test_the_chosen_footfall_lands_on_the_step():
    """Footfall 2 of the spaced gait on a 2 cm step-down: the first lands at the old height,
    the second 2 cm lower (sole heights at the strikes, pads compressed a little)."""
    x, h = ground_step_before(get_scenario('spaced').gait, 2, -0.02)
    _, ctl = run(scenario='spaced', duration=2.1,
                 **{SIM: {'ground_step_x': [x], 'ground_step_height': [h]}})
    z = [float(s.pose[1]) for s in ctl.strikes]
    assert len(z) == 2
    assert z[0] == pytest.approx(0.01, abs=3e-3)         # t_pad above z = 0
    assert z[1] == pytest.approx(0.01 - 0.02, abs=3e-3)


# ------------------------------------------------------------------ declared node parameters
SIM_AXES = ('pad.k_v', 'pad.alpha', 'pad.k_h', 'pad.b_h', 'sensor.noise_n', 'sensor.delay_ms',
            'sensor.seed', 'ground_step_x', 'ground_step_height')
CTL_AXES = ('modulation', 'modulation_damping_ratio', 'model_base_mass_error_pct',
            'ct_natural_frequency', 'ct_swing_natural_frequency', 'ct_damping_ratio',
            'gait.touchdown_speed_m_s')


def test_every_axis_is_a_ranged_documented_node_parameter():
    from biped_impedance_controller import controller_params
    from biped_sim import sim_node_params
    sim = {s.name: s for s in sim_node_params.ALL_SPECS}
    ctl = {s.name: s for s in controller_params.ALL_SPECS}
    for specs, names in ((sim, SIM_AXES), (ctl, CTL_AXES)):
        for name in names:
            spec = specs[name]
            assert spec.choices or (spec.low is not None and spec.high is not None), name
            assert spec.choices or name.endswith(('seed', 'ratio')) or '[' in spec.description, \
                f'{name}: no unit in {spec.description!r}'
