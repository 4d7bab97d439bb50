"""`awh ingest` end to end: counts that match an independent count, skips, --force, workers."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from warehouse.lake import Warehouse

from ..conftest import run_awh
from . import logs


def _sql(warehouse: Warehouse, query: str) -> list[dict]:
    return json.loads(run_awh("sql", query, "--format", "json", warehouse=warehouse.root,
                              check=True).stdout)


def _independent_joint_count(paths: list[Path]) -> int:
    """Joints counted by the mcap library's own reader and ros2 decoder."""
    total = 0
    for path in paths:
        with open(path, "rb") as stream:
            reader = make_reader(stream, decoder_factories=[DecoderFactory()])
            for _, _, _, message in reader.iter_decoded_messages(
                    topics=["/skeleton_data/incremental"]):
                total += len(message.joints)
    return total


def test_count_matches_and_duplicates_are_skipped(tmp_path: Path, warehouse: Warehouse) -> None:
    logs_dir = tmp_path / "logs"
    logs_dir.mkdir()
    first = logs.write_mcap_ros2(logs_dir / "a.mcap")
    second = logs.write_mcap_ros2(logs_dir / "b.mcap", chunk_size=100_000)
    result = run_awh("ingest", str(logs_dir), "-j", "2",
                     "--quiet-period", "0", warehouse=warehouse.root, check=True)
    assert "ingested 2 sources (2 ok)" in result.stdout
    [row] = _sql(warehouse, "SELECT count(*) AS n FROM skeleton_joints")
    assert row["n"] == _independent_joint_count([first, second])

    shutil.copy(first, tmp_path / "renamed.mcap")
    again = run_awh("ingest", str(tmp_path / "renamed.mcap"),
                    "--quiet-period", "0", warehouse=warehouse.root,
                    check=True)
    assert "skipped" in again.stdout and "already ingested as" in again.stdout
    [row] = _sql(warehouse, "SELECT count(*) AS n FROM skeleton_joints")
    assert row["n"] == _independent_joint_count([first, second])

    forced = run_awh("ingest", str(first), "--force",
                     "--quiet-period", "0", warehouse=warehouse.root, check=True)
    assert "1 ok" in forced.stdout
    [row] = _sql(warehouse, "SELECT count(*) AS n, count(DISTINCT file_id) AS files "
                            "FROM skeleton_joints")
    assert row == {"n": _independent_joint_count([first, second]), "files": 2}
    runs = _sql(warehouse, "SELECT stage, status, input_fingerprint FROM runs ORDER BY started")
    assert [r["stage"] for r in runs] == ["ingest"] * 3
    assert all(r["status"] == "ok" and r["input_fingerprint"] for r in runs)


def test_worker_count_does_not_change_the_tables(tmp_path: Path) -> None:
    logs_dir = tmp_path / "logs"
    logs_dir.mkdir()
    logs.write_mcap_ros2(logs_dir / "a.mcap")
    logs.write_rosbag1(logs_dir / "b.bag")
    logs.write_leeds(logs_dir / "leeds")
    contents = []
    for workers in ("1", "2"):
        root = tmp_path / f"wh{workers}"
        run_awh("init", warehouse=root, check=True)
        run_awh("ingest", str(logs_dir), "-j", workers,
                "--quiet-period", "0", warehouse=root, check=True)
        wh = Warehouse(root)
        contents.append({
            table: sorted(p.name for date in wh.partitions(table)
                          for p in wh.partition_files(table, date))
            for table in ("skeleton_joints", "tf", "annotations", "raw_files")})
        contents[-1]["rows"] = _sql(wh, "SELECT file_id, joint, x FROM skeleton_joints "
                                        "ORDER BY ALL")
    assert contents[0] == contents[1]


def test_missing_path_is_one_line(warehouse: Warehouse, tmp_path: Path) -> None:
    result = run_awh("ingest", str(tmp_path / "nope"), warehouse=warehouse.root)
    assert result.returncode == 1
    assert result.stderr.strip().count("\n") == 0 and "does not exist" in result.stderr
