"""The inbox as files really arrive: temporary names and fresh files wait, a copy that resumes
during the read is discarded, and a source that grows at its path supersedes what was read of
it before, so that its messages are in ``skeleton_joints`` exactly once."""

from __future__ import annotations

import datetime as dt
import os
import re
import shutil
import threading
import time
from pathlib import Path

import pyarrow as pa
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from ingest.arrivals import (
    CHANGED_DURING_READ,
    TEMPORARY_REASON,
    FileStat,
    changed_during_read,
    is_temporary_name,
    quiet_wait_reason,
)
from pipeline.cli_summaries import night_lines
from pipeline.config import Config, config_from_dict, to_toml, with_quiet_period
from pipeline.errors import ConfigError
from pipeline.executor import ExecutorSpec
from pipeline.ingest import IngestSummary, run_ingest
from pipeline.ingest_worker import SourceOutcome
from pipeline.nightly import NightFailedError, NightSummary, run_night
from pipeline.objects import import_manual_objects
from pipeline.workspace import stage_run
from simulate.api import SimulationParams, simulate
from warehouse.lake import Warehouse

from ..conftest import run_awh
from ..ingest import logs

DAY = dt.datetime.fromtimestamp(logs.T0 // 10**9, dt.UTC).date()  # the recording's day
HOUR_AGO_S = 3600


@pytest.fixture(scope="module")
def recording(tmp_path_factory) -> Path:
    """A real MCAP (mcap_ros2's writer) of 80 skeleton messages in small chunks, so that any
    first part of its bytes holds some whole messages."""
    return logs.write_mcap_ros2(tmp_path_factory.mktemp("logs") / "recording.mcap",
                                chunk_size=2048)


def _shifted_copy(source: Path, path: Path, days: int) -> Path:
    """``source`` written again with every log time ``days`` later: a recording of another
    day (rows in another date partition)."""
    return logs.rewrite_mcap(source, path, shift_ns=days * 86_400 * 10**9, chunk_size=2048)


def _copy_in_pieces(source: Path, path: Path, pieces: int, pause_s: float,
                    stall_s: float) -> threading.Thread:
    """Start copying ``source`` to ``path`` in ``pieces`` writes, ``pause_s`` apart and
    ``stall_s`` after the middle one, in a thread (returned, started)."""
    data = source.read_bytes()
    step = -(-len(data) // pieces)

    def copy() -> None:
        with open(path, "wb") as out:
            for k in range(pieces):
                out.write(data[k * step:(k + 1) * step])
                out.flush()
                time.sleep(stall_s if k == pieces // 2 - 1 else pause_s)

    writer = threading.Thread(target=copy)
    writer.start()
    return writer


def _age(path: Path, seconds: float = HOUR_AGO_S) -> None:
    """Set the modification time of ``path`` (every file, for a folder) ``seconds`` ago."""
    when = time.time() - seconds
    for file in [path, *path.rglob("*")] if path.is_dir() else [path]:
        os.utime(file, (when, when))


def _ingest(warehouse: Warehouse, paths: list[Path], quiet_period_s: float | None = None
            ) -> IngestSummary:
    config = with_quiet_period(Config(), quiet_period_s)
    with stage_run(warehouse, "ingest", refresh_catalog=False) as run:
        # Serial, in this process: no pool of workers to start for a handful of small files.
        return run_ingest(run, config, paths, executor=ExecutorSpec(workers=1))


def _by_path(summary: IngestSummary) -> dict[str, SourceOutcome]:
    return {Path(o.path).name: o for o in summary.outcomes}


def _table(warehouse: Warehouse, table: str) -> pa.Table:
    parts = [warehouse.read_partition(table, d) for d in warehouse.partitions(table)]
    return pa.concat_tables(parts) if parts else pa.table({})


def _mcap_counts(path: Path) -> tuple[int, int]:
    """(skeleton messages, joints) of an MCAP, read by the mcap library's own reader and
    ros2 decoder, independently of our ingest."""
    with open(path, "rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        topics = [c.topic for c in summary.channels.values()
                  if summary.schemas[c.schema_id].name.endswith("Skeleton")]
        messages = sum(1 for _ in reader.iter_messages(topics=topics))
        joints = sum(len(decoded.joints)
                     for *_, decoded in reader.iter_decoded_messages(topics=topics))
    return messages, joints


def _skeleton_counts(warehouse: Warehouse) -> tuple[int, int, int]:
    """(rows, distinct (topic, log time, uuid, joint) rows, distinct messages) in the lake."""
    table = _table(warehouse, "skeleton_joints")
    if not table.num_rows:
        return 0, 0, 0
    keys = table.select(["topic", "log_time_ns", "uuid", "joint"]).cast(pa.schema([
        ("topic", pa.string()), ("log_time_ns", pa.int64()), ("uuid", pa.string()),
        ("joint", pa.string())]))
    distinct_rows = keys.group_by(keys.column_names).aggregate([]).num_rows
    distinct_messages = keys.group_by(["topic", "log_time_ns", "uuid"]).aggregate([]).num_rows
    return table.num_rows, distinct_rows, distinct_messages


def _assert_exactly_once(warehouse: Warehouse, complete: Path, at: Path) -> None:
    messages, joints = _mcap_counts(complete)
    assert messages > 0
    assert _skeleton_counts(warehouse) == (joints, joints, messages)
    raw = _table(warehouse, "raw_files")
    assert raw.num_rows == 1 and raw.column("path").to_pylist() == [str(at)]
    assert set(_table(warehouse, "skeleton_joints").column("file_id").to_pylist()) == \
        set(raw.column("file_id").to_pylist())


def test_temporary_names() -> None:
    for name in ("x.mcap.part", "x.mcap.tmp", "x.mcap.active", "x.mcap.crdownload",
                 "x.mcap.partial", "X.MCAP.PART", ".x.mcap.Ab12Cd", ".hidden"):
        assert is_temporary_name(name), name
    for name in ("x.mcap", "robot_1_2026-12-07.mcap", "partial.mcap", "x.bag", "tmp"):
        assert not is_temporary_name(name), name


def test_quiet_period_and_changes_during_read_are_decided_from_stats() -> None:
    now = 1_800_000_000 * 10**9
    stats = (FileStat("a", 10, now - 3 * 10**9), FileStat("b", 10, now - 60 * 10**9))
    assert quiet_wait_reason(stats, now, 30.0) == \
        "changed 3 s ago (ingest.quiet_period_s = 30): left for a later run"
    assert quiet_wait_reason(stats, now, 3.0) is None
    assert quiet_wait_reason(stats, now, 0.0) is None
    assert "in the future" in quiet_wait_reason((FileStat("a", 1, now + 5 * 10**9),), now, 1.0)
    assert quiet_wait_reason((), now, 30.0) is None
    grown = (FileStat("a", 11, stats[0].mtime_ns), stats[1])
    assert changed_during_read(stats, grown) and not changed_during_read(stats, stats)
    assert changed_during_read(stats, stats[:1])  # a file of a folder went away


def test_quiet_period_is_configured_validated_and_shown() -> None:
    assert Config().ingest.quiet_period_s == 30.0
    assert "quiet_period_s = 30.0" in to_toml(Config())
    with pytest.raises(ConfigError, match=r"ingest\.quiet_period_s = -1\.0 must be >= 0"):
        with_quiet_period(Config(), -1)


def test_temporary_names_wait_and_are_read_once_renamed(tmp_path: Path,
                                                        warehouse: Warehouse) -> None:
    inbox = tmp_path / "inbox"
    (inbox / "bag.partial").mkdir(parents=True)
    logs.write_mcap_ros2(inbox / "a.mcap.part", chunk_size=2048)
    logs.write_mcap_ros2(inbox / "b.mcap.active", chunk_size=4096)
    logs.write_mcap_ros2(inbox / ".c.mcap.Xy12ab", chunk_size=8192)
    logs.write_mcap_ros2(inbox / "bag.partial" / "d.mcap", chunk_size=100_000)
    _age(inbox)
    summary = _ingest(warehouse, [inbox])
    assert {name: (o.status, o.error) for name, o in _by_path(summary).items()} == {
        name: ("waiting", TEMPORARY_REASON)
        for name in ("a.mcap.part", "b.mcap.active", ".c.mcap.Xy12ab", "bag.partial")}
    assert warehouse.partitions("raw_files") == [] and summary.touched_dates() == ()
    # A night's summary lists them, one line each.
    lines = night_lines(NightSummary(DAY, {"ingest": summary}))
    assert "(0 new, 0 already in, 4 waiting)" in lines[1]
    assert sum(line.strip().startswith("waiting") for line in lines) == 4

    (inbox / "a.mcap.part").rename(inbox / "a.mcap")
    (inbox / "b.mcap.active").rename(inbox / "b.mcap")
    (inbox / ".c.mcap.Xy12ab").rename(inbox / "c.mcap")
    (inbox / "bag.partial").rename(inbox / "bag")
    summary = _ingest(warehouse, [inbox])
    assert sorted((Path(o.path).name, o.status) for o in summary.outcomes) == [
        ("a.mcap", "ok"), ("b.mcap", "ok"), ("c.mcap", "ok"), ("d.mcap", "ok")]
    assert _table(warehouse, "raw_files").num_rows == 4


def test_a_fresh_file_waits_for_its_quiet_period(tmp_path: Path, recording: Path,
                                                 warehouse: Warehouse) -> None:
    inbox = tmp_path / "inbox"
    inbox.mkdir()
    path = inbox / "a.mcap"
    shutil.copyfile(recording, path)
    _age(path, 3)
    [outcome] = _ingest(warehouse, [inbox]).outcomes
    assert (outcome.status, outcome.error) == (
        "waiting", "changed 3 s ago (ingest.quiet_period_s = 30): left for a later run")
    assert warehouse.partitions("skeleton_joints") == []
    # Through the command line: one line says so, and waiting is no error.
    result = run_awh("ingest", str(inbox), warehouse=warehouse.root)
    assert result.returncode == 0, result.stderr
    assert re.search(rf"  waiting  {re.escape(str(path))}: changed \d+ s ago "
                     r"\(ingest\.quiet_period_s = 30\): left for a later run", result.stdout)
    assert "ingested 1 sources (1 waiting)" in result.stdout

    _age(path, 31)
    [outcome] = _ingest(warehouse, [inbox]).outcomes
    assert outcome.status == "ok" and outcome.dates == (DAY,)
    _assert_exactly_once(warehouse, recording, path)


def test_a_half_copied_file_is_superseded_by_the_complete_one(tmp_path: Path, recording: Path,
                                                              warehouse: Warehouse) -> None:
    inbox = tmp_path / "inbox"
    inbox.mkdir()
    path = inbox / "a.mcap"
    data = recording.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    _age(path)
    [half] = _ingest(warehouse, [inbox]).outcomes
    assert half.status == "partial" and half.rows["skeleton_joints"] > 0
    assert half.rows["skeleton_joints"] < _mcap_counts(recording)[1]

    shutil.copyfile(recording, path)
    _age(path)
    summary = _ingest(warehouse, [inbox])
    [whole] = summary.outcomes
    assert whole.status == "ok" and whole.superseded == (half.file_id,)
    assert whole.dates == (DAY,) and summary.touched_dates() == (DAY,)
    assert not warehouse.source_files(half.file_id)
    _assert_exactly_once(warehouse, recording, path)

    # The same bytes once more, under another name, are still a duplicate, not a supersede.
    shutil.copyfile(recording, inbox / "b.mcap")
    _age(inbox / "b.mcap")
    outcomes = _by_path(_ingest(warehouse, [inbox]))
    assert outcomes["b.mcap"].status == "skipped" and not outcomes["b.mcap"].superseded
    result = run_awh("ingest", str(inbox), "--quiet-period", "0", warehouse=warehouse.root,
                     check=True)
    assert "2 skipped" in result.stdout


def test_supersede_is_shown_and_dates_cover_the_removed_rows(tmp_path: Path, recording: Path,
                                                            warehouse: Warehouse) -> None:
    inbox = tmp_path / "inbox"
    inbox.mkdir()
    path = inbox / "a.mcap"
    shutil.copyfile(recording, path)
    _age(path)
    [first] = _ingest(warehouse, [inbox]).outcomes
    assert first.dates == (DAY,)
    # Replaced by a recording of the next day: the old day's rows go, both days are touched.
    next_day = DAY + dt.timedelta(days=1)
    _shifted_copy(recording, path, days=1)
    _age(path)
    summary = _ingest(warehouse, [inbox])
    [second] = summary.outcomes
    assert second.superseded == (first.file_id,) and second.dates == (DAY, next_day)
    assert summary.touched_dates() == (DAY, next_day)
    assert warehouse.partitions("skeleton_joints") == [next_day]
    assert not warehouse.source_files(first.file_id)
    _assert_exactly_once(warehouse, path, path)

    # Through the command line: the summary names what was superseded.
    shutil.copyfile(recording, path)
    _age(path)
    result = run_awh("ingest", str(inbox), warehouse=warehouse.root, check=True)
    assert f"superseded {second.file_id}" in result.stdout
    assert "(1 ok, 1 superseded)" in result.stdout
    _assert_exactly_once(warehouse, recording, path)


def test_a_file_copied_in_pieces_while_ingest_runs_is_read_once_whole(
        tmp_path: Path, recording: Path, warehouse: Warehouse) -> None:
    inbox = tmp_path / "inbox"
    inbox.mkdir()
    path = inbox / "a.mcap"
    # Half-way the copy stalls for longer than the quiet period: that half is read.
    writer = _copy_in_pieces(recording, path, pieces=8, pause_s=0.1, stall_s=2.5)
    statuses, superseded = [], []
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        summary = _ingest(warehouse, [inbox], quiet_period_s=1.0)
        statuses += [o.status for o in summary.outcomes]
        superseded += [old for o in summary.outcomes for old in o.superseded]
        # Never both the half and the whole: at most one source of that path at any time.
        assert _table(warehouse, "raw_files").num_rows <= 1
        if not writer.is_alive() and statuses[-1:] in (["ok"], ["skipped"]):
            break
        time.sleep(0.2)
    writer.join()
    # Waiting while pieces arrive, the stalled half read as partial, then the whole file
    # superseding it.
    assert {"waiting", "partial"} <= set(statuses) and statuses[-1] in ("ok", "skipped")
    assert len(superseded) >= 1
    _assert_exactly_once(warehouse, recording, path)


def test_a_file_copied_in_pieces_while_nights_run_is_read_once_whole(
        tmp_path: Path, warehouse: Warehouse) -> None:
    logs_dir = tmp_path / "logs"
    simulate(SimulationParams(out=logs_dir, days=1, start_date=DAY, seed=2, people_per_day=20,
                              sweeps=False, state_period_s=5.0))
    (recording,) = logs_dir.rglob("*.mcap")
    inbox = tmp_path / "inbox"
    inbox.mkdir()
    path = inbox / "a.mcap"
    objects = tmp_path / "objects.yaml"  # one key object: one topic, which two people can seed
    objects.write_text("- {name: sink, x: 1.0, y: 2.0, z: 0.9}\n")
    with stage_run(warehouse, "objects_import", DAY, refresh_catalog=False) as run:
        import_manual_objects(run, objects, DAY)
    config = config_from_dict({"ingest": {"quiet_period_s": 1.0, "workers": 1},
                               "models": {"gibbs_iterations": 20}})
    writer = _copy_in_pieces(recording, path, pieces=6, pause_s=0.8, stall_s=3.0)
    statuses, nights_during_copy = [], 0
    while writer.is_alive() and nights_during_copy < 40:
        nights_during_copy += 1
        try:
            night = run_night(warehouse, config, DAY, inbox, ExecutorSpec(workers=1))
            statuses += [o.status for o in night.stages["ingest"].outcomes]
        except NightFailedError as err:
            # Until a whole observation has arrived, the day has nothing to learn from.
            assert err.stage in ("transform", "model"), err
        time.sleep(0.5)
    writer.join()
    # The night after the copy, once the quiet period (1 s) has passed since its last write
    # (on a busy machine the loop can end within it, and that night still waits): whole now.
    time.sleep(1.5)
    night = run_night(warehouse, config, DAY, inbox, ExecutorSpec(workers=1))
    statuses += [o.status for o in night.stages["ingest"].outcomes]
    assert nights_during_copy >= 1 and statuses[-1] in ("ok", "skipped")
    _assert_exactly_once(warehouse, recording, path)


def test_a_copy_that_resumes_during_the_read_is_discarded(tmp_path: Path, recording: Path,
                                                          warehouse: Warehouse) -> None:
    inbox = tmp_path / "inbox"
    inbox.mkdir()
    path = inbox / "a.mcap"
    data = recording.read_bytes()
    half = len(data) // 2
    path.write_bytes(data[:half])
    _age(path)
    started, stop = threading.Event(), threading.Event()

    def resume() -> None:
        # The copy goes on in small pieces, a millisecond apart, until the whole file is
        # there or the test has seen its ingest run: any read overlaps some of them.
        with open(path, "ab") as out:
            started.set()
            for start in range(half, len(data), 64):
                if stop.is_set():
                    break
                out.write(data[start:start + 64])
                out.flush()
                time.sleep(0.001)

    writer = threading.Thread(target=resume)
    writer.start()
    started.wait()
    try:
        summary = _ingest(warehouse, [inbox], quiet_period_s=0)
    finally:
        stop.set()
        writer.join()
    [outcome] = summary.outcomes
    assert (outcome.status, outcome.error) == ("waiting", CHANGED_DURING_READ)
    assert warehouse.partitions("raw_files") == []
    assert not list(warehouse.lake_dir.glob("*/date=*/*.parquet"))

    # Once the copy is complete and quiet, the file is read whole, once.
    with open(path, "ab") as out:
        out.write(data[path.stat().st_size:])
    _age(path)
    [outcome] = _ingest(warehouse, [inbox]).outcomes
    assert outcome.status == "ok"
    _assert_exactly_once(warehouse, recording, path)


def test_touched_dates_are_the_union_of_the_outcomes() -> None:
    d1, d2, d3 = (DAY + dt.timedelta(days=k) for k in range(3))
    summary = IngestSummary([SourceOutcome("a", "1", "mcap", "ok", dates=(d1, d3)),
                             SourceOutcome("b", "2", "mcap", "ok", dates=(d2, d3)),
                             SourceOutcome("c", "", "", "waiting", "why")])
    assert summary.touched_dates() == (d1, d2, d3)
