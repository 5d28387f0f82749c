"""biped-sweep reads biped-walk --json of an incomplete bag (exit 3): incomplete strikes and
unknown values stay out of its summary row, and the row says why (pure, no walk is run)."""

from __future__ import annotations

from biped_bringup import sweep

AXES = ('controller',)


def _strike(t: float, peak: float | None, liftoffs: int | None, complete: bool) -> dict:
    return {'leg': 'left', 't': t, 'liftoffs': liftoffs, 'peak_force_n': peak,
            'impact_peak_force_n': None if peak is None else 40.0,
            'max_compression_m': None, 'weight_acceptance_s': None, 'airborne_s': 0.4,
            'complete': complete, 'incomplete': None if complete else 'a gap'}


def _row(metrics: dict) -> dict:
    return {'cell': 'c', 'key': 'k', 'backend': 'ros', 'axes': {'controller': 'impedance'},
            'metrics': metrics, 'error': ''}


def test_a_complete_walk_is_summarised_as_before():
    metrics = {'steps': 2, 'fallen': False, 'complete': True, 'warnings': [],
               'max_peak_force_n': 152.2, 'liftoffs': 1,
               'strikes': [_strike(0.9, 152.2, 0, True), _strike(1.8, 151.7, 1, True)]}
    row = sweep.summarize_row(_row(metrics), AXES)
    assert row['success'] is True and row['error'] == ''
    assert row['peak_force_n'] == 152.2 and row['liftoffs'] == 1 and row['max_liftoffs'] == 1


def test_incomplete_strikes_and_an_unknown_fall_stay_out_of_the_row():
    metrics = {'steps': 3, 'fallen': None, 'complete': False, 'max_peak_force_n': 152.2,
               'liftoffs': 0,
               'warnings': ['the bag has no messages on /foot_contacts after t = 2.0 s'],
               'strikes': [_strike(0.9, 152.2, 0, True), _strike(1.8, None, None, False),
                           _strike(2.7, 190.0, 2, False)]}
    row = sweep.summarize_row(_row(metrics), AXES)
    assert row['peak_force_n'] == 152.2 and row['liftoffs'] == 0 and row['max_liftoffs'] == 0
    assert row['fallen'] is None and row['success'] is False and row['steps'] == 3
    assert row['error'].startswith('incomplete bag: the bag has no messages on /foot_contacts')
