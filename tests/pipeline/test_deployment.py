"""A real deployment, end to end: recordings across midnight in New York, split every 10
minutes, /tf_static once per recording, files arriving in shuffled order night by night, and
one of them late (DESIGN §6, §7, §11).

The expected values come from the simulator's ground truth (``frames.parquet``: every logged
joint placed in the map by the simulator's own camera geometry, not by any tf code of ours) and
from the same deployment written one file per recording.
"""

from __future__ import annotations

import csv
import datetime as dt
import random
import re
import shutil
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq
import pytest

from pipeline.day_inputs import local_midnight_ns
from simulate.api import SimulationParams, simulate
from warehouse.lake import Warehouse

from ..conftest import invoke_awh

START = dt.date(2026, 12, 7)
DAYS = 3
ZONE = "America/New_York"
CONFIG = (f'[warehouse]\ntime_zone = "{ZONE}"\n[models]\ngibbs_iterations = 50\n'
          "[ingest]\nquiet_period_s = 0\nworkers = 1\n")
SILVER = ("observations", "poses", "documents", "qsr_intervals", "interval_edges",
          "codeword_counts", "codebook")
DERIVED = (*SILVER, "model_runs", "topic_words", "document_topics", "activities")


def _nights() -> list[dt.date]:
    return [START + dt.timedelta(days=k) for k in range(DAYS)]


def _simulate(out: Path, split_minutes: float | None) -> Path:
    simulate(SimulationParams(out=out, days=DAYS, start_date=START, seed=7, people_per_day=30,
                              sweeps=False, layout="deployment", time_zone=ZONE,
                              split_minutes=split_minutes, state_period_s=5.0))
    return out


def _files(logs: Path) -> list[tuple[Path, int]]:
    """Every log file with its first log time, from the ground truth's recordings.csv."""
    with open(logs / "ground_truth" / "recordings.csv", encoding="utf-8") as handle:
        return [(logs / row["file"], int(row["first_log_ns"])) for row in csv.DictReader(handle)]


def _new_warehouse(root: Path, logs: Path) -> Warehouse:
    config = root.parent / f"{root.name}.toml"
    config.write_text(CONFIG)
    invoke_awh("init", "--config", str(config), warehouse=root, check=True)
    invoke_awh("objects", "import", str(logs / "ground_truth" / "key_objects.yaml"), "--date",
            START.isoformat(), warehouse=root, check=True)
    return Warehouse(root)


def _deliver(files: list[Path], logs: Path, inbox: Path) -> None:
    for path in files:
        target = inbox / path.relative_to(logs)
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(path, target)


def _run_nights(wh: Warehouse, logs: Path, inbox: Path, withheld: set[Path] = frozenset()
                ) -> list[str]:
    """Night by night, deliver what the robot had uploaded by then in shuffled batches, ingest
    each batch, then run the night; returns each night's output."""
    rng = random.Random(3)
    inbox.mkdir(parents=True, exist_ok=True)
    pending = [f for f in _files(logs) if f[0] not in withheld]
    outputs = []
    for night in _nights():
        # By 02:00 after local midnight everything recorded that day (until ~01:00) is up.
        due = local_midnight_ns(night + dt.timedelta(days=1), ZONE) + 2 * 3600 * 10**9
        ready = [p for p, first in pending if first < due]
        pending = [(p, first) for p, first in pending if first >= due]
        rng.shuffle(ready)
        for batch in (ready[: len(ready) // 2], ready[len(ready) // 2:]):
            if not batch:
                continue
            _deliver(batch, logs, inbox)
            invoke_awh("ingest", str(inbox), warehouse=wh.root, check=True)
        result = invoke_awh("nightly", "--date", night.isoformat(), "--inbox", str(inbox),
                         warehouse=wh.root, check=True)
        outputs.append(result.output)
    return outputs


@pytest.fixture(scope="module")
def deployment(tmp_path_factory) -> dict:
    root = tmp_path_factory.mktemp("deployment")
    split = _simulate(root / "split", split_minutes=10)
    whole = _simulate(root / "whole", split_minutes=None)
    on_time = _new_warehouse(root / "on_time", split)
    _run_nights(on_time, split, root / "inbox_on_time")
    # The same deployment, one file per recording, ingested at once and transformed date by
    # date: its silver tables must be the split deployment's (the models only read those).
    one_file = _new_warehouse(root / "one_file", whole)
    invoke_awh("ingest", str(whole / "robot_1"), warehouse=one_file.root)
    for night in _nights():
        invoke_awh("transform", "--date", night.isoformat(), warehouse=one_file.root)
    return {"split": split, "whole": whole, "on_time": on_time, "one_file": one_file,
            "root": root}


def _all(wh: Warehouse, table: str) -> pa.Table:
    parts = [wh.read_partition(table, d) for d in wh.partitions(table)]
    return pa.concat_tables(parts) if parts else pa.table({})


def test_the_deployment_is_what_a_real_recorder_writes(deployment) -> None:
    files = _files(deployment["split"])
    assert len(files) > 100
    assert all(re.fullmatch(r"robot_1_\d{4}-\d\d-\d\d-\d\d-\d\d-\d\d_\d+\.mcap", p.name)
               for p, _ in files)
    wh = deployment["on_time"]
    raw = _all(wh, "raw_files")
    assert set(raw["status"].to_pylist()) == {"ok"}
    # One recording a day, /tf_static in its first file only, days in the local zone.
    assert len(set(raw["recording"].to_pylist())) == DAYS
    assert sorted(r for r, n in zip(raw["recording"].to_pylist(),
                                    raw["static_transforms"].to_pylist(), strict=True)
                  if n) == sorted(set(raw["recording"].to_pylist()))
    assert wh.partitions("skeleton_joints") == [*_nights(), START + dt.timedelta(days=DAYS)]


def test_poses_hold_exactly_the_ground_truth_frames(deployment) -> None:
    wh = deployment["on_time"]
    for date in _nights():
        observations = wh.read_partition("observations", date)
        assert set(observations["status"].to_pylist()) == {"ok"}, observations.filter(
            pc.equal(observations["status"], "failed"))["error"].to_pylist()[:1]
    truth = pq.read_table(deployment["split"] / "ground_truth" / "frames.parquet")
    truth = truth.filter(pc.is_in(truth["date"], value_set=pa.array(_nights(), pa.date32())))
    uuid_of = {}
    for date in _nights():
        observations = wh.read_partition("observations", date)
        uuid_of.update(zip(observations["obs_id"].to_pylist(), observations["uuid"].to_pylist(),
                           strict=True))
    poses = _all(wh, "poses")
    found = {(uuid_of[o], t, str(j)): (x, y, z) for o, t, j, x, y, z in zip(
        *poses.select(["obs_id", "log_time_ns", "joint", "x", "y", "z"]).to_pydict().values(),
        strict=True)}
    assert len(found) == poses.num_rows  # no frame twice
    expected = {(u, t, j): (x, y, z) for u, t, j, x, y, z in zip(
        *truth.select(["uuid", "log_time_ns", "joint", "x", "y", "z"]).to_pydict().values(),
        strict=True)}
    assert found.keys() == expected.keys()  # none missing, none extra
    keys = list(expected)
    want = np.array([expected[k] for k in keys], float)
    got = np.array([[np.nan if v is None else v for v in found[k]] for k in keys], float)
    assert np.array_equal(np.isnan(want), np.isnan(got))
    assert np.nanmax(np.abs(want - got)) < 0.01


def test_a_track_across_midnight_is_two_observations_with_unique_ids(deployment) -> None:
    wh = deployment["on_time"]
    ids, days_of = [], {}
    for date in _nights():
        observations = wh.read_partition("observations", date)
        ids += observations["obs_id"].to_pylist()
        for uuid in observations["uuid"].to_pylist():
            days_of.setdefault(uuid, set()).add(date)
    assert len(ids) == len(set(ids))
    assert any(len(days) > 1 for days in days_of.values())


def test_split_files_give_the_tables_of_one_file_per_recording(deployment) -> None:
    split, whole = deployment["on_time"], deployment["one_file"]
    for table in SILVER:
        assert split.partitions(table) == whole.partitions(table), table
        for date in split.partitions(table):
            a, b = split.read_partition(table, date), whole.read_partition(table, date)
            if table == "observations":  # the only column that names a source
                a, b = a.drop_columns(["file_id"]), b.drop_columns(["file_id"])
            assert a.equals(b), (table, date)


def test_a_late_file_after_the_printed_backfill_is_as_if_on_time(deployment) -> None:
    logs, root = deployment["split"], deployment["root"]
    first_day = [p for p, _ in _files(logs)
                 if p.name.startswith(f"robot_1_{START.isoformat()}")]
    withheld = set(first_day[30:33])  # three pieces of the first afternoon
    late = _new_warehouse(root / "late", logs)
    inbox = root / "inbox_late"
    _run_nights(late, logs, inbox, withheld)
    _deliver(sorted(withheld), logs, inbox)
    result = invoke_awh("ingest", str(inbox), warehouse=late.root, check=True)
    last = _nights()[-1]
    command = f"awh backfill --start {START} --end {last}"
    assert f"late data for {START}" in result.output and command in result.output
    status = invoke_awh("status", warehouse=late.root, check=True)
    assert command in status.output
    invoke_awh(*command.split()[1:], warehouse=late.root, check=True)
    assert command not in invoke_awh("status", warehouse=late.root, check=True).output
    on_time = deployment["on_time"]
    for table in DERIVED:
        for date in on_time.partitions(table):
            assert (late.partition_files(table, date)[0].read_bytes()
                    == on_time.partition_files(table, date)[0].read_bytes()), (table, date)
    for date in _nights():
        snapshot = f"models/vb/date={date}/state.npz"
        assert (late.root / snapshot).read_bytes() == (on_time.root / snapshot).read_bytes()
