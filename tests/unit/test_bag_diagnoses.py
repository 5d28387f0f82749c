"""What a bag that cannot be read is called: a non-ROS MCAP is named as one (not "interrupted",
with a recovery that then fails), a chunk checksum mismatch points to the recovery tool."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from mcap.writer import Writer

from biped_bag import bag_recover, bagio

from test_bagio import write_bag


def _json_mcap(bag: Path, with_schema: bool = True) -> None:
    """A valid, complete MCAP as a non-ROS tool writes it: JSON messages, no metadata.yaml."""
    bag.mkdir()
    with (bag / f'{bag.name}.mcap').open('wb') as f:
        writer = Writer(f)
        writer.start(profile='', library='test')
        schema = writer.register_schema(
            'Point', 'jsonschema', json.dumps({'type': 'object'}).encode()) if with_schema else 0
        channel = writer.register_channel('/points', 'json', schema)
        for k in range(100):
            writer.add_message(channel, k * 1000, json.dumps({'x': k}).encode(), k * 1000)
        writer.finish()


def _one_line(text: str) -> str:
    assert text.count('\n') <= 1 and 'Traceback' not in text, text
    return text


@pytest.mark.parametrize('with_schema', [True, False])
def test_a_json_mcap_is_not_a_ros2_bag_and_not_interrupted(tmp_path, capsys, with_schema):
    bag = tmp_path / 'j'
    _json_mcap(bag, with_schema)
    with pytest.raises(bagio.BagError) as err:
        bagio.open_bag(bag)
    text = _one_line(str(err.value))
    assert 'not a ROS 2 bag' in text and "'/points'" in text
    assert "message encoding 'json'" in text
    assert 'interrupted' not in text and 'biped-bag-recover' not in text
    # the recovery tool says the same, and writes nothing
    before = sorted(p.name for p in tmp_path.rglob('*'))
    assert bag_recover.main([str(bag)]) == 1
    err_line = _one_line(capsys.readouterr().err)
    assert 'not a ROS 2 bag' in err_line and "'json'" in err_line
    assert sorted(p.name for p in tmp_path.rglob('*')) == before


def test_a_cut_off_ros_bag_is_still_called_interrupted(tmp_path):
    bag = tmp_path / 'k'
    write_bag(bag, 2000, chunk_bytes=4096, close=False).abort()   # killed: no summary
    with pytest.raises(bagio.BagError, match='the recording was interrupted; recover it'):
        bagio.open_bag(bag)


def test_chunk_checksum_mismatch_points_to_the_recovery_tool(tmp_path, capsys):
    bag = tmp_path / 'c'
    write_bag(bag, 3000, chunk_bytes=8192)
    complete = list(bagio.read_raw(bag))
    mcap = bag / 'c.mcap'
    data = bytearray(mcap.read_bytes())
    # a byte inside the payload of a chunk in the middle (uncompressed: the records as is)
    pos = data.index(b'/joint_states') + len(data) // 2
    pos = data.index(b'base_link', pos)
    data[pos] ^= 0xFF
    mcap.write_bytes(bytes(data))
    with pytest.raises(bagio.BagError) as err:
        list(bagio.read_raw(bag))
    text = _one_line(str(err.value))
    assert 'checksum mismatch' in text.lower()
    assert f'biped-bag-recover salvages the rest: biped-bag-recover {bag}' in text
    # and it does: every message but those of the damaged chunk
    out = tmp_path / 'fixed'
    assert bag_recover.main([str(bag), '--output', str(out)]) == 0
    assert '1 corrupt chunk' in capsys.readouterr().out
    kept = list(bagio.read_raw(out))
    assert 0 < len(complete) - len(kept) <= 8192 // 60
    assert set(kept) < set(complete)
