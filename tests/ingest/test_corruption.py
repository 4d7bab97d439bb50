"""Damaged input: every case ends with the right status, what can be recovered kept, no crash."""

from __future__ import annotations

import random
import shutil
from pathlib import Path

import pyarrow.compute as pc
import pytest
from mcap.records import Channel, Message
from mcap.stream_reader import StreamReader

from ingest.api import read_source
from ingest.results import IngestOptions
from ingest.sources import SourceFormat, discover
from warehouse.lake import Warehouse

from ..conftest import run_awh
from . import logs

SKELETON_TOPIC = "/skeleton_data/incremental"


def _count_readable(path: Path) -> int:
    """Skeleton messages the mcap library itself reads from a file before it gives up."""
    count, skeleton_channels = 0, set()
    with open(path, "rb") as stream:
        try:
            for record in StreamReader(stream, validate_crcs=True).records:
                if isinstance(record, Channel) and record.topic == SKELETON_TOPIC:
                    skeleton_channels.add(record.id)
                elif isinstance(record, Message) and record.channel_id in skeleton_channels:
                    count += 1
        except Exception:  # the point is where the library stops
            pass
    return count


def _read(path: Path):
    [source] = discover([path])
    return read_source(source, IngestOptions())


@pytest.fixture(scope="module")
def intact(tmp_path_factory) -> tuple[Path, object]:
    path = logs.write_mcap_ros2(tmp_path_factory.mktemp("intact") / "log.mcap", chunk_size=2048)
    return path, _read(path)


@pytest.mark.parametrize("fraction", [0.1 * k + 0.05 for k in range(10)])
def test_truncated_mcap_keeps_every_message_before_the_cut(tmp_path: Path, intact,
                                                           fraction: float) -> None:
    path, whole = intact
    data = path.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: int(len(data) * fraction)])
    result = _read(cut)
    assert result.status == "partial"
    assert result.error
    joints = result.tables.get("skeleton_joints")
    joints = None if joints is None else logs.plain(joints)
    recovered = 0 if joints is None else joints.num_rows // 15
    assert recovered >= _count_readable(cut)
    if joints is not None:
        reference = logs.plain(whole.tables["skeleton_joints"])
        kept = reference.filter(pc.is_in(reference["log_time_ns"],
                                         value_set=pc.unique(joints["log_time_ns"])))
        order = [("log_time_ns", "ascending"), ("joint", "ascending")]
        assert joints.drop_columns(["file_id"]).sort_by(order).equals(
            kept.drop_columns(["file_id"]).sort_by(order))
    assert result.tables["raw_files"].column("status").to_pylist() == ["partial"]


def test_flipped_bytes_in_a_chunk_lose_only_that_chunk(tmp_path: Path, intact) -> None:
    path, whole = intact
    data = bytearray(path.read_bytes())
    middle = len(data) // 2
    for offset in range(middle, middle + 8):
        data[offset] ^= 0xFF
    damaged = tmp_path / "flipped.mcap"
    damaged.write_bytes(bytes(data))
    result = _read(damaged)
    assert result.status == "partial"
    total = whole.tables["skeleton_joints"].num_rows
    kept = result.tables["skeleton_joints"].num_rows
    assert 0.5 * total < kept < total


def test_empty_file(tmp_path: Path) -> None:
    path = tmp_path / "empty.mcap"
    path.write_bytes(b"")
    result = _read(path)
    assert result.status == "failed" and "empty" in result.error


def test_random_bytes_named_mcap(tmp_path: Path) -> None:
    path = tmp_path / "noise.mcap"
    path.write_bytes(random.Random(0).randbytes(5000))
    result = _read(path)
    assert result.status == "failed" and "not an MCAP" in result.error


def test_rosbag2_folder_without_metadata(tmp_path: Path) -> None:
    folder = logs.write_rosbag2(tmp_path / "bag")
    (folder / "metadata.yaml").unlink()
    [source] = discover([tmp_path])
    assert source.format is SourceFormat.UNKNOWN
    result = read_source(source, IngestOptions())
    assert result.status == "failed" and "metadata.yaml" in result.error


def test_undecodable_skeleton_message_goes_to_dead_letters(tmp_path: Path) -> None:
    from mcap.writer import Writer

    from ingest.msgs.definitions import ros2_schema_text

    path = tmp_path / "bad.mcap"
    good = logs.write_mcap_ros2(tmp_path / "good.mcap")
    with open(good, "rb") as stream:
        records = list(StreamReader(stream).records)
    skeleton_ids = {r.id for r in records if isinstance(r, Channel) and r.topic == SKELETON_TOPIC}
    payloads = [r.data for r in records
                if isinstance(r, Message) and r.channel_id in skeleton_ids][:3]
    with open(path, "wb") as stream:
        writer = Writer(stream)
        writer.start(profile="ros2", library="tests")
        schema = writer.register_schema(logs.SKELETON, "ros2msg",
                                        ros2_schema_text(logs.SKELETON).encode())
        channel = writer.register_channel(SKELETON_TOPIC, "cdr", schema)
        for k, payload in enumerate([*payloads, payloads[0][:37], b"\x00\x01\x00\x00junk"]):
            writer.add_message(channel, log_time=logs.T0 + k, data=payload, publish_time=0)
        writer.finish()
    result = _read(path)
    assert result.status == "ok"
    letters = result.tables["dead_letters"]
    assert letters.num_rows == 2
    assert set(letters.column("topic").to_pylist()) == {SKELETON_TOPIC}
    assert all(letters.column("error").to_pylist())
    assert result.tables["skeleton_joints"].num_rows == 15 * 3


def test_whole_suite_through_the_cli(tmp_path: Path, intact, warehouse: Warehouse) -> None:
    inbox = tmp_path / "inbox"
    inbox.mkdir()
    path, _ = intact
    shutil.copy(path, inbox / "good.mcap")
    data = path.read_bytes()
    (inbox / "cut.mcap").write_bytes(data[: len(data) // 2])
    (inbox / "empty.mcap").write_bytes(b"")
    (inbox / "noise.mcap").write_bytes(random.Random(1).randbytes(3000))
    folder = logs.write_rosbag2(inbox / "bag")
    (folder / "metadata.yaml").unlink()
    logs.write_rosbag1(inbox / "custom.bag", custom=True)
    result = run_awh("ingest", str(inbox), "--workers", "2",
                     "--quiet-period", "0", warehouse=warehouse.root)
    assert result.returncode == 1
    assert "Traceback" not in result.stderr
    assert result.stderr.strip().splitlines()[-1].startswith("awh: error: 3 of 6 sources failed")
    statuses = run_awh("sql", "SELECT status, count(*) AS n FROM raw_files GROUP BY status "
                       "ORDER BY status", "--format", "csv", warehouse=warehouse.root,
                       check=True).stdout.split()
    assert statuses == ['"status","n"', '"failed",3', '"ok",2', '"partial",1']
