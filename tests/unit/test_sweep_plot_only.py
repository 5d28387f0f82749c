"""biped-sweep --plot-only: the summary and the footing figures from a result store, without
running a cell; the footing classes of a cell."""

import csv
import json
import math

from biped_bringup import sweep
from biped_bringup.sweep_plot import footing_class

SPEC = """scenario: spaced
duration: 2.0
axes:
  controller: [impedance, impedance_no_modulation]
  modulation_damping_ratio: [10, 50]
"""


def _metrics(fallen, bounces, peak):
    strikes = [{'liftoffs': bounces, 'peak_force_n': peak}]
    return {'fallen': fallen, 'fall_time_s': 1.5 if fallen else None, 'steps': 1,
            'bounces': bounces, 'liftoffs': bounces, 'max_peak_force_n': peak,
            'max_impact_peak_force_n': peak, 'accept_80_s': 0.1, 'strikes': strikes,
            'torque_at_limit_fraction': 0.0}


def _row(ctl, zeta, metrics, version='0.1.0+old', duration=2.0):
    return {'key': f'{ctl}{zeta}{version}', 'cell': f'{ctl}_zeta{zeta}',
            'axes': {'controller': ctl, 'modulation_damping_ratio': float(zeta)},
            'overrides': {}, 'scenario': 'spaced', 'duration_s': duration, 'backend': 'core',
            'seed': 1, 'code_version': version, 'metrics': metrics, 'error': '',
            'wall_s': 2.0}


def test_footing_class_of_a_cell():
    assert footing_class({'fallen': False, 'bounces': 0}) == 0.0
    assert footing_class({'fallen': False, 'bounces': 2}) == 1.0
    assert footing_class({'fallen': True, 'bounces': 0}) == 2.0
    # not one strike and no fall: nothing shows the footing, so it is no 'walks'
    assert footing_class({'fallen': False, 'steps': 0, 'bounces': 0}) == 3.0
    assert footing_class({'fallen': 'False', 'steps': '0', 'bounces': '0'}) == 3.0   # csv
    assert footing_class({'fallen': 'False', 'steps': '3', 'bounces': '2'}) == 1.0
    assert footing_class({'fallen': True, 'steps': 0, 'bounces': 0}) == 2.0
    assert footing_class({'fallen': False, 'steps': 1, 'bounces': 0}) == 0.0
    assert math.isnan(footing_class({'fallen': None, 'bounces': None, 'error': 'x'}))


def test_plot_only_summarises_the_latest_row_of_each_cell_of_any_code_version(tmp_path):
    spec = tmp_path / 'spec.yaml'
    spec.write_text(SPEC)
    out = tmp_path / 'sweep'
    out.mkdir()
    rows = [_row('impedance', 10, _metrics(True, 1, 300.0)),
            _row('impedance', 10, _metrics(False, 0, 150.0), version='0.1.0+newer'),
            _row('impedance', 50, _metrics(False, 0, 140.0)),
            _row('impedance_no_modulation', 10, _metrics(False, 2, 200.0)),
            _row('impedance_no_modulation', 50, _metrics(False, 1, 190.0), duration=9.0)]
    (out / 'results.jsonl').write_text(''.join(json.dumps(r) + '\n' for r in rows))
    argv = ['--plot-only', '--spec', str(spec), '--out', str(out), '--quiet',
            '--plot-footing', 'modulation_damping_ratio', 'controller',
            '--plot-curve', 'modulation_damping_ratio']
    # a cell with no row of this spec's duration: the summary says 3 of 4, exit 1
    assert sweep.main(argv) == 1
    with open(out / 'summary.csv') as fh:
        got = {(r['controller'], float(r['modulation_damping_ratio'])): r
               for r in csv.DictReader(fh)}
    assert set(got) == {('impedance', 10.0), ('impedance', 50.0),
                        ('impedance_no_modulation', 10.0)}
    assert got[('impedance', 10.0)]['fallen'] == 'False'        # the later row wins
    assert got[('impedance', 10.0)]['peak_force_n'] == '150.0'
    for name in ('footing_modulation_damping_ratio_controller.png',
                 'curve_modulation_damping_ratio.png', 'sweep.png'):
        assert (out / name).stat().st_size > 1000
    versions = json.loads((out / 'sweep.json').read_text())['code_version']
    assert versions == '0.1.0+newer, 0.1.0+old'


def test_plot_only_needs_a_store(tmp_path, capsys):
    spec = tmp_path / 'spec.yaml'
    spec.write_text(SPEC)
    assert sweep.main(['--plot-only', '--spec', str(spec), '--out', str(tmp_path / 'x')]) == 2
    assert 'no result store' in capsys.readouterr().err
