"""biped-plot on incomplete bags follows biped-analyze's rules (pure: no ROS processes): phases
and strikes recomputed when missing, the time ranges without data shaded on the time axes,
strikes overlapping them marked incomplete, a warning line per problem, exit 3. The damaged bags
are copies of a short complete bag (damaged_bags.base_bag: 3 strikes, the last cut by the run's
end)."""

from __future__ import annotations

import matplotlib
import pytest
from damaged_bags import DAMAGED_GROUP, base_bag, read_base, rewrite, zero_chunk_and_recover

from biped_analysis import figures as F
from biped_analysis import plot
from biped_analysis.analyze import checked_strikes
from biped_bag.bagio import read_messages
from biped_common import topics
from biped_common.cli import EXIT_INCOMPLETE

matplotlib.use('Agg')

pytestmark = DAMAGED_GROUP


@pytest.fixture(scope='module')
def raw():
    return read_base()


@pytest.fixture(scope='module')
def recorded_strikes() -> list[tuple[str, float]]:
    return [(leg, t) for _topic, _t, msg in read_messages(base_bag(), [topics.HEEL_STRIKE])
            for leg, t, _load in checked_strikes(msg)]


def test_a_lost_chunk_is_shaded_and_its_strike_marked(raw, recorded_strikes, tmp_path,
                                                      capsys):
    bag = rewrite(raw, tmp_path / 'bag', ref=base_bag())
    t1 = recorded_strikes[0][1]
    start, end = zero_chunk_and_recover(bag, t1 + 0.01)
    capsys.readouterr()
    warnings: list[str] = []
    run = plot.load_run(bag, warnings.append)
    assert run.complete is False
    assert len(run.gaps) == 1
    a, b = run.gaps[0]
    assert a <= start * 1e-9 and b >= end * 1e-9 and b - a < 0.1   # a tick may span chunks
    assert [(s.leg, s.t) for s in run.strikes] == recorded_strikes
    assert [s.complete for s in run.strikes] == [False, True, False]
    assert 'overlaps the gap' in run.strikes[0].incomplete
    assert 'run ended' in run.strikes[-1].incomplete   # the run's own end: no warning
    assert warnings[0].startswith(f'{bag}: the bag has no messages on /foot_contacts, ')
    assert warnings[1].startswith(f'{bag}: strike 1 (left, t = {t1:.3f} s) incomplete: ')
    assert len(warnings) == 2

    fig3 = F.figure_foot_heights(run)
    assert 'no data in the bag' in fig3.axes[0].get_legend_handles_labels()[1]
    forces = F.figure_strike_forces(run)
    titles = [ax.get_title() for ax in forces.axes]
    assert 'incomplete' in titles[0] and 'peak' not in titles[0]
    assert 'peak' in titles[1] and 'incomplete' not in titles[1]
    impact = F.figure_impact(run, 1)
    notes = [t.get_text() for ax in impact.axes for t in ax.texts]
    assert 'incomplete: its window overlaps missing data (hatched)' in notes
    # no line is drawn across the gap: a NaN inside it breaks each curve
    t_lines = [ln.get_xdata() for ax in impact.axes[:2] for ln in ax.get_lines()
               if len(ln.get_xdata()) > 10]
    assert t_lines and all(any(a < x < b for x in xs) for xs in t_lines)
    assert all(any(y != y for y in ln.get_ydata()) for ax in impact.axes[:2]
               for ln in ax.get_lines() if len(ln.get_xdata()) > 10)
    # --compare's peak bars leave the incomplete strikes out
    cmp = F.figure_compare(run, run, 2)
    bars = cmp.axes[-1].patches
    heights = [p.get_height() for p in bars]
    assert sum(h != h for h in heights) == 4      # NaN: strikes 1 and 3 of both runs
    assert 'incomplete strikes 1, 3 left out' in ' '.join(
        t.get_text() for t in cmp.axes[-1].texts)

    out = tmp_path / 'figs'
    assert plot.main([str(bag), '--out', str(out)]) == EXIT_INCOMPLETE
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 2 and all(ln.startswith('biped-plot: warning: ') for ln in err)
    assert (out / 'fig3_foot_heights.png').is_file()


def test_missing_phases_and_strikes_are_recomputed(raw, recorded_strikes, tmp_path):
    """biped-plot drew a bag without /gait_phase and /heel_strike without phases and strikes;
    now they are the detector's, the same as the node's."""
    bag = rewrite(raw, tmp_path / 'bag', ref=base_bag(),
                  drop=(topics.GAIT_PHASE, topics.HEEL_STRIKE))
    warnings: list[str] = []
    run = plot.load_run(bag, warnings.append)
    assert warnings == [f'{bag}: no /gait_phase, /heel_strike in the bag: phases and strikes '
                        "recomputed from /foot_contacts (the gait-phase detector, the run's "
                        'parameters)']
    assert [(s.leg, s.t) for s in run.strikes] == recorded_strikes
    assert run.complete is False and run.gaps == ()
    assert [s.complete for s in run.strikes] == [True] * 2 + [False]
    assert len(run.t_phase) == 2751 and set(run.phase.ravel()) == {0, 1, 2}
