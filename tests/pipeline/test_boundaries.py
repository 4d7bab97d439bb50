"""Transforms across partition and file boundaries (DESIGN §7).

One simulated day, recorded 07:40 to about 20:00 UTC, is read in Asia/Tokyo (UTC+9): its
recording then crosses local midnight at 15:00 UTC, and its single /tf_static message lies in
the first local date's partition. The same log is also cut into pieces at instants that line
up with nothing, as a recorder that splits by duration does. Every skeleton message must come
out in ``poses`` once, placed where the unsplit log read in UTC places it.
"""

from __future__ import annotations

import datetime as dt
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pytest
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer

from simulate.api import SimulationParams, simulate
from warehouse.lake import Warehouse

from ..conftest import invoke_awh

DAY = dt.date(2026, 12, 7)
SKELETON_TOPIC = "/skeleton_data/incremental"


def split_mcap(source: Path, folder: Path, every_s: float, offset_s: float) -> list[Path]:
    """Cut an MCAP file into ``<stem>_<index>.mcap`` pieces every ``every_s`` seconds of log
    time, the first cut ``offset_s`` after the first message (channels and schemas are
    registered again in each piece, as a recorder does; latched messages are not repeated)."""
    folder.mkdir(parents=True, exist_ok=True)
    with open(source, "rb") as handle:
        items = list(make_reader(handle).iter_messages(log_time_order=True))
    first = items[0][2].log_time
    cut_ns, every_ns = int(offset_s * 1e9), int(every_s * 1e9)
    pieces: dict[int, list] = {}
    for item in items:
        since = item[2].log_time - first
        pieces.setdefault(0 if since < cut_ns else 1 + (since - cut_ns) // every_ns,
                          []).append(item)
    paths = []
    for index, piece in enumerate(pieces[k] for k in sorted(pieces)):
        paths.append(folder / f"{source.stem}_{index}.mcap")
        with open(paths[-1], "wb") as handle:
            writer = Writer(handle, compression=CompressionType.ZSTD)
            writer.start(profile="ros2", library="test-split")
            ids: dict[int, int] = {}
            for schema, channel, message in piece:
                if channel.id not in ids:
                    schema_id = writer.register_schema(schema.name, schema.encoding,
                                                       schema.data)
                    ids[channel.id] = writer.register_channel(
                        channel.topic, channel.message_encoding, schema_id, channel.metadata)
                writer.add_message(ids[channel.id], log_time=message.log_time,
                                   data=message.data, publish_time=message.publish_time,
                                   sequence=message.sequence)
            writer.finish()
    return paths


def _count_topic(paths: list[Path], topic: str) -> int:
    total = 0
    for path in paths:
        with open(path, "rb") as handle:
            total += sum(1 for _ in make_reader(handle).iter_messages(topics=[topic]))
    return total


@pytest.fixture(scope="module")
def logs(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("sim") / "logs"
    simulate(SimulationParams(out=out, days=1, start_date=DAY, seed=27, people_per_day=30,
                              sweeps=False, state_period_s=5.0))
    return out


def _warehouse(root: Path, inbox: Path, objects: Path, time_zone: str) -> Warehouse:
    config = root.parent / f"{root.name}.toml"
    config.write_text(f'[warehouse]\ntime_zone = "{time_zone}"\n[ingest]\nworkers = 1\n')
    invoke_awh("init", "--config", str(config), warehouse=root, check=True)
    invoke_awh("ingest", "--quiet-period", "0", str(inbox), warehouse=root, check=True)
    invoke_awh("objects", "import", str(objects), "--date", "2026-12-01", warehouse=root,
            check=True)
    warehouse = Warehouse(root)
    for date in warehouse.partitions("skeleton_joints"):
        invoke_awh("transform", "--date", date.isoformat(), warehouse=root, check=True)
    return warehouse


@pytest.fixture(scope="module")
def warehouses(logs, tmp_path_factory) -> dict:
    root = tmp_path_factory.mktemp("wh")
    day_file = next((logs / "robot_1").rglob("*.mcap"))
    pieces = split_mcap(day_file, root / "inbox" / "robot_1", every_s=437.3, offset_s=211.9)
    objects = logs / "ground_truth" / "key_objects.yaml"
    return {"utc": _warehouse(root / "utc", day_file.parent, objects, "UTC"),
            "tokyo": _warehouse(root / "tokyo", root / "inbox", objects, "Asia/Tokyo"),
            "pieces": pieces, "day_file": day_file}


def _poses(warehouse: Warehouse) -> pa.Table:
    parts = []
    for date in warehouse.partitions("poses"):
        poses = warehouse.read_partition("poses", date)
        parts.append(poses.append_column("date", pa.array([date] * poses.num_rows, pa.date32())))
    return pa.concat_tables(parts)


def test_the_split_recording_crosses_local_midnight(warehouses) -> None:
    tokyo = warehouses["tokyo"]
    assert len(warehouses["pieces"]) > 50
    assert tokyo.partitions("skeleton_joints") == [DAY, DAY + dt.timedelta(days=1)]
    # /tf_static is in the first piece only, and so in the first local date's partition.
    static = [d for d in tokyo.partitions("tf")
              if pc.any(tokyo.read_partition("tf", d)["is_static"]).as_py()]
    assert static == [DAY]


def test_every_message_is_placed_once(warehouses) -> None:
    tokyo = warehouses["tokyo"]
    for date in tokyo.partitions("observations"):
        observations = tokyo.read_partition("observations", date)
        assert set(observations["status"].to_pylist()) == {"ok"}, (
            date, observations.filter(pc.equal(observations["status"], "failed"))["error"][0])
    poses = _poses(tokyo)
    messages = _count_topic(warehouses["pieces"], SKELETON_TOPIC)
    assert messages == _count_topic([warehouses["day_file"]], SKELETON_TOPIC)
    keys = pc.binary_join_element_wise(poses["obs_id"].cast(pa.string()),
                                       poses["log_time_ns"].cast(pa.string()), "/")
    assert pc.count_distinct(keys).as_py() == messages
    assert poses.num_rows == 15 * messages


def test_obs_ids_are_unique_and_a_midnight_track_is_cut_there(warehouses) -> None:
    tokyo = warehouses["tokyo"]
    ids = []
    for date in tokyo.partitions("observations"):
        observations = tokyo.read_partition("observations", date)
        ids += observations["obs_id"].to_pylist()
        assert all(f"-{date:%Y%m%d}-" in i for i in observations["obs_id"].to_pylist())
    assert len(ids) == len(set(ids))
    # A track seen on both sides of local midnight: two observations, one each side.
    by_uuid: dict[str, set[dt.date]] = {}
    for date in tokyo.partitions("observations"):
        for uuid in tokyo.read_partition("observations", date)["uuid"].to_pylist():
            by_uuid.setdefault(uuid, set()).add(date)
    assert any(len(days) == 2 for days in by_uuid.values())


def test_map_poses_match_the_unsplit_log_read_in_utc(warehouses) -> None:
    def by_message(poses: pa.Table) -> dict[tuple[int, str], np.ndarray]:
        table = poses.select(["log_time_ns", "joint", "x", "y", "z"]).to_pydict()
        return {(t, str(j)): np.array([x, y, z], float)
                for t, j, x, y, z in zip(*table.values(), strict=True)}

    utc, tokyo = by_message(_poses(warehouses["utc"])), by_message(_poses(warehouses["tokyo"]))
    assert utc.keys() == tokyo.keys()
    diff = np.array([np.nan_to_num(utc[k] - tokyo[k]) for k in utc])
    assert np.abs(diff).max() < 1e-9


def test_sql_reads_times_in_the_warehouse_zone(warehouses) -> None:
    tokyo = warehouses["tokyo"]
    observations = tokyo.read_partition("observations", DAY + dt.timedelta(days=1))
    first_ns = min(observations["start_ns"].to_pylist())
    local = dt.datetime.fromtimestamp(first_ns / 1e9, dt.UTC).astimezone(
        dt.timezone(dt.timedelta(hours=9)))
    result = invoke_awh("sql", "SELECT hour(min(start_time)) AS h, min(start_time)::DATE AS d "
                     "FROM observations WHERE date = DATE '2026-12-08'", "--format", "csv",
                     warehouse=tokyo.root, check=True)
    assert result.output.splitlines()[1] == f"{local.hour},{local.date()}"
    assert local.date() == DAY + dt.timedelta(days=1)
