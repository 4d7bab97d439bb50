"""The log readers under seeded mutation (``benchmarks.fuzz_*``), and the bugs the fuzzer found.

A few hundred mutated inputs, the same every run, over every format: none may crash, hang,
print a traceback, give a multi-line error or give a message that is not in its input (the
properties of :mod:`benchmarks.fuzzing.oracle`). Then the harness's own guarantees (the same seed
makes the same inputs; the oracle does catch an invented or doubled message; the pool does tell
a dead and a stuck worker), and one regression test per bug found, on a minimal input.
"""

from __future__ import annotations

import os
import signal
import sqlite3
import struct
import time
from collections import defaultdict
from pathlib import Path

import pyarrow as pa
import pyarrow.compute as pc
import pytest
from mcap.records import Message
from mcap.stream_reader import StreamReader
from mcap.writer import Writer
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as Rosbag2Writer

from benchmarks.fuzz import is_bad
from benchmarks.fuzzing.core import Inputs, fuzz, read_as_ingest
from benchmarks.fuzzing.oracle import STATUSES, reference_reading, violations
from benchmarks.fuzzing.pool import Dead, run_pool
from benchmarks.fuzzing.seeds import FORMATS, write_rosbag1_lz4, write_seeds
from ingest.msgs.definitions import JOINT_NAMES, ros2_schema_text, ros2_typestore
from ingest.roles import Role
from ingest.skeleton_decoder import decode_skeletons
from ingest.state_decoder import decode_state

from . import logs

SEED = 20261217
PER_FORMAT = 30


@pytest.fixture(scope="module")
def seeds(tmp_path_factory):
    return write_seeds(tmp_path_factory.mktemp("seeds"))


@pytest.fixture(scope="module")
def outcomes(seeds, tmp_path_factory) -> dict[str, list]:
    scratch = tmp_path_factory.mktemp("scratch")
    found = defaultdict(list)
    for outcome in fuzz(seeds, SEED, range(PER_FORMAT * len(FORMATS)), workers=2,
                        timeout_s=10, scratch=scratch):
        found[outcome.format].append(outcome)
    return found


@pytest.mark.parametrize("name", FORMATS)
def test_mutated_inputs_keep_every_property(outcomes, name: str) -> None:
    mine = outcomes[name]
    assert len(mine) == PER_FORMAT
    bad = [o for o in mine if is_bad(o)]
    assert not bad, "\n".join(
        f"input {o.index} ({o.target}: {'; '.join(o.mutations)}): {o.status} {o.error} "
        f"{list(o.violations)}\n{o.detail}" for o in bad)
    # The mutations reach past the front door: not every input is simply refused.
    assert any(o.status != "failed" for o in mine)


def test_the_same_seed_makes_the_same_inputs(seeds) -> None:
    first, again, other = Inputs(seeds, 5), Inputs(seeds, 5), Inputs(seeds, 6)
    for index in range(len(FORMATS)):
        assert first.mutated(index)[2:] == again.mutated(index)[2:]
    assert any(first.mutated(i)[2] != other.mutated(i)[2] for i in range(len(FORMATS)))


def test_the_oracle_catches_an_invented_or_doubled_message(seeds) -> None:
    seed = seeds["mcap_ros2_zstd"]
    result = read_as_ingest(seed.path)
    reading = reference_reading(seed, seed.path)
    assert violations(result, reading, reading, "") == []
    joints = result.tables["skeleton_joints"]
    invented = pa.concat_tables([joints, joints.slice(0, 1).set_column(
        joints.schema.get_field_index("log_time_ns"), "log_time_ns",
        pa.array([logs.T0 + 1], pa.int64()))])
    result.tables["skeleton_joints"] = invented
    assert any("not in the input" in v for v in violations(result, reading, reading, ""))
    result.tables["skeleton_joints"] = joints
    for count in result.topics.values():
        count.messages *= 2  # every message read twice
    assert any("more than the input holds" in v
               for v in violations(result, reading, reading, ""))
    assert any("traceback" in v for v in violations(result, reading, reading,
                                                    "Traceback (most recent call last):"))


def _job(index: int, note) -> int:
    note(f"started {index}")
    if index == 1:
        os.kill(os.getpid(), signal.SIGSEGV)
    if index == 2:
        time.sleep(60)
    return 2 * index


def _make_job():
    return _job


def test_the_pool_tells_a_dead_worker_and_a_stuck_one() -> None:
    results = dict(run_pool(range(5), _make_job, (), workers=2, timeout_s=3))
    assert {i: results[i] for i in (0, 3, 4)} == {0: 0, 3: 6, 4: 8}
    assert results[1] == Dead(1, "crash", "killed by SIGSEGV", "started 1")
    assert results[2] == Dead(2, "hang", "over 3 s", "started 2")


# Regression tests: each bug the fuzzer found, on a minimal input.

def _read(path: Path):
    result = read_as_ingest(path)
    assert result.status in STATUSES
    assert result.status == "ok" or (result.error and "\n" not in result.error)
    return result


@pytest.mark.parametrize("name", ["skeleton/skl_00003.txt", "robot/robot_00003.txt",
                                  "labels.txt"])
def test_leeds_file_that_is_not_utf8(tmp_path: Path, name: str) -> None:
    """Was: UnicodeDecodeError out of read_source."""
    folder = logs.write_leeds(tmp_path)
    path = folder / name
    path.write_bytes(path.read_bytes()[:10] + b"\xff" + path.read_bytes()[10:])
    result = _read(folder)
    assert result.status == "partial"
    assert Path(name).name in result.error and "UTF-8" in result.error
    frames = pc.count_distinct(result.tables["skeleton_joints"]["log_time_ns"]).as_py()
    assert frames == logs.FRAMES - (name.startswith("skeleton/"))


@pytest.mark.parametrize("line", ["time:99999999999999999999.000000001",
                                  "time:1796000000.99999999999999999999",
                                  "time:9223372036.854775808"])
def test_leeds_time_out_of_range(tmp_path: Path, line: str) -> None:
    """Was: OverflowError out of read_source (a time int64 nanoseconds cannot hold)."""
    folder = logs.write_leeds(tmp_path)
    path = folder / "skeleton" / "skl_00002.txt"
    path.write_text("\n".join([line, *path.read_text().splitlines()[1:]]) + "\n")
    result = _read(folder)
    assert result.status == "partial" and "skl_00002.txt" in result.error
    assert "out of range" in result.error


@pytest.mark.parametrize("span", ["99999999999999999999,20", "3000000000,20"])
def test_leeds_label_frame_out_of_range(tmp_path: Path, span: str) -> None:
    """Was: OverflowError or ArrowInvalid out of read_source (frames are int32)."""
    folder = logs.write_leeds(tmp_path)
    (folder / "labels.txt").write_text(f"1:wash cup:{span}\n")
    result = _read(folder)
    assert result.status == "partial" and "labels.txt" in result.error
    assert "annotations" not in result.tables


def test_leeds_clip_starting_at_a_damaged_frame_is_dated_by_its_data(tmp_path: Path) -> None:
    """Was: the clip's ``date`` was 1970-01-01 (a frame number taken for a time)."""
    folder = logs.write_leeds(tmp_path)
    (folder / "skeleton" / "skl_00005.txt").write_text("no time here\n")
    (folder / "labels.txt").write_text("1:wash cup:5,20\n")
    result = _read(folder)
    [clip] = result.tables["annotations"].to_pylist()
    assert clip["start_ns"] is None
    assert clip["date"] == result.tables["skeleton_joints"]["date"][0].as_py()


def test_rosbag1_index_record_that_fails_an_assert_in_rosbags(tmp_path: Path) -> None:
    """Was: AssertionError out of read_source (rosbags asserts the field names of the first
    index record)."""
    path = logs.write_rosbag1(tmp_path / "log.bag")
    data = bytearray(path.read_bytes())
    field = data.index(b"count=", data.index(b"op=\x04"))
    data[field + 2] = ord("x")  # "count" -> "coxnt"
    path.write_bytes(data)
    result = _read(path)
    assert (result.status, result.error) == ("failed",
                                             "rosbag1 reader refused it: AssertionError")


def test_rosbag1_corrupt_lz4_chunk(tmp_path: Path) -> None:
    """Was: RuntimeError (lz4) out of read_source."""
    path = write_rosbag1_lz4(tmp_path / "log.bag")
    data = bytearray(path.read_bytes())
    frame = data.index(b"\x04\x22\x4d\x18")  # the first chunk's lz4 frame
    data[frame + 1000 : frame + 1004] = b"\xff\xff\x00\x00"
    path.write_bytes(data)
    result = _read(path)
    assert result.status == "partial" and "LZ4F_decompress" in result.error


def _rosbag2_mcap(tmp_path: Path) -> tuple[Path, Path]:
    folder = logs.write_rosbag2(tmp_path / "bag", "mcap")
    [storage] = folder.glob("*.mcap")
    return folder, storage


@pytest.mark.parametrize("length", [2**64 - 1, 2**62])
def test_rosbag2_mcap_summary_record_of_absurd_length(tmp_path: Path, length: int) -> None:
    """Was: OverflowError or MemoryError out of read_source (rosbags hands the length to
    ``read``)."""
    folder, storage = _rosbag2_mcap(tmp_path)
    data = bytearray(storage.read_bytes())
    footer = len(data) - 8 - 29  # the Footer record, then the magic
    summary_start = struct.unpack_from("<Q", data, footer + 9)[0]
    struct.pack_into("<Q", data, summary_start + 1, length)
    storage.write_bytes(data)
    result = _read(folder)
    assert result.status == "failed" and result.error.startswith("rosbag2 reader refused it")


def test_rosbag2_mcap_corrupt_zstd_chunk(tmp_path: Path) -> None:
    """Was: backports.zstd.ZstdError out of read_source."""
    folder, storage = _rosbag2_mcap(tmp_path)
    data = bytearray(logs.write_mcap_ros2(tmp_path / "zstd.mcap").read_bytes())
    data[data.index(b"\x28\xb5\x2f\xfd") + 40] ^= 0xFF  # inside the first zstd frame
    storage.write_bytes(data)
    result = _read(folder)
    assert result.status == "partial" and "Zstandard" in result.error


def test_rosbag2_log_time_past_int64_is_skipped(tmp_path: Path) -> None:
    """Was: OverflowError out of read_source (a uint64 time into an int64 array)."""
    store = ros2_typestore()
    folder = tmp_path / "bag"
    with Rosbag2Writer(folder, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        connections = {}
        for topic, msgtype, ns, message in logs.messages(store, ros1=False)[:6]:
            if topic not in connections:
                connections[topic] = writer.add_connection(topic, msgtype, typestore=store)
            late = 2**64 - 1 if topic == "/tf" else ns
            writer.write(connections[topic], late, bytes(store.serialize_cdr(message, msgtype)))
    result = _read(folder)
    assert result.status == "partial" and "past the year 2262" in result.error
    assert "/tf" not in {t.topic for t in result.topics.values() if t.messages}
    assert result.first_time_ns == logs.T0
    assert result.tables["skeleton_joints"].num_rows > 0


@pytest.mark.parametrize("change", ["timestamp = NULL", "timestamp = 'late'", "data = NULL",
                                    "data = 'text'"])
def test_rosbag2_sqlite3_row_without_a_time_or_bytes_is_skipped(tmp_path: Path,
                                                                change: str) -> None:
    """Was: TypeError out of read_source (a NULL or text where rosbags hands on a value)."""
    folder = logs.write_rosbag2(tmp_path / "bag", "sqlite3")
    [storage] = folder.glob("*.db3")
    db = sqlite3.connect(storage)
    with db:  # drop the NOT NULL of the column: damage that SQLite itself would never write
        db.execute("PRAGMA writable_schema = ON")
        db.execute("UPDATE sqlite_master SET sql = replace(replace(sql, 'timestamp INTEGER NOT "
                   "NULL', 'timestamp INTEGER'), 'data BLOB NOT NULL', 'data BLOB') "
                   "WHERE name = 'messages'")
    db.close()
    db = sqlite3.connect(storage)
    with db:
        db.execute(f"UPDATE messages SET {change} WHERE id = 3")
    db.close()
    result = _read(folder)
    assert result.status == "partial" and "skipped 1 message(s)" in result.error
    assert result.messages == logs.expected().skeleton_messages + 18


def _serialised(msgtype: str) -> bytes:
    """The CDR bytes of the test log's first message of ``msgtype``."""
    store = ros2_typestore()
    message = next(m for _, t, _, m in logs.messages(store, ros1=False) if t == msgtype)
    return bytes(store.serialize_cdr(message, msgtype))


def test_truncated_transform_in_a_short_buffer() -> None:
    """Was: IndexError out of read_source (Cursors.doubles read at offset 0 of a buffer
    shorter than the doubles it gathered)."""
    message = _serialised("tf2_msgs/msg/TFMessage")[:36]
    state = decode_state(Role.TF, [message], ros1=False)
    assert state.failed.tolist() == [0] and len(state.message_index) == 0


@pytest.mark.parametrize("msgtype", [logs.SKELETON, "tf2_msgs/msg/TFMessage",
                                     "sensor_msgs/msg/JointState"])
def test_corrupt_sequence_count_does_not_drive_the_decoder(msgtype: str) -> None:
    """Was: a read of many seconds (a hang past the fuzzer's 10 s bound): a joint or transform
    count of up to 2**20 ran the decoders' loop over elements that many times."""
    data = bytearray(_serialised(msgtype))
    if msgtype == logs.SKELETON:  # the joint count, just before the first joint's name
        at = data.index(struct.pack("<II", 15, len(JOINT_NAMES[0]) + 1))
    elif msgtype == "tf2_msgs/msg/TFMessage":
        at = 4  # the transforms' count, right after the encapsulation header
    else:  # the names' count, just before the first name
        at = data.index(struct.pack("<I", len("ptu_pan") + 1) + b"ptu_pan") - 4
    struct.pack_into("<I", data, at, 1_000_000)
    start = time.perf_counter()
    if msgtype == logs.SKELETON:
        failed = decode_skeletons([bytes(data)], ros1=False).failed
    else:
        role = Role.TF if msgtype.startswith("tf2") else Role.JOINT_STATES
        failed = decode_state(role, [bytes(data)], ros1=False).failed
    assert failed.tolist() == [0]
    assert time.perf_counter() - start < 2.0


@pytest.mark.parametrize("chunked", [False, True])
def test_mcap_log_time_past_int64_does_not_wrap(tmp_path: Path, chunked: bool) -> None:
    source = logs.write_mcap_ros2(tmp_path / "source.mcap")
    with open(source, "rb") as stream:
        payload = next(r.data for r in StreamReader(stream).records
                       if isinstance(r, Message) and len(r.data) > 1000)  # a skeleton
    path = tmp_path / "late.mcap"
    with open(path, "wb") as stream:
        writer = Writer(stream, use_chunking=chunked)
        writer.start(profile="ros2", library="awh-tests")
        schema = writer.register_schema(logs.SKELETON, "ros2msg",
                                        ros2_schema_text(logs.SKELETON).encode())
        channel = writer.register_channel("/skeleton_data/incremental", "cdr", schema)
        writer.add_message(channel, log_time=2**64 - 1, data=payload, publish_time=0)
        writer.finish()
    result = _read(path)
    times = [t for table in result.tables.values() if "log_time_ns" in table.column_names
             for t in table["log_time_ns"].to_pylist()]
    assert all(t >= 0 for t in times)
    assert result.first_time_ns is None or result.first_time_ns >= 0
    assert result.status == "partial" and "log time is past the year 2262" in result.error
