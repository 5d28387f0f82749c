"""The margins table of a step map: contiguous from level ground, no bounce and no fall."""

import pytest

from biped_bringup.sweep_margins import holds, margins_table, step_margins


def _row(ctl, h, fallen=False, bounces=0, speed=0.25, error=''):
    return {'controller': ctl, 'step_height_m': h, 'touchdown_speed_m_s': speed,
            'fallen': fallen, 'bounces': bounces, 'error': error}


def test_holds_needs_a_result_no_fall_a_strike_and_no_bounce():
    assert holds(_row('a', 0.0))
    assert not holds(_row('a', 0.0, fallen=True))
    assert not holds(_row('a', 0.0, bounces=1))
    assert holds(_row('a', 0.0, bounces=1), allow_bounce=True)
    assert not holds({**_row('a', 0.0), 'fallen': None, 'error': 'not run'})
    assert holds({**_row('a', 0.0), 'steps': 3})
    for allow in (False, True):   # never struck: nothing shows its footing
        assert not holds({**_row('a', 0.0), 'steps': 0}, allow_bounce=allow)
        assert not holds({**_row('a', 0.0), 'steps': 0.0}, allow_bounce=allow)   # csv


def test_margins_stop_at_the_first_failure_from_level_ground():
    rows = [_row('imp', h / 100) for h in (-3, -2, -1, 0, 1, 2, 3)]
    rows[0] = _row('imp', -0.03, fallen=True)      # -3 cm falls
    rows[5] = _row('imp', 0.02, bounces=1)         # +2 cm bounces, +3 cm holds again
    rows.append(_row('imp', 0.01, fallen=True, speed=0.5))   # another speed: ignored
    rows += [_row('ct', h / 100, fallen=True) for h in (-1, 0, 1)]
    (imp, ct) = step_margins(rows, 0.25)
    assert (imp.controller, imp.down_m, imp.up_m) == ('imp', -0.02, 0.01)
    assert (imp.first_fail_down_m, imp.first_fail_up_m) == (-0.03, 0.02)
    assert ct.down_m is None and ct.up_m is None
    table = margins_table([imp, ct], 0.25)
    assert '| imp | -2.0 cm (next -3.0 cm) | +1.0 cm (next +2.0 cm) |' in table
    assert '| ct | none (level ground fails) | none |' in table
    (imp_nf, _ct) = step_margins(rows, 0.25, allow_bounce=True)   # the bounce at +2 cm is ok
    assert (imp_nf.down_m, imp_nf.up_m, imp_nf.first_fail_up_m) == (-0.02, 0.03, None)
    both = margins_table([imp, ct], 0.25, [imp_nf, _ct])
    assert '| imp | -2.0 cm (next -3.0 cm) | +1.0 cm (next +2.0 cm) | -2.0 cm (next -3.0 cm) | ' \
        '+3.0 cm (next –) |' in both


def test_a_map_that_holds_to_its_ends_has_no_first_failure():
    (m,) = step_margins([_row('imp', h / 100) for h in (-1, 0, 1)], 0.25)
    assert (m.down_m, m.up_m, m.first_fail_down_m, m.first_fail_up_m) == (-0.01, 0.01, None,
                                                                          None)


def test_no_cell_at_that_speed_is_an_error():
    with pytest.raises(ValueError, match='0.3'):
        step_margins([_row('imp', 0.0)], 0.3)


def test_the_table_from_a_summary_csv(tmp_path, capsys):
    from biped_bringup.sweep_margins import main
    (tmp_path / 'summary.csv').write_text(
        'cell,controller,step_height_m,touchdown_speed_m_s,fallen,bounces,error\n'
        'a,imp,-0.005,0.25,False,0,\n'
        'b,imp,0.0,0.25,False,0,\n'
        'c,imp,0.005,0.25,True,1,\n'
        'd,imp,0.01,0.25,,,not run: the sweep was stopped\n')
    assert main([str(tmp_path)]) == 0
    assert '| imp | -0.5 cm (next –) | +0.0 cm (next +0.5 cm) |' in capsys.readouterr().out
    assert main([str(tmp_path / 'nowhere')]) == 2
