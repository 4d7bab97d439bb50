"""The deployment layout: split recordings, local midnights, tf_static once, per-frame truth.

Every expected value is read back from the files with the formats' own readers (mcap's reader,
rosbags' AnyReader) and compared with what the simulator claims (ground_truth/*.csv, parquet).
Runs are small (one or two days, few people, one logged frame a second) so the module stays fast.
"""

from __future__ import annotations

import csv
import datetime as dt
import hashlib
import itertools
import re
from dataclasses import dataclass, field
from pathlib import Path
from zoneinfo import ZoneInfo

import numpy as np
import pyarrow.compute as pc
import pyarrow.parquet as pq
import pytest
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader

from ingest.msgs.definitions import ros1_typestore, ros2_typestore
from simulate.api import SimulationParams, SimulationSummary, simulate
from simulate.clock import day_seconds
from simulate.day import simulate_day
from simulate.errors import SimulationParamsError
from simulate.schedule import deployment_span
from simulate.streams import extent
from simulate.world import default_world
from tests.simulate.readers import TfBuffer

SKELETON, TF, TF_STATIC = "/skeleton_data/incremental", "/tf", "/tf_static"
MINUTE = 60 * 10**9
NAME = re.compile(r"robot_1_\d{4}-\d\d-\d\d-\d\d-\d\d-\d\d")


def _params(out: Path, **kw: object) -> SimulationParams:
    base: dict = {"out": out, "days": 1, "start_date": dt.date(2026, 12, 7), "seed": 5,
                  "people_per_day": 8, "log_every": 30, "sweeps": False,
                  "layout": "deployment"}
    base.update(kw)
    return SimulationParams(**base)


@dataclass
class FileContent:
    """What one file holds, read back by the format's own reader.

    ``topics``, ``log_ns`` and ``sizes`` list every message in file order when the file was
    read in full; otherwise they are empty and the rest comes from the file's index.
    """

    path: Path
    first_ns: int = 0
    last_ns: int = 0
    count: int = 0
    topic_counts: dict[str, int] = field(default_factory=dict)
    tf_static_ns: list[int] = field(default_factory=list)
    skeletons: list[tuple[str, int, int]] = field(default_factory=list)  # uuid, stamp, log
    topics: list[str] = field(default_factory=list)
    log_ns: list[int] = field(default_factory=list)
    sizes: list[int] = field(default_factory=list)  # payload bytes


def _stamp(header: object) -> int:
    return header.stamp.sec * 10**9 + header.stamp.nanosec  # type: ignore[attr-defined]


def _read_mcap(path: Path, full: bool) -> FileContent:
    out = FileContent(path)
    factory = DecoderFactory()
    with path.open("rb") as f:
        reader = make_reader(f, decoder_factories=[factory])
        summary = reader.get_summary()
        stats = summary.statistics
        out.first_ns, out.last_ns = stats.message_start_time, stats.message_end_time
        out.count = stats.message_count
        for cid, n in stats.channel_message_counts.items():
            out.topic_counts[summary.channels[cid].topic] = n
        topics = None if full else [SKELETON, TF_STATIC]
        decoders: dict[int, object] = {}
        # File order, not sorted by the reader: the order check below is about the file.
        for schema, channel, message in reader.iter_messages(topics=topics,
                                                             log_time_order=False):
            if full:
                out.topics.append(channel.topic)
                out.log_ns.append(message.log_time)
                out.sizes.append(len(message.data))
            if channel.topic == TF_STATIC:
                out.tf_static_ns.append(message.log_time)
            elif channel.topic == SKELETON:
                if channel.id not in decoders:
                    decoders[channel.id] = factory.decoder_for(channel.message_encoding, schema)
                msg = decoders[channel.id](message.data)  # type: ignore[operator]
                out.skeletons.append((msg.uuid, _stamp(msg.header), message.log_time))
    return out


def _read_bag(path: Path, full: bool, store: object) -> FileContent:
    out = FileContent(path)
    with AnyReader([path], default_typestore=store) as reader:  # type: ignore[arg-type]
        # rosbags reports the end time one past the last message.
        out.first_ns, out.last_ns, out.count = (reader.start_time, reader.end_time - 1,
                                                reader.message_count)
        for conn in reader.connections:
            out.topic_counts[conn.topic] = out.topic_counts.get(conn.topic, 0) + conn.msgcount
        conns = None if full else [c for c in reader.connections
                                   if c.topic in (SKELETON, TF_STATIC)]
        for conn, ns, raw in reader.messages(connections=conns):
            if full:
                out.topics.append(conn.topic)
                out.log_ns.append(ns)
                out.sizes.append(len(raw))
            if conn.topic == TF_STATIC:
                out.tf_static_ns.append(ns)
            elif conn.topic == SKELETON:
                msg = reader.deserialize(raw, conn.msgtype)
                out.skeletons.append((msg.uuid, _stamp(msg.header), ns))
    if full:  # rosbag2's end_time is exclusive; take both ends from the messages themselves
        out.first_ns, out.last_ns = min(out.log_ns), max(out.log_ns)
    return out


def _files(out: Path, fmt: str, full: bool) -> dict[str, list[FileContent]]:
    """Every recording's files in index order, read back, by recording name."""
    pattern = {"mcap": "*.mcap", "rosbag1": "*.bag", "rosbag2": "*/*.db3"}[fmt]
    by_rec: dict[str, list[tuple[int, Path]]] = {}
    for p in (out / "robot_1").glob(pattern):
        m = re.fullmatch(rf"({NAME.pattern})_(\d+)\.\w+", p.name)
        assert m, p.name
        by_rec.setdefault(m.group(1), []).append((int(m.group(2)), p))
    store = ros1_typestore() if fmt == "rosbag1" else ros2_typestore()
    result = {}
    for name, items in sorted(by_rec.items()):
        items.sort()
        assert [i for i, _ in items] == list(range(len(items)))  # numbered from 0, no gaps
        result[name] = [_read_mcap(p, full) if fmt == "mcap" else _read_bag(p, full, store)
                        for _, p in items]
    return result


@pytest.fixture(scope="module")
def base(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("deployment")


def _run(base: Path, name: str, full: bool, **kw: object
         ) -> tuple[Path, SimulationSummary, dict[str, list[FileContent]]]:
    out = base / name
    summary = simulate(_params(out, **kw))
    return out, summary, _files(out, str(kw["format"]), full)


LONDON = {"format": "mcap", "time_zone": "Europe/London", "start_date": dt.date(2026, 10, 25),
          "split_minutes": 37.3, "sweeps": True}


@pytest.fixture(scope="module")
def london(base: Path) -> tuple:
    """MCAP split every 37.3 minutes, with sweeps, on the day the clocks go back; read in full."""
    return _run(base, "london", True, **LONDON)


@pytest.fixture(scope="module")
def new_york(base: Path) -> tuple:
    """ROS 1 bags split by size only; read from their indexes."""
    return _run(base, "new_york", False, format="rosbag1", time_zone="America/New_York",
                split_minutes=None, split_mb=1.0)


@pytest.fixture(scope="module")
def tokyo(base: Path) -> tuple:
    """A rosbag2 recording split by time and size; read in full."""
    return _run(base, "tokyo", True, format="rosbag2", time_zone="Asia/Tokyo",
                split_minutes=45.0, split_mb=1.5)


@pytest.fixture(scope="module")
def around(base: Path) -> tuple:  # the slowest run here (two whole days of 1 Hz robot state)
    """Two days around the clock, ROS 1 bags split every two hours; read from their indexes."""
    return _run(base, "around", False, format="rosbag1", time_zone="Europe/London", days=2,
                split_minutes=120.0, around_the_clock=True)


RUNS = ("london", "new_york", "tokyo")
ZONES = {"london": "Europe/London", "new_york": "America/New_York", "tokyo": "Asia/Tokyo",
         "around": "Europe/London"}


def _local(ns: int, tz: str) -> dt.datetime:
    return dt.datetime.fromtimestamp(ns / 1e9, tz=ZoneInfo(tz))


@pytest.mark.parametrize("run", RUNS)
def test_some_track_crosses_local_midnight(request: pytest.FixtureRequest, run: str) -> None:
    out, _, recordings = request.getfixturevalue(run)
    dates: dict[str, set[dt.date]] = {}
    for files in recordings.values():
        for f in files:
            for uuid, stamp, _ in f.skeletons:
                dates.setdefault(uuid, set()).add(_local(stamp, ZONES[run]).date())
    crossing = {u for u, d in dates.items() if len(d) == 2}
    assert crossing
    # One observation row for it, dated by its first frame.
    with (out / "ground_truth" / "observations.csv").open() as f:
        rows = [r for r in csv.DictReader(f) if r["uuid"] in crossing]
    assert len(rows) == len(crossing)
    for r in rows:
        assert r["date"] == min(dates[r["uuid"]]).isoformat()


@pytest.mark.parametrize("run", RUNS)
def test_recordings_are_named_after_their_local_start(request: pytest.FixtureRequest,
                                                      run: str) -> None:
    _, summary, recordings = request.getfixturevalue(run)
    tz = ZONES[run]
    assert len(recordings) == summary.days  # one recording per day
    for name, files in recordings.items():
        first = _local(files[0].first_ns, tz)
        assert name == f"robot_1_{first:%Y-%m-%d-%H-%M-%S}"
        # The morning sweep: 7 h 40 min of elapsed time after local midnight (simulate.clock;
        # on the day the clocks go back the wall clock reads 06:40 then).
        midnight = dt.datetime.combine(first.date(), dt.time(), ZoneInfo(tz))
        assert first.timestamp() - midnight.timestamp() == 7 * 3600 + 40 * 60
        # ... until about 01:00 the next day.
        last = _local(files[-1].last_ns, tz)
        assert last.date() == first.date() + dt.timedelta(days=1) and last.hour <= 1
    paths = [f.path for fs in recordings.values() for f in fs]
    suffix = {"london": ".mcap", "new_york": ".bag", "tokyo": ".db3"}[run]
    assert all(p.suffix == suffix for p in paths)
    if run != "tokyo":  # loose files in the robot's folder (rosbag2: the recording's folder)
        assert {p.parent.name for p in paths} == {"robot_1"}


@pytest.mark.parametrize("run", [*RUNS, pytest.param("around", marks=pytest.mark.slow)])
def test_tf_static_once_per_recording_at_its_first_instant(request: pytest.FixtureRequest,
                                                           run: str) -> None:
    _, _, recordings = request.getfixturevalue(run)
    for files in recordings.values():
        assert [len(f.tf_static_ns) for f in files] == [1] + [0] * (len(files) - 1)
        assert [TF_STATIC in f.topic_counts for f in files] == [True] + [False] * (len(files) - 1)
        assert files[0].tf_static_ns == [files[0].first_ns]
        # Files follow each other in time; nothing before the file's first message.
        for f, nxt in itertools.pairwise(files):
            assert f.first_ns <= f.last_ns <= nxt.first_ns


@pytest.mark.parametrize("run", ["london", "tokyo"])
def test_messages_in_log_time_order_and_none_lost(request: pytest.FixtureRequest,
                                                  run: str) -> None:
    _, summary, recordings = request.getfixturevalue(run)
    (files,) = recordings.values()
    times = [t for f in files for t in f.log_ns]
    assert times == sorted(times)
    assert len(times) == sum(f.count for f in files)
    skeletons = [t for f in files for t, topic in zip(f.log_ns, f.topics, strict=True)
                 if topic == SKELETON]
    assert len(skeletons) == summary.skeleton_messages


@pytest.mark.parametrize("around_the_clock", [False, True])
def test_consecutive_days_do_not_overlap(around_the_clock: bool) -> None:
    """Across a 23-hour day (New York, 2026-03-08), each day's messages end before the next's."""
    tz = "America/New_York"
    spans = []
    for d in range(3):
        date = dt.date(2026, 3, 7) + dt.timedelta(days=d)
        day = simulate_day(date, seed=1, people=4, robots=1, n_waypoints=4, log_period=1.0,
                           sweeps=False, world=default_world(), time_zone=tz,
                           span=deployment_span(day_seconds(date, tz), around_the_clock))
        spans.append(extent(day, day.recordings[0])[:2])
    for (_, last), (first, _) in itertools.pairwise(spans):
        assert last < first
        # Around the clock the gap is the second before the next morning sweep.
        assert (first - last < 2 * 10**9) == around_the_clock


def test_time_splits_at_the_age_of_the_files_first_message(london: tuple) -> None:
    _, _, recordings = london
    (files,) = recordings.values()
    limit = round(37.3 * MINUTE)
    assert len(files) >= 20
    for k, (f, nxt) in enumerate(itertools.pairwise(files)):
        assert f.last_ns - f.first_ns < limit
        # The first file's age counts from when the recorder was started, under a minute
        # before its first message.
        assert nxt.first_ns - f.first_ns >= (limit - MINUTE if k == 0 else limit)
    assert files[1].first_ns - files[0].first_ns < limit
    # The splits fall where the rule puts them, not on whole minutes.
    assert any(f.first_ns % MINUTE for f in files[1:])


@pytest.mark.parametrize("run", ["new_york", "tokyo"])
def test_a_size_split_inside_a_same_stamp_burst(request: pytest.FixtureRequest,
                                                run: str) -> None:
    _, _, recordings = request.getfixturevalue(run)
    pairs = [pair for files in recordings.values() for pair in itertools.pairwise(files)]
    assert any(nxt.first_ns == f.last_ns for f, nxt in pairs)  # the same instant both sides


def test_size_splits_cap_the_payload(tokyo: tuple) -> None:
    _, _, recordings = tokyo
    (files,) = recordings.values()
    limit, age = 1.5e6, round(45.0 * MINUTE)
    by_size = 0
    for f, nxt in itertools.pairwise(files):
        assert sum(f.sizes) <= limit
        if nxt.first_ns - f.first_ns < age:  # not a time split: the next message did not fit
            # (the reader may order messages of one instant differently: take the largest)
            first = max(n for n, t in zip(nxt.sizes, nxt.log_ns, strict=True)
                        if t == nxt.first_ns)
            assert sum(f.sizes) + first > limit
            by_size += 1
    assert by_size >= 3


def test_rosbag2_one_folder_one_metadata_listing_every_file(tokyo: tuple) -> None:
    out, _, recordings = tokyo
    ((name, files),) = recordings.items()
    folder = out / "robot_1" / name
    assert sorted(p.name for p in folder.iterdir()) == sorted(
        ["metadata.yaml", *(f.path.name for f in files)])
    info = yaml.safe_load((folder / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["storage_identifier"] == "sqlite3"
    assert info["relative_file_paths"] == [f.path.name for f in files]
    assert [e["path"] for e in info["files"]] == [f.path.name for f in files]
    for entry, f in zip(info["files"], files, strict=True):
        assert entry["message_count"] == f.count == len(f.log_ns)
        assert entry["starting_time"]["nanoseconds_since_epoch"] == f.first_ns
        assert entry["duration"]["nanoseconds"] == f.last_ns - f.first_ns
    latched = [t for t in info["topics_with_message_count"]
               if t["topic_metadata"]["name"] == TF_STATIC]
    assert latched[0]["message_count"] == 1
    assert latched[0]["topic_metadata"]["offered_qos_profiles"][0]["durability"] == (
        "transient_local")
    # rosbags opens the folder as one bag with every message of every file.
    with AnyReader([folder], default_typestore=ros2_typestore()) as reader:
        total = sum(1 for _ in reader.messages())
        assert next(c for c in reader.connections if c.topic == TF_STATIC).msgcount == 1
    assert total == sum(f.count for f in files) == info["message_count"]


def test_mcap_tf_static_is_latched(london: tuple) -> None:
    _, _, recordings = london
    (files,) = recordings.values()
    with files[0].path.open("rb") as f:
        summary = make_reader(f).get_summary()
    (channel,) = [c for c in summary.channels.values() if c.topic == TF_STATIC]
    assert "durability: 1" in channel.metadata["offered_qos_profiles"]


@pytest.mark.slow
def test_around_the_clock_is_one_recording(around: tuple) -> None:
    _, _, recordings = around
    ((name, files),) = recordings.items()
    first, last = files[0].first_ns, files[-1].last_ns
    assert name == f"robot_1_{_local(first, ZONES['around']):%Y-%m-%d-%H-%M-%S}"
    assert (last - first) / 3.6e12 > 47  # two days, from one morning sweep to the next but one
    # One file every two hours, back to back: the robot logs through the night.
    assert len(files) >= 23
    for f, nxt in itertools.pairwise(files):
        assert nxt.first_ns - f.last_ns < 60 * 10**9
    hours = {_local(s, ZONES["around"]).hour for f in files for _, s, _ in f.skeletons}
    assert hours & {0, 1, 2, 3, 4, 5, 6}  # people seen at night


@pytest.mark.parametrize("run", [*RUNS, pytest.param("around", marks=pytest.mark.slow)])
def test_ground_truth_counts_what_the_files_hold(request: pytest.FixtureRequest,
                                                 run: str) -> None:
    out, summary, recordings = request.getfixturevalue(run)
    frames = pq.read_table(out / "ground_truth" / "frames.parquet")
    skeletons = [(n, s) for n, fs in recordings.items() for f in fs for s in f.skeletons]
    assert frames.num_rows == 15 * len(skeletons) == 15 * summary.skeleton_messages
    got = frames.select(["recording", "uuid", "stamp_ns", "log_time_ns"]).to_pylist()[::15]
    assert sorted((r["recording"], r["uuid"], r["stamp_ns"], r["log_time_ns"]) for r in got) == (
        sorted((n, u, s, t) for n, (u, s, t) in skeletons))
    dates = frames.column("date").to_pylist()[::15]
    assert dates == [_local(r["stamp_ns"], ZONES[run]).date() for r in got]
    with (out / "ground_truth" / "recordings.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == sum(len(fs) for fs in recordings.values())
    by_file = {str(f.path.relative_to(out)): f for fs in recordings.values() for f in fs}
    for r in rows:
        f = by_file[r["file"]]
        assert NAME.fullmatch(r["recording"]) and f.path.name.startswith(r["recording"] + "_")
        assert int(r["messages"]) == f.count
        assert (int(r["first_log_ns"]), int(r["last_log_ns"])) == (f.first_ns, f.last_ns)
        assert f.path.stem.endswith(f"_{r['index']}")


def test_frames_are_the_logged_joints_in_the_map(london: tuple) -> None:
    """Check a few frames against the logged tf tree, read back and chained here."""
    out, _, recordings = london
    (files,) = recordings.values()
    frames = pq.read_table(out / "ground_truth" / "frames.parquet")
    static = []
    with files[0].path.open("rb") as f:
        for _, _, m, msg in make_reader(f, decoder_factories=[DecoderFactory()]
                                        ).iter_decoded_messages(topics=[TF_STATIC]):
            static.append((m.log_time, msg))
    checked = 0
    picks = [(file, file.skeletons[k * len(file.skeletons) // 4]) for file in files
             for k in (1, 2, 3) if file.skeletons]
    for file, (uuid, stamp, _) in picks:
        tf, skel = [], None
        with file.path.open("rb") as f:
            reader = make_reader(f, decoder_factories=[DecoderFactory()])
            for _, ch, m, msg in reader.iter_decoded_messages(
                    topics=[TF, SKELETON], starting_at=stamp - 3 * 10**9,
                    ending_at=stamp + 3 * 10**9):
                if ch.topic == TF:
                    tf.append((m.log_time, msg))
                elif msg.uuid == uuid and _stamp(msg.header) == stamp:
                    skel = msg
        assert skel is not None
        buf = TfBuffer(tf, static)
        cam = np.array([[j.pose.position.x, j.pose.position.y, j.pose.position.z]
                        for j in skel.joints])
        expected = buf.to_map(skel.header.frame_id, stamp, cam)
        conf = np.array([j.confidence for j in skel.joints])
        expected[conf == 0] = np.nan
        rows = frames.filter(pc.and_(pc.equal(frames["uuid"], uuid),
                                     pc.equal(frames["stamp_ns"], stamp)))
        assert rows.column("joint").to_pylist() == [j.name for j in skel.joints]
        got = np.stack([rows.column(c).to_numpy() for c in "xyz"], -1)
        np.testing.assert_allclose(got, expected, atol=1e-6)
        checked += 1
    assert checked >= 3


def test_same_parameters_same_bytes(base: Path, london: tuple) -> None:
    out, _, _ = london
    again = base / "london_again"
    simulate(_params(again, **LONDON))

    def digest(root: Path) -> dict[str, str]:
        return {str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
                for p in sorted(root.rglob("*")) if p.is_file()}

    a, b = digest(out), digest(again)
    assert a == b and len(a) > 20


@pytest.mark.slow
def test_default_crowd_crosses_midnight_on_most_days() -> None:
    """95 visitors a day (the default), three days in memory: most days have a crossing track."""
    tz = "Europe/London"
    crossing_days = 0
    start = dt.date(2027, 3, 26)
    for d in range(3):  # the clocks go forward on 2027-03-28
        date = start + dt.timedelta(days=d)
        length = day_seconds(date, tz)
        day = simulate_day(date, seed=0, people=95, robots=1, n_waypoints=4, log_period=1.0,
                           sweeps=False, world=default_world(), time_zone=tz,
                           span=deployment_span(length, False))
        midnight = day.midnight_ns + int(length * 1e9)
        assert midnight == int(dt.datetime.combine(date + dt.timedelta(days=1), dt.time(),
                                                   ZoneInfo(tz)).timestamp()) * 10**9
        crossing_days += any(day.stamp_ns(tr.frame[:1])[0] < midnight <= day.stamp_ns(
            tr.frame[-1:])[0] for tr in day.recordings[0].tracks)
    assert crossing_days >= 2


@pytest.mark.parametrize(("kw", "name"), [
    ({"time_zone": "Mars/Olympus_Mons"}, "time-zone"),
    ({"layout": "weekly"}, "layout"),
    ({"layout": "deployment", "format": "leeds"}, "format"),
    ({"around_the_clock": True}, "around-the-clock"),
    ({"layout": "deployment", "split_minutes": -1.0}, "split-minutes"),
    ({"layout": "deployment", "split_mb": 0.0}, "split-mb"),
])
def test_bad_deployment_parameters_are_refused(tmp_path: Path, kw: dict, name: str) -> None:
    with pytest.raises(SimulationParamsError) as err:
        SimulationParams(out=tmp_path, **kw)
    assert err.value.name == name and f"--{name}" in str(err.value)


def test_ingest_finds_the_logs_and_skips_the_ground_truth_tables(london: tuple) -> None:
    """``awh ingest <out>`` takes the split files and the annotations, not frames.parquet."""
    from ingest.sources import discover

    out, _, recordings = london
    found = {(s.format.value, s.path.name) for s in discover([out])}
    expected = {("mcap", f.path.name) for fs in recordings.values() for f in fs}
    assert found == expected | {("annotations", "annotations.csv")}
