"""Ingest speed, side by side in one run, on two kinds of log.

Skeletons only: an MCAP of 100,000 skeleton messages.

- bare iteration with the mcap reader (records read, nothing decoded): the floor;
- rosbags' generic CDR deserializer, one message at a time;
- mcap_ros2's decoder (``iter_decoded_messages``);
- ``awh ingest`` end to end on one core: read, decode, Parquet written.

Goals (issue 4): at least 60,000 skeleton messages per second per core, and ``awh ingest`` no
slower than 1.5 times the bare iteration.

Every topic (``--simulated-days N``, 2 by default): the simulator's deployment logs of N days,
split every 10 minutes, whose messages are mostly transforms, robot poses and pan-tilt joint
states at the logger's rates, beside the skeletons, clouds and their sweeps. Bare iteration of
the same files, rosbags' deserializer over every message awh reads, and ``awh ingest``. Goals
(issue 18): at most 1.5 times the bare iteration, at least 100,000 messages per second per core.

Per body tracker (``--tracker-days N``, 1 by default; :mod:`benchmarks.ingest_trackers`): the
same simulated day with people as the STRANDS skeleton topic, openni_tracker's tf frames and
the Azure Kinect driver's markers, each ingested and set against the bare read of its file.

Prints medians over repeats; asserts nothing.

    python -m benchmarks.ingest [--messages 100000] [--simulated-days 2] [--tracker-days 1]
                                [--repeats 3]
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer
from mcap_ros2.decoder import DecoderFactory

from benchmarks.warehouses import ingested_warehouse
from ingest.msgs.definitions import JOINT_NAMES, ros2_schema_text, ros2_typestore
from pipeline.config import Config
from pipeline.executor import ExecutorSpec

SKELETON = "skeleton_tracker/msg/Skeleton"
TOPIC = "/skeleton_data/incremental"


def write_log(path: Path, n_messages: int, seed: int = 0) -> int:
    """An MCAP (ros2 profile, zstd chunks) of ``n_messages`` skeletons of 15 joints."""
    store = ros2_typestore()
    t = store.types
    rng = np.random.default_rng(seed)
    templates = []
    for k in range(500):
        joints = [t["skeleton_tracker/msg/Joint"](
            name=name, confidence=float(rng.random()),
            pose=t["geometry_msgs/msg/Pose"](
                position=t["geometry_msgs/msg/Point"](*map(float, rng.normal(size=3))),
                orientation=t["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0)))
            for name in JOINT_NAMES]
        header = t["std_msgs/msg/Header"](
            stamp=t["builtin_interfaces/msg/Time"](sec=1_796_000_000 + k, nanosec=k),
            frame_id="head_xtion_depth_optical_frame")
        message = t[SKELETON](header=header, uuid=f"{k % 40:08d}-aaaa-bbbb-cccc-0123456789ab",
                              user_id=k % 40, joints=joints)
        templates.append(bytes(store.serialize_cdr(message, SKELETON)))
    with open(path, "wb") as stream:
        writer = Writer(stream, compression=CompressionType.ZSTD)
        writer.start(profile="ros2", library="awh-benchmark")
        schema = writer.register_schema(SKELETON, "ros2msg", ros2_schema_text(SKELETON).encode())
        channel = writer.register_channel(TOPIC, "cdr", schema)
        t0 = 1_796_000_000 * 10**9
        for i in range(n_messages):
            ns = t0 + i * 33_333_333
            writer.add_message(channel, log_time=ns, data=templates[i % len(templates)],
                               publish_time=ns)
        writer.finish()
    return path.stat().st_size


def bare_iteration(path: Path) -> int:
    with open(path, "rb") as stream:
        return sum(1 for _ in make_reader(stream).iter_messages())


def rosbags_generic(path: Path) -> int:
    store = ros2_typestore()
    count = 0
    with open(path, "rb") as stream:
        for _, _, message in make_reader(stream).iter_messages():
            store.deserialize_cdr(message.data, SKELETON)
            count += 1
    return count


def mcap_ros2_decoder(path: Path) -> int:
    with open(path, "rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        return sum(1 for _ in reader.iter_decoded_messages())


def bare_iteration_of(paths: list[Path]) -> int:
    return sum(bare_iteration(path) for path in paths)


def rosbags_every_topic(paths: list[Path]) -> int:
    """rosbags' deserializer over every message of a type awh reads (one at a time)."""
    from ingest.roles import normalise_msgtype, role_of

    store = ros2_typestore()
    count = 0
    for path in paths:
        with open(path, "rb") as stream:
            for schema, channel, message in make_reader(stream).iter_messages():
                msgtype = normalise_msgtype(schema.name if schema else "")
                if role_of(channel.topic, msgtype) is not None:
                    store.deserialize_cdr(message.data, msgtype)
                    count += 1
    return count


def simulated_logs(workdir: Path, days: int) -> list[Path]:
    """The deployment logs of ``days`` simulated days (every topic), sorted."""
    from simulate.api import SimulationParams, simulate

    out = workdir / "deployment"
    simulate(SimulationParams(out=out, days=days, seed=3, layout="deployment",
                              time_zone="America/New_York"))
    return sorted(out.rglob("*.mcap"))


def awh_ingest(path: Path, workdir: Path) -> tuple[float, int]:
    """Seconds of the ingest stage alone (the warehouse is created before the clock starts)."""
    root = Path(tempfile.mkdtemp(dir=workdir))
    _, summary, seconds = ingested_warehouse(root / "wh", path, Config(), ExecutorSpec(workers=1))
    return seconds, sum(outcome.messages for outcome in summary.outcomes)


def timed_stage(path: Path, workdir: Path, repeats: int) -> tuple[float, int]:
    runs = [awh_ingest(path, workdir) for _ in range(repeats)]
    return statistics.median(s for s, _ in runs), runs[0][1]


def timed(function, *args, repeats: int) -> tuple[float, int]:
    times, count = [], 0
    for _ in range(repeats):
        start = time.perf_counter()
        count = function(*args)
        times.append(time.perf_counter() - start)
    return statistics.median(times), count


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--messages", type=int, default=100_000)
    parser.add_argument("--simulated-days", type=int, default=2)
    parser.add_argument("--tracker-days", type=int, default=1)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    skeletons_only(args)
    if args.simulated_days:
        every_topic(args)
    if args.tracker_days:
        from benchmarks.ingest_trackers import per_tracker

        per_tracker(args.tracker_days, args.repeats)


def every_topic(args: argparse.Namespace) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        workdir = Path(tmp)
        logs = simulated_logs(workdir, args.simulated_days)
        size = sum(p.stat().st_size for p in logs)
        print(f"\n{args.simulated_days} simulated days, every topic: {len(logs)} MCAP files, "
              f"{size / 1e6:.1f} MB, median of {args.repeats} (rosbags: 1 run)")
        bare, n = timed(bare_iteration_of, logs, repeats=args.repeats)
        rows = [("mcap reader, bare iteration", bare, n)]
        rows.append(("rosbags deserialize_cdr", *timed(rosbags_every_topic, logs, repeats=1)))
        folder = logs[0].parent
        rows.append(("awh ingest (1 worker, Parquet)",
                     *timed_stage(folder, workdir, repeats=args.repeats)))
        _table(rows, bare)
        awh_seconds, awh_messages = rows[-1][1], rows[-1][2]
        print(f"goal: >= 100,000 messages/s per core: {awh_messages / awh_seconds:,.0f}; "
              f"awh ingest <= 1.5 x bare: {awh_seconds / bare:.2f} x")


def _table(rows: list[tuple[str, float, int]], bare: float) -> None:
    print(f"{'':52} {'seconds':>8} {'messages/s':>12} {'x bare':>7}")
    for name, seconds, count in rows:
        print(f"{name:52} {seconds:8.2f} {count / seconds:12,.0f} {seconds / bare:7.2f}")


def skeletons_only(args: argparse.Namespace) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        workdir = Path(tmp)
        log = workdir / "skeletons.mcap"
        size = write_log(log, args.messages)
        print(f"MCAP of {args.messages:,} skeleton messages, {size / 1e6:.1f} MB, "
              f"median of {args.repeats} (generic decoders: 1 run)")
        bare, n = timed(bare_iteration, log, repeats=args.repeats)
        rows = [("mcap reader, bare iteration", bare, n)]
        rows.append(("rosbags deserialize_cdr", *timed(rosbags_generic, log, repeats=1)))
        rows.append(("mcap_ros2 decoder", *timed(mcap_ros2_decoder, log, repeats=1)))
        rows.append(("awh ingest (1 worker, Parquet)",
                     *timed_stage(log, workdir, repeats=args.repeats)))
        _table(rows, bare)
        awh_seconds = rows[-1][1]
        print(f"goal: >= 60,000 messages/s per core: {args.messages / awh_seconds:,.0f}; "
              f"awh ingest <= 1.5 x bare: {awh_seconds / bare:.2f} x")


if __name__ == "__main__":
    main()
