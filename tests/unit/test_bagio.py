"""Pure bag helpers (no ROS graph): stamps, writing, validation, reading, recovery."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml

from biped_bag import bag_recover, bagio

TS = bagio.jazzy_typestore()
Time = TS.types['builtin_interfaces/msg/Time']
Header = TS.types['std_msgs/msg/Header']
JointState = TS.types['sensor_msgs/msg/JointState']
Clock = TS.types['rosgraph_msgs/msg/Clock']
DT_NS = 1_000_000


def joint_state(k: int) -> bytes:
    t = (k + 1) * DT_NS
    msg = JointState(Header(Time(t // 10**9, t % 10**9), 'base_link'), ['a', 'b'],
                     np.array([k * 1e-3, 1.0]), np.zeros(2), np.zeros(2))
    return bytes(TS.serialize_cdr(msg, JointState.__msgtype__))


def clock(k: int) -> bytes:
    t = (k + 1) * DT_NS
    return bytes(TS.serialize_cdr(Clock(Time(t // 10**9, t % 10**9)), Clock.__msgtype__))


RELIABLE = bagio.make_qos(reliability=1, durability=2, history=1, depth=100)


def write_bag(path: Path, ticks: int, *, chunk_bytes: int = bagio.MAX_CHUNK_BYTES,
              close: bool = True) -> bagio.BagWriter:
    """A bag like the recorder's: /clock and /joint_states each tick, stamped (k+1) ms."""
    writer = bagio.BagWriter(path, chunk_bytes=chunk_bytes)
    writer.add_topic('/clock', Clock.__msgtype__, [RELIABLE])
    writer.add_topic('/joint_states', JointState.__msgtype__, [RELIABLE])
    stamper = bagio.SimTimeStamper()
    for k in range(ticks):
        for topic, data in (('/clock', clock(k)), ('/joint_states', joint_state(k))):
            source = bagio.stamp_source(Clock.__msgtype__ if topic == '/clock'
                                        else JointState.__msgtype__)
            writer.write(topic, stamper(source, data), data)
    if close:
        writer.close()
    return writer


def test_cdr_stamp_is_read_from_the_leading_time_in_both_byte_orders():
    data = joint_state(1233)  # stamp 1.234 s
    assert bagio.cdr_stamp_ns(data) == 1_234_000_000
    big = bytes(TS.serialize_cdr(Clock(Time(7, 5)), Clock.__msgtype__, little_endian=False))
    assert big[1] == 0 and bagio.cdr_stamp_ns(big) == 7_000_000_005
    with pytest.raises(ValueError):
        bagio.cdr_stamp_ns(b'\x00\x01\x00\x00')


def test_stamp_source_follows_the_first_field():
    assert bagio.stamp_source('sensor_msgs/msg/JointState') == 'header'
    assert bagio.stamp_source('diagnostic_msgs/msg/DiagnosticArray') == 'header'
    assert bagio.stamp_source('rosgraph_msgs/msg/Clock') == 'clock'
    # Log's first field is a Time but wall clock, not sim time: logged at the latest clock.
    assert bagio.stamp_source('rcl_interfaces/msg/Log') == 'latest'
    assert bagio.stamp_source('std_msgs/msg/Float64MultiArray') == 'latest'
    assert bagio.stamp_source('no_such/msg/Type') == 'latest'


def test_stamper_falls_back_to_the_latest_clock():
    stamper = bagio.SimTimeStamper()
    assert stamper('latest', b'') == 0  # nothing known yet
    assert stamper('clock', clock(4)) == 5 * DT_NS
    assert stamper('latest', b'x' * 20) == 5 * DT_NS
    unset = bytes(TS.serialize_cdr(
        JointState(Header(Time(0, 0), ''), [], np.zeros(0), np.zeros(0), np.zeros(0)),
        JointState.__msgtype__))
    # a zero stamp at the start of a run is t = 0 (state 0 or its command, arriving after the
    # clock moved on); later it means "not filled in"
    assert stamper('header', unset) == 0
    assert stamper('clock', clock(199)) == 200 * DT_NS
    assert stamper('header', unset) == 200 * DT_NS
    assert stamper('header', joint_state(99)) == 100 * DT_NS


def test_written_bag_is_rosbag2_v9_mcap_and_reads_back(tmp_path):
    bag = tmp_path / 'b'
    write_bag(bag, 300)
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['version'] == 9 and meta['storage_identifier'] == 'mcap'
    assert meta['relative_file_paths'] == ['b.mcap'] and meta['message_count'] == 600
    qos = meta['topics_with_message_count'][0]['topic_metadata']['offered_qos_profiles']
    assert qos[0]['reliability'] == 'reliable' and qos[0]['depth'] == 100
    info = bagio.open_bag(bag)
    assert info.start_ns == DT_NS and info.end_ns == 300 * DT_NS
    assert {t: i.count for t, i in info.topics.items()} == {'/clock': 300, '/joint_states': 300}
    got = list(bagio.read_messages(bag, topics=['/joint_states']))
    assert [t for _, t, _ in got] == [(k + 1) * DT_NS for k in range(300)]
    assert [m.position[0] for _, _, m in got] == pytest.approx([k * 1e-3 for k in range(300)])
    raw = list(bagio.read_raw(bag))
    assert raw[0] == ('/clock', DT_NS, clock(0), 'rosgraph_msgs/msg/Clock')
    assert list(bagio.read_messages(bag, topics=['/not_there'])) == []


def test_writer_never_overwrites(tmp_path):
    (tmp_path / 'b').mkdir()
    (tmp_path / 'b' / 'notes.txt').write_text('x')
    with pytest.raises(bagio.BagError, match='exists'):
        bagio.BagWriter(tmp_path / 'b')
    (tmp_path / 'f').write_text('x')
    with pytest.raises(bagio.BagError, match='exists'):
        bagio.BagWriter(tmp_path / 'f')
    # an empty directory is a reservation (biped-walk's default name): taken, once
    (tmp_path / 'r').mkdir()
    writer = bagio.BagWriter(tmp_path / 'r')
    with pytest.raises(bagio.BagError, match='exists'):
        bagio.BagWriter(tmp_path / 'r')
    writer.close()
    with pytest.raises(ValueError, match='chunk_bytes'):
        bagio.BagWriter(tmp_path / 'c', chunk_bytes=2**21)


def _one_line(err: pytest.ExceptionInfo) -> str:
    text = str(err.value)
    assert '\n' not in text
    return text


def test_open_bag_errors_are_one_clear_line(tmp_path):
    with pytest.raises(bagio.BagError, match='no such bag') as err:
        bagio.open_bag(tmp_path / 'missing')
    _one_line(err)
    (tmp_path / 'empty').mkdir()
    with pytest.raises(bagio.BagError, match='empty or not a bag'):
        bagio.open_bag(tmp_path / 'empty')
    garbage = tmp_path / 'garbage.bin'
    garbage.write_bytes(os.urandom(100))
    with pytest.raises(bagio.BagError, match='not a bag directory'):
        bagio.open_bag(garbage)

    good = tmp_path / 'good'
    write_bag(good, 50)
    bad_meta = tmp_path / 'bad_meta'
    shutil.copytree(good, bad_meta)
    (bad_meta / 'metadata.yaml').write_text('{[: not yaml')
    with pytest.raises(bagio.BagError, match='corrupt metadata') as err:
        bagio.open_bag(bad_meta)
    _one_line(err)

    trunc = tmp_path / 'trunc'
    shutil.copytree(good, trunc)
    mcap = trunc / 'good.mcap'
    os.truncate(mcap, mcap.stat().st_size // 2)
    with pytest.raises(bagio.BagError, match='truncated.*biped-bag-recover'):
        bagio.open_bag(trunc)

    junk = tmp_path / 'junk'
    shutil.copytree(good, junk)
    (junk / 'good.mcap').write_bytes(os.urandom(5000))
    with pytest.raises(bagio.BagError, match='not an MCAP file'):
        bagio.open_bag(junk)

    interrupted = tmp_path / 'interrupted'
    shutil.copytree(good, interrupted)
    (interrupted / 'metadata.yaml').unlink()
    with pytest.raises(bagio.BagError, match='interrupted.*biped-bag-recover'):
        bagio.open_bag(interrupted)

    nothing = tmp_path / 'nothing'
    bagio.BagWriter(nothing).close()
    with pytest.raises(bagio.BagError, match='no messages'):
        bagio.open_bag(nothing)
    assert bagio.open_bag(nothing, require_messages=False).message_count == 0


def test_corrupt_chunk_surfaces_as_bag_error_while_reading(tmp_path):
    bag = tmp_path / 'c'
    write_bag(bag, 2000, chunk_bytes=8192)
    mcap = bag / 'c.mcap'
    data = bytearray(mcap.read_bytes())
    mid = len(data) // 2
    data[mid:mid + 2000] = os.urandom(2000)  # footer and magic intact, a chunk destroyed
    mcap.write_bytes(bytes(data))
    with pytest.raises(bagio.BagError) as err:
        for _ in bagio.read_messages(bag):
            pass
    _one_line(err)


def test_chunks_reach_the_disk_while_recording_and_a_killed_bag_recovers(tmp_path):
    """What a SIGKILL leaves: the file as the open writer has written it so far."""
    bag = tmp_path / 'live'
    writer = write_bag(bag, 3000, chunk_bytes=16384, close=False)
    # 3000 ticks * ~160 B: ~29 chunks of 16 KiB are closed and flushed, one is pending.
    killed = tmp_path / 'killed'
    killed.mkdir()
    shutil.copy(bag / 'live.mcap', killed / 'killed.mcap')
    writer.close()
    size = (killed / 'killed.mcap').stat().st_size
    assert size > 0.9 * (bag / 'live.mcap').stat().st_size - 2 * 16384

    report = bag_recover.recover(killed)
    assert report.kept_original == killed / 'killed.mcap.truncated'
    info = bagio.open_bag(killed)
    assert info.version == 9
    complete = list(bagio.read_raw(bag))
    recovered = list(bagio.read_raw(killed))
    # All but the tail: an exact prefix of what was written, missing at most the last chunk.
    assert recovered == complete[:len(recovered)]
    lost = len(complete) - len(recovered)
    assert 0 < lost <= 16384 // 150 + 2
    assert report.message_count == len(recovered)
    qos = info.topics['/joint_states'].offered_qos
    assert qos and qos[0].depth == 100  # offered QoS survives recovery


def test_recover_cli_to_a_new_directory_and_refusals(tmp_path, capsys):
    bag = tmp_path / 'k'
    writer = write_bag(bag, 1500, chunk_bytes=4096, close=False)
    writer.abort()  # file closed without summary, as after a crash
    out = tmp_path / 'fixed'
    assert bag_recover.main([str(bag), '--output', str(out)]) == 0
    assert 'messages on 2 topics' in capsys.readouterr().out
    assert bagio.open_bag(out).message_count > 2500
    assert not (bag / 'metadata.yaml').exists()  # the damaged bag is left as it was
    assert bag_recover.main([str(out)]) == 0
    assert 'nothing to do' in capsys.readouterr().out
    (tmp_path / 'e').mkdir()
    assert bag_recover.main([str(tmp_path / 'e')]) == 1
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and 'found 0' in err
    (tmp_path / 'g').mkdir()
    (tmp_path / 'g' / 'g.mcap').write_bytes(b'garbage' * 10)
    assert bag_recover.main([str(tmp_path / 'g')]) == 1
    err = capsys.readouterr().err
    assert 'g.mcap: not an MCAP file (bad magic)' in err and err.count('\n') == 1


def test_recovery_stops_at_a_corrupt_chunk(tmp_path):
    bag = tmp_path / 'r'
    writer = write_bag(bag, 2000, chunk_bytes=8192, close=False)
    writer.abort()
    mcap = bag / 'r.mcap'
    data = bytearray(mcap.read_bytes())
    # Destroy the compression-name length field of a chunk near the middle.
    pos = len(data) // 2
    idx = data.index(b'\x06', pos)  # a chunk opcode (or data that looks like one)
    data[idx + 1:idx + 30] = b'\xff' * 29
    mcap.write_bytes(bytes(data))
    report = bag_recover.recover(bag)
    assert 0 < report.message_count < 4000
    got = list(bagio.read_raw(bag))
    assert [t for _, t, _, _ in got] == sorted(t for _, t, _, _ in got)


def test_reading_what_open_bag_returned_reads_the_same_messages(tmp_path):
    bag = tmp_path / 'b'
    write_bag(bag, 50)
    info = bagio.open_bag(bag)
    assert list(bagio.read_raw(info)) == list(bagio.read_raw(bag))
    assert [t for _, t, _ in bagio.read_messages(info, ['/clock'])] == \
        [t for _, t, _ in bagio.read_messages(bag, ['/clock'])]


def test_metadata_is_parsed_by_libyaml_into_what_the_python_parser_gives(tmp_path):
    from biped_common import yaml_load
    assert yaml_load.SAFE_LOADER is yaml.CSafeLoader   # the pinned PyYAML wheel has libyaml
    bag = tmp_path / 'b'
    write_bag(bag, 5)
    text = (bag / 'metadata.yaml').read_text()
    assert yaml_load.safe_load(text) == yaml.safe_load(text)
    with pytest.raises(yaml.YAMLError):   # safe: no Python objects from a file
        yaml_load.safe_load('!!python/object/apply:os.system ["true"]')


def test_messages_decode_as_rosbags_anyreader_decodes_them_with_the_types_parsed_once(tmp_path):
    from rosbags.highlevel import AnyReader
    bag = tmp_path / 'b'
    write_bag(bag, 20)
    mine = list(bagio.read_messages(bag))
    with AnyReader([bag]) as reader:   # the types from the bag's definitions at each open
        theirs = [(c.topic, t, reader.deserialize(raw, c.msgtype))
                  for c, t, raw in reader.messages()]
    assert len(mine) == len(theirs) == 40
    for (topic, t, msg), (topic_b, t_b, msg_b) in zip(mine, theirs):
        assert (topic, t) == (topic_b, t_b)
        assert type(msg).__msgtype__ == type(msg_b).__msgtype__
        assert repr(msg) == repr(msg_b)
    before = bagio.definition_typestore.cache_info()
    assert list(bagio.read_messages(bag, ['/joint_states']))
    after = bagio.definition_typestore.cache_info()
    assert after.misses == before.misses and after.hits > before.hits


def test_a_definition_with_another_hash_or_in_idl_makes_its_own_store():
    store = bagio.jazzy_typestore()
    msgdef = store.generate_msgdef(Clock.__msgtype__, ros_version=2)[0]
    digest = store.hash_rihs01(Clock.__msgtype__)
    fmt = bagio.MessageDefinitionFormat
    ours = bagio.definition_typestore(Clock.__msgtype__, fmt.MSG, msgdef, digest)
    assert ours is not store and ours.hash_rihs01(Clock.__msgtype__) == digest
    with pytest.raises(bagio.TypesysError, match='hash mismatch'):
        bagio.definition_typestore(Clock.__msgtype__, fmt.MSG, msgdef, 'RIHS01_' + '0' * 64)
    assert bagio.definition_typestore('a/msg/B', fmt.NONE, '', '') is store
    idl = 'module t_msgs { module msg { struct P { double x; }; }; };\n'
    sep = '=' * 80 + '\n'
    for text in (idl, f'{sep}IDL: t_msgs/msg/P\n{idl}'):
        idl_store = bagio.definition_typestore('t_msgs/msg/P', fmt.IDL, text, '')
        data = b'\x00\x01\x00\x00' + np.float64(2.5).tobytes()
        assert idl_store.deserialize_cdr(data, 't_msgs/msg/P').x == 2.5
