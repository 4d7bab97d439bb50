"""Finding sources under the paths a user gives, and telling their format by content and layout.

A *source* is one unit of ingest with its own ``file_id``: an MCAP file, a ROS 1 bag, a rosbag2
folder (``metadata.yaml`` and its storage files), one observation folder of the Leeds dataset
(``<date>_<HH:MM:SS>_<uuid>/`` holding ``skeleton/skl_*.txt``), or one video of the CAD-120
dataset (its skeleton file ``<activity>/<id>.txt`` beside ``activityLabel.txt``, with the files
:mod:`ingest.cad120_layout` finds for it). Anything else found is a source of format
``unknown``, recorded as failed with the reason, so nothing a user handed over goes unseen.
A file or folder with a temporary name (:func:`ingest.arrivals.is_temporary_name`), or a source
folder holding one, is still being written: it is listed as *waiting* and not read.
"""

from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass
from enum import StrEnum
from pathlib import Path

from ingest import cad120_layout
from ingest.arrivals import TEMPORARY_REASON, is_temporary_name
from ingest.errors import MissingPathError

MCAP_MAGIC = b"\x89MCAP0\r\n"
BAG_MAGIC = b"#ROSBAG V2.0\n"
SQLITE_MAGIC = b"SQLite format 3\x00"
_HASH_BLOCK = 1 << 20
# Files that belong to a dataset's layout without being logs themselves.
_IGNORED_NAMES = frozenset({"labels.txt", "meta.txt", "README", "README.md", ".DS_Store"})
# Files beside logs (ground truth such as the simulator's frames.parquet, metadata) that are not
# sources unless recognised.
_SIDE_FILE_SUFFIXES = frozenset({".csv", ".yaml", ".yml", ".json", ".txt", ".md", ".parquet"})
ANNOTATION_COLUMNS = ("uuid", "label", "start_ns", "end_ns")


class SourceFormat(StrEnum):
    MCAP = "mcap"
    ROSBAG1 = "rosbag1"
    ROSBAG2 = "rosbag2"
    LEEDS = "leeds"
    CAD120 = "cad120"
    ANNOTATIONS = "annotations"
    UNKNOWN = "unknown"


@dataclass(frozen=True)
class Source:
    """One source to ingest.

    Attributes
    ----------
    path : Path
        The file, or the folder for rosbag2 and Leeds sources; a CAD-120 video's skeleton file.
    format : SourceFormat
    reason : str
        Why the format is ``unknown`` (empty otherwise).
    """

    path: Path
    format: SourceFormat
    reason: str = ""

    def files(self) -> list[Path]:
        """The files whose bytes make up the source, sorted."""
        if self.format is SourceFormat.CAD120:
            return cad120_layout.video_source_files(self.path)
        if self.path.is_dir():
            return sorted(p for p in self.path.rglob("*") if p.is_file())
        return [self.path]

    def size(self) -> int:
        return sum(p.stat().st_size for p in self.files())

    def sha256(self) -> str:
        """SHA-256 of the content: a file's bytes, or a folder's (a CAD-120 video's: the
        dataset root's) relative names and bytes."""
        digest = hashlib.sha256()
        base = self._names_base()
        for path in self.files():
            if base is not None:
                digest.update(str(path.relative_to(base)).encode() + b"\0")
            with open(path, "rb") as handle:
                while block := handle.read(_HASH_BLOCK):
                    digest.update(block)
        return digest.hexdigest()

    def _names_base(self) -> Path | None:
        """What the hashed file names are relative to; None for a one-file source."""
        if self.format is SourceFormat.CAD120:
            return cad120_layout.dataset_root(self.path)
        return self.path if self.path.is_dir() else None


def file_id_of(sha256: str) -> str:
    """A source's id: the first 16 hex digits of its SHA-256 (DESIGN §6)."""
    return sha256[:16]


def _magic(path: Path) -> bytes:
    try:
        with open(path, "rb") as handle:
            return handle.read(16)
    except OSError:
        return b""


def is_annotation_csv(path: Path) -> bool:
    """A CSV of ground-truth segments: a header naming uuid, label, start_ns and end_ns."""
    try:
        with open(path, encoding="utf-8") as handle:
            header = handle.readline().strip().split(",")
    except (OSError, UnicodeDecodeError):
        return False
    return all(column in header for column in ANNOTATION_COLUMNS)


def detect_file(path: Path) -> Source | None:
    """The format of one file from its first bytes; None for a side file that is no source."""
    if path.suffix.lower() in _SIDE_FILE_SUFFIXES:
        if path.suffix.lower() == ".csv" and is_annotation_csv(path):
            return Source(path, SourceFormat.ANNOTATIONS)
        return None
    head = _magic(path)
    if head.startswith(MCAP_MAGIC):
        return Source(path, SourceFormat.MCAP)
    if head.startswith(BAG_MAGIC):
        return Source(path, SourceFormat.ROSBAG1)
    if not head:
        return Source(path, SourceFormat.UNKNOWN, "the file is empty or unreadable")
    if head.startswith(SQLITE_MAGIC):
        reason = "an SQLite file outside a rosbag2 folder (its metadata.yaml is missing)"
        return Source(path, SourceFormat.UNKNOWN, reason)
    return Source(path, SourceFormat.UNKNOWN, "not an MCAP file, ROS bag or rosbag2 folder "
                  f"(starts with {head[:8]!r})")


def is_leeds_observation(folder: Path) -> bool:
    """A Leeds observation folder: ``skeleton/skl_*.txt`` inside."""
    skeleton = folder / "skeleton"
    return skeleton.is_dir() and any(skeleton.glob("skl_*.txt"))


def _is_rosbag2_storage(path: Path) -> bool:
    return path.suffix in (".db3", ".mcap") or _magic(path).startswith(SQLITE_MAGIC)


@dataclass(frozen=True)
class Waiting:
    """A path found that is not ready to read (see :mod:`ingest.arrivals`), and why."""

    path: Path
    reason: str


@dataclass
class Found:
    """What :func:`find_sources` found: the sources to read and the paths left waiting."""

    sources: list[Source]
    waiting: list[Waiting]


def discover(paths: list[Path]) -> list[Source]:
    """Every source under ``paths`` (files and folders, recursively), in a stable order."""
    return find_sources(paths).sources


def find_sources(paths: list[Path]) -> Found:
    """Every source under ``paths``, and every path left waiting, each in a stable order.

    A folder named on the command line is searched whatever its name (an inbox may well be a
    hidden folder); a file named there, and everything found inside a folder, is checked for a
    temporary name.
    """
    found: dict[Path, Source] = {}
    waiting: dict[Path, Waiting] = {}
    for given in paths:
        if not given.exists():
            raise MissingPathError(given)
        path = given.absolute()
        if path.is_file() and is_temporary_name(path.name):
            waiting[path] = Waiting(path, TEMPORARY_REASON)
            continue
        _walk(path, found, waiting)
    return Found([found[p] for p in sorted(found)], [waiting[p] for p in sorted(waiting)])


def _temporary_inside(folder: Path) -> Path | None:
    """The first file or folder with a temporary name inside a source folder, if any."""
    for path in sorted(folder.rglob("*")):
        if is_temporary_name(path.name) and path.name not in _IGNORED_NAMES:
            return path.relative_to(folder)
    return None


def _folder_source(path: Path, source: Source, found: dict[Path, Source],
                   waiting: dict[Path, Waiting]) -> None:
    inside = _temporary_inside(path)
    if inside is None:
        found[path] = source
    else:
        waiting[path] = Waiting(path, f"holds {str(inside)!r}, a {TEMPORARY_REASON}")


def _cad120_sources(folder: Path, found: dict[Path, Source], waiting: dict[Path, Waiting],
                    only: Path | None = None) -> None:
    """The videos of a CAD-120 activity folder (or just ``only``). A temporary name in the
    folder holds back all of them (the label files are shared); one in a video's image folder
    holds back that one."""
    shared = sorted(p.name for p in folder.iterdir() if is_temporary_name(p.name))
    for skeleton in [only] if only is not None else cad120_layout.video_files_in(folder):
        images = cad120_layout.image_folder(skeleton)
        own = sorted(p.name for p in images.iterdir() if is_temporary_name(p.name)) \
            if images is not None and images.is_dir() else []
        inside = (shared or own or [None])[0]
        if inside is None:
            found[skeleton] = Source(skeleton, SourceFormat.CAD120)
        else:
            waiting[skeleton] = Waiting(skeleton, f"{inside!r} beside it is a {TEMPORARY_REASON}")


def _walk(path: Path, found: dict[Path, Source], waiting: dict[Path, Waiting]) -> None:
    if path.is_file():
        if cad120_layout.is_video_file(path):  # one video named on the command line
            _cad120_sources(path.parent, found, waiting, only=path)
            return
        source = detect_file(path) if path.name not in _IGNORED_NAMES else None
        if source is not None:
            found[path] = source
        return
    if (path / "metadata.yaml").is_file():
        _folder_source(path, Source(path, SourceFormat.ROSBAG2), found, waiting)
        return
    if is_leeds_observation(path):
        _folder_source(path, Source(path, SourceFormat.LEEDS), found, waiting)
        return
    if cad120_layout.is_activity_folder(path):
        _cad120_sources(path, found, waiting)
        return
    if cad120_layout.IMAGE_FOLDER.match(path.name):
        return  # CAD-120 images: read by the videos of the annotation folders
    entries = sorted(os.scandir(path), key=lambda e: e.name)
    files = [Path(e.path) for e in entries if e.is_file() and e.name not in _IGNORED_NAMES
             and not is_temporary_name(e.name)]
    storage = [f for f in files if _is_rosbag2_storage(f)]
    # A folder of .db3 files with no metadata.yaml is a damaged rosbag2 folder, not loose logs.
    if storage and any(f.suffix == ".db3" for f in storage):
        found[path] = Source(path, SourceFormat.UNKNOWN, "a rosbag2 folder without metadata.yaml; "
                             "restore it (`ros2 bag reindex`) and ingest again")
        return
    for entry in entries:
        if entry.name in _IGNORED_NAMES:
            continue
        if is_temporary_name(entry.name):
            waiting[Path(entry.path)] = Waiting(Path(entry.path), TEMPORARY_REASON)
            continue
        _walk(Path(entry.path), found, waiting)
