"""biped-walk in realtime mode reports the simulator's missed deadlines: on the terminal, in
``--json`` and in run.yaml, read from the simulator's summary file
(``biped_bringup.walk.realtime_summary``)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import yaml

from biped_bringup.walk import REALTIME_JSON_KEYS, realtime_line, realtime_summary
from biped_sim.supervisor import RunSummary
from ros_helpers import patient_sets

BIN = Path(sys.executable).parent

_COMMON = dict(end='finished', exit_code=0, sim_time_s=6.0, wall_s=6.01, command_losses=1,
               fallback_steps=12, recoveries=1, rejected_commands=0, stale_commands=2,
               topic_collisions=0, joint_limit_steps=0, body_contact_steps=0)
LOCKSTEP = RunSummary(mode='lockstep', steps=1000, **_COMMON).to_dict()
REALTIME = RunSummary(mode='realtime', steps=6000, missed_deadlines=441,
                      missed_deadline_percent=7.4, held_steps=429, overruns=3, paced_steps=6000,
                      paced_wall_s=6.002, **_COMMON).to_dict()


def test_the_summary_is_read_from_the_simulators_summary_data():
    # through JSON, as biped-walk reads the simulator's summary_file
    assert realtime_summary(json.loads(json.dumps(REALTIME))) == {
        'steps': 6000, 'missed_deadlines': 441, 'missed_deadline_percent': 7.4,
        'held_steps': 429, 'overruns': 3}
    assert realtime_summary(LOCKSTEP) is None
    assert realtime_summary({}) is None


def test_the_terminal_line_points_at_the_composed_loop_only_when_it_would_help():
    summary = realtime_summary(REALTIME)
    line = realtime_line(summary, composed=False)
    assert line.startswith('biped-walk: realtime: 441 of 6000 steps missed their deadline '
                           '(7.4 %; 429 on the last command held), overruns 3')
    assert '--composed' in line
    assert '--composed' not in realtime_line(summary, composed=True)
    clean = {**summary, 'missed_deadlines': 0, 'missed_deadline_percent': 0.0, 'held_steps': 0}
    assert '--composed' not in realtime_line(clean, composed=False)


def test_a_realtime_walk_reports_its_deadlines(tmp_path):
    from biped_common.dds import allocate_domain_id, isolated_env
    bag = tmp_path / 'rt'
    proc = subprocess.run(
        [str(BIN / 'biped-walk'), '--sim-mode', 'realtime', '--duration', '1', '--bag',
         str(bag), '--json', '--quiet', *patient_sets()],
        env=isolated_env(allocate_domain_id()), capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    out = json.loads(proc.stdout)
    counts = {key: out[key] for key in REALTIME_JSON_KEYS}
    assert 0 <= counts['held_steps'] <= counts['missed_deadlines'] <= 1000, counts
    assert counts['missed_deadline_percent'] == round(counts['missed_deadlines'] / 10, 1)
    assert 'biped-walk: realtime: ' in proc.stderr
    assert f"{counts['missed_deadlines']} of 1000 steps missed" in proc.stderr
    run = yaml.safe_load((bag / 'run.yaml').read_text())
    assert run['sim_mode'] == 'realtime'
    assert {key: run['realtime'][key] for key in REALTIME_JSON_KEYS} == counts
    assert run['realtime']['steps'] == 1000
