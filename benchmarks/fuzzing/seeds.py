"""The valid inputs the fuzzer mutates: one small log of every format ``awh ingest`` reads.

Every seed holds the same content, the small log of :mod:`tests.ingest.logs` (two people for
ten seconds, the transform tree, robot pose, pan-tilt state, a point cloud, two images: about a
hundred messages, tens of KB), written by the real writers (mcap, mcap_ros2, rosbags) with
each option that takes the MCAP reader down another path: zstd, lz4 and uncompressed chunks,
chunks without message indexes or without CRCs, and no chunks at all. A folder source (rosbag2,
Leeds) names the files in it that may be mutated, with how often each is picked.

The seeds are written by the test suite's writers so that the fuzzer and the format tests agree
on what a valid log is; run from the repository root (``python -m benchmarks.fuzz``), where
``tests`` is importable.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from mcap.writer import CompressionType, IndexType
from rosbags.rosbag1 import Writer as Rosbag1Writer

from ingest.msgs.definitions import ros1_typestore
from tests.ingest import logs

#: The seeds' names, in the order :func:`write_seeds` returns them (input i is of format
#: ``FORMATS[i % len(FORMATS)]``).
FORMATS = ("mcap_ros2_zstd", "mcap_ros1_lz4", "mcap_lz4", "mcap_uncompressed", "mcap_unchunked",
           "rosbag1", "rosbag1_lz4", "rosbag2_sqlite3", "rosbag2_mcap", "leeds")


@dataclass(frozen=True)
class Target:
    """A file of a source that may be mutated.

    Attributes
    ----------
    relative : str
        Its path inside the source folder; empty when the source is this one file.
    weight : float
        How often it is picked among the source's targets (relative).
    kind : str
        What sort of file it is (``mcap``, ``bag``, ``db3``, ``yaml``, ``skl``, ``robot``,
        ``labels``): splices take their donors from files of the same kind.
    """

    relative: str
    weight: float
    kind: str


@dataclass(frozen=True)
class Seed:
    """One valid source.

    Attributes
    ----------
    name : str
        The format variant, e.g. ``mcap_lz4``.
    path : Path
        The file, or the folder of a rosbag2 or Leeds source.
    reference : str
        Which reference reading bounds what a reader may find in it (see
        :mod:`benchmarks.fuzzing.oracle`): ``mcap``, ``rosbag1``, ``sqlite``, ``rosbag2_mcap``
        or ``leeds``.
    targets : tuple of Target
    """

    name: str
    path: Path
    reference: str
    targets: tuple[Target, ...]

    def target_path(self, target: Target, root: Path | None = None) -> Path:
        """Where ``target`` lies in this source, or in a copy of it at ``root``."""
        source = root if root is not None else self.path
        return source / target.relative if target.relative else source


def write_rosbag1_lz4(path: Path) -> Path:
    """The log as a ROS 1 bag with lz4-compressed chunks (rosbags' writer)."""
    store = ros1_typestore()
    connections = {}
    writer = Rosbag1Writer(path)
    writer.set_compression(Rosbag1Writer.CompressionFormat.LZ4)
    with writer:
        for topic, msgtype, ns, message in logs.messages(store, ros1=True):
            if topic not in connections:
                connections[topic] = writer.add_connection(topic, msgtype, typestore=store)
            writer.write(connections[topic], ns, bytes(store.serialize_ros1(message, msgtype)))
    return path


def _file(name: str, path: Path, reference: str, kind: str) -> Seed:
    return Seed(name, path, reference, (Target("", 1.0, kind),))


def _rosbag2(name: str, path: Path, storage: str) -> Seed:
    [stored] = [p for p in path.iterdir() if p.suffix in (".db3", ".mcap")]
    kind = "db3" if storage == "sqlite3" else "mcap"
    # Mostly the storage file: the metadata is a short YAML that rosbags checks strictly.
    targets = (Target(stored.name, 3.0, kind), Target("metadata.yaml", 1.0, "yaml"))
    return Seed(name, path, "sqlite" if storage == "sqlite3" else "rosbag2_mcap", targets)


def _leeds(path: Path) -> Seed:
    files = sorted(p.relative_to(path).as_posix() for p in path.rglob("*.txt"))
    skeleton = [f for f in files if f.startswith("skeleton/")]
    robot = [f for f in files if f.startswith("robot/")]
    # Half the inputs damage a skeleton file, a third a robot file, the rest the labels.
    targets = [Target(f, 0.5 / len(skeleton), "skl") for f in skeleton]
    targets += [Target(f, 0.35 / len(robot), "robot") for f in robot]
    targets.append(Target("labels.txt", 0.15, "labels"))
    return Seed("leeds", path, "leeds", tuple(targets))


def write_seeds(folder: Path) -> dict[str, Seed]:
    """Write every seed under ``folder`` (created); by name, in a fixed order."""
    folder.mkdir(parents=True, exist_ok=True)
    work = folder / "_writing"
    work.mkdir()
    base = logs.write_mcap_ros2(work / "base.mcap", chunk_size=2048)
    seeds = [
        _file("mcap_ros2_zstd", logs.write_mcap_ros2(folder / "ros2_zstd.mcap", chunk_size=2048),
              "mcap", "mcap"),
        _file("mcap_ros1_lz4", logs.write_mcap_ros1(folder / "ros1_lz4.mcap"), "mcap", "mcap"),
        _file("mcap_lz4", logs.rewrite_mcap(base, folder / "lz4_no_index.mcap", chunk_size=2048,
                                            compression=CompressionType.LZ4,
                                            index_types=IndexType.NONE), "mcap", "mcap"),
        # No CRCs: a mutation inside an uncompressed chunk reaches the record walk and the
        # decoders instead of failing the chunk's check.
        _file("mcap_uncompressed", logs.rewrite_mcap(base, folder / "uncompressed.mcap",
                                                     chunk_size=2048,
                                                     compression=CompressionType.NONE,
                                                     enable_crcs=False), "mcap", "mcap"),
        _file("mcap_unchunked", logs.rewrite_mcap(base, folder / "unchunked.mcap",
                                                  use_chunking=False), "mcap", "mcap"),
        _file("rosbag1", logs.write_rosbag1(folder / "plain.bag"), "rosbag1", "bag"),
        _file("rosbag1_lz4", write_rosbag1_lz4(folder / "lz4.bag"), "rosbag1", "bag"),
        _rosbag2("rosbag2_sqlite3", logs.write_rosbag2(folder / "bag_sqlite3", "sqlite3"),
                 "sqlite3"),
        _rosbag2("rosbag2_mcap", logs.write_rosbag2(folder / "bag_mcap", "mcap"), "mcap"),
        _leeds(logs.write_leeds(folder / "leeds")),
    ]
    for path in work.iterdir():
        path.unlink()
    work.rmdir()
    assert tuple(seed.name for seed in seeds) == FORMATS
    return {seed.name: seed for seed in seeds}


def _mcap_records(data: bytes, at: int, stop: int) -> list[int]:
    """Offsets of the MCAP records in ``data[at:stop]``, and of the records inside each
    uncompressed chunk among them."""
    offsets = []
    while at + 9 <= stop:
        offsets.append(at)
        opcode, length = struct.unpack_from("<BQ", data, at)
        if opcode == 0x06:  # a chunk: times, size, CRC, compression, then its records
            name = struct.unpack_from("<I", data, at + 37)[0]
            if name == 0:
                records = at + 9 + 28 + 4 + 8
                offsets += _mcap_records(data, records, records + struct.unpack_from(
                    "<Q", data, records - 8)[0])
        at += 9 + length
    return offsets


def _bag_records(data: bytes, at: int, stop: int) -> list[int]:
    """Offsets of the ROS 1 bag records in ``data[at:stop]``, and of the records inside each
    uncompressed chunk among them."""
    offsets = []
    while at > 0 and at + 4 <= stop:
        offsets.append(at)
        header = struct.unpack_from("<I", data, at)[0]
        if at + 8 + header > stop:
            break
        fields = data[at + 4 : at + 4 + header]
        body = at + 8 + header
        size = struct.unpack_from("<I", data, body - 4)[0]
        if b"op=\x05" in fields and b"compression=none" in fields:
            offsets += _bag_records(data, body, min(body + size, stop))
        at = body + size
    return offsets


def hot_offsets(kind: str, data: bytes) -> np.ndarray:
    """Offsets (bytes, int64) where structure starts in a valid file of ``kind``: MCAP and
    bag records, SQLite pages, lines of text."""
    offsets: list[int] = []
    if kind == "mcap":
        offsets = _mcap_records(data, 8, len(data))  # after the magic
    elif kind == "bag":
        offsets = _bag_records(data, data.find(b"\n") + 1, len(data))  # after the version
    elif kind == "db3":
        page = struct.unpack_from(">H", data, 16)[0] or 65536
        offsets = list(range(0, len(data), page))
    else:
        offsets = [0, *(i + 1 for i, byte in enumerate(data) if byte == 0x0A)]
    return np.asarray(offsets, np.int64)
