"""``awh export foxglove``: a night's people, activities and key objects as a Foxglove MCAP file,
with a layout beside it.

This module reads the night from the catalog (:class:`~warehouse.catalog.CatalogReader`, the
night's partitions alone) and writes what :mod:`pipeline.foxglove_scene` builds with the
Foxglove SDK (its typed protobuf schemas). The activity of a document is the ``activities``
row the night's model wrote, the same row the night's report reads (its ``topic_name`` and
``proportion``); the key objects are those the encoder uses on the date
(:func:`pipeline.objects.key_objects_for`), manual and learned.

Both files are written under temporary names and renamed into place, so a failure leaves
neither (nor a half-written MCAP file where an older export was).
"""

from __future__ import annotations

import datetime as dt
import json
import logging
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc

from pipeline.config import Config
from pipeline.errors import PipelineError
from pipeline.foxglove_scene import (
    TRANSFORM_TOPIC,
    ActivitySpan,
    KeyObjectMark,
    TimedMessage,
    Track,
    layout,
    scene_messages,
)
from pipeline.objects import NoKeyObjectsError, key_objects_for
from reports.context import lit, rows
from warehouse.atomic import atomic_write_bytes, atomic_write_with
from warehouse.catalog import CatalogReader
from warehouse.lake import Warehouse
from warehouse.tables import JOINT_NAMES

log = logging.getLogger(__name__)

OBJECT_SOURCES = ("manual", "learned")
_NIGHT_TABLES = ("observations", "poses", "documents", "activities")


class ExportError(PipelineError):
    """Root of the errors of ``awh export``."""


class NoDocumentsError(ExportError):
    def __init__(self, date: dt.date) -> None:
        self.date = date
        super().__init__(f"no documents for {date}: nothing to export; run "
                         f"`awh nightly --date {date}` first")


class NoActivitiesError(ExportError):
    def __init__(self, date: dt.date) -> None:
        self.date = date
        super().__init__(f"the documents of {date} have no activities yet; run "
                         f"`awh nightly --date {date}` (its model stage) first")


class NoPosesError(ExportError):
    def __init__(self, date: dt.date) -> None:
        self.date = date
        super().__init__(f"no observation of {date} has poses; run "
                         f"`awh nightly --date {date}` again")


class ExportWriteError(ExportError):
    def __init__(self, path: Path, err: OSError) -> None:
        self.path = path
        super().__init__(f"cannot write the export {str(path)!r}: {err.strerror or err}; "
                         "nothing was written; choose another --out or free some space")


class UnknownObservationError(ExportError):
    def __init__(self, date: dt.date, uuids: Sequence[str]) -> None:
        self.date = date
        self.uuids = tuple(uuids)
        listed = ", ".join(repr(u) for u in self.uuids[:5])
        more = f" and {len(self.uuids) - 5} more" if len(self.uuids) > 5 else ""
        super().__init__(
            f"no observation with poses of uuid {listed}{more} on {date}; list them with "
            f"`awh sql \"SELECT DISTINCT uuid FROM observations WHERE date = '{date}' AND "
            "status = 'ok'\"`")


@dataclass(frozen=True)
class FoxgloveRequest:
    """What to export.

    Attributes
    ----------
    date : datetime.date
        The night (a date partition).
    out : Path
        The MCAP file to write; the layout goes beside it (:func:`layout_path`).
    uuids : tuple of str
        Only the observations of these tracked people (``observations.uuid``); all when empty.
    """

    date: dt.date
    out: Path
    uuids: tuple[str, ...] = ()


@dataclass(frozen=True)
class FoxgloveSummary:
    """What an export wrote."""

    path: Path
    layout_path: Path
    observations: int
    frames: int
    activities: int
    key_objects: dict[str, int] = field(default_factory=dict)
    first_ns: int = 0
    last_ns: int = 0


def layout_path(out: Path) -> Path:
    """The layout beside an export: ``night.mcap`` -> ``night.layout.json``."""
    return out.with_name(f"{out.stem}.layout.json")


def export_foxglove(warehouse: Warehouse, config: Config, request: FoxgloveRequest
                    ) -> FoxgloveSummary:
    """Write the Foxglove export of ``request.date`` and its layout; return what they hold.

    Raises :class:`NoDocumentsError` for a date without documents, :class:`NoActivitiesError`
    where its documents have no activities, and :class:`UnknownObservationError` for a uuid
    with no observation that has poses on the date; nothing is written then.
    """
    date = request.date
    with CatalogReader(warehouse, config.warehouse.time_zone, night=date,
                       night_tables=_NIGHT_TABLES) as db:
        if rows(db, "SELECT count(*) AS n FROM night.documents")[0]["n"] == 0:
            raise NoDocumentsError(date)
        observations = _observations(db, date, request.uuids)
        tracks = _tracks(db, observations)
        if not tracks:
            raise NoPosesError(date)
        spans = _activity_spans(db, date, {t.obs_id for t in tracks})
        start_ns = _source_start(db, observations, tracks)
    objects = key_object_marks(warehouse, date)
    first_ns, last_ns = _write(request.out, scene_messages(tracks, spans, objects, start_ns))
    frames = sum(len(t.log_time_ns) for t in tracks)
    counts = {s: sum(o.source == s for o in objects) for s in OBJECT_SOURCES}
    return FoxgloveSummary(request.out, layout_path(request.out), len(tracks), frames,
                           len(spans), counts, first_ns, last_ns)


def _observations(db: CatalogReader, date: dt.date, uuids: Sequence[str]
                  ) -> list[dict[str, object]]:
    """The date's usable observations (of ``uuids`` when given), by obs_id."""
    wanted = f"AND uuid IN ({', '.join(lit(u) for u in uuids)})" if uuids else ""
    found = rows(db, f"""
        SELECT o.obs_id, o.uuid, o.file_id FROM night.observations o
        WHERE o.status = 'ok' {wanted}
          AND EXISTS (SELECT 1 FROM night.poses p WHERE p.obs_id = o.obs_id)
        ORDER BY o.obs_id""")
    missing = sorted(set(uuids) - {r["uuid"] for r in found})
    if missing:
        raise UnknownObservationError(date, missing)
    return found


def _tracks(db: CatalogReader, observations: list[dict[str, object]]) -> list[Track]:
    """The map-frame joints of each observation as a :class:`Track`."""
    if not observations:
        return []
    listed = ", ".join(lit(str(o["obs_id"])) for o in observations)
    table = db.query(f"""
        SELECT obs_id, frame, log_time_ns, joint, x, y, z FROM night.poses
        WHERE obs_id IN ({listed}) ORDER BY obs_id, frame""")
    # The rows come sorted by obs_id, as ``observations`` is: each track is one slice.
    codes = table["obs_id"].combine_chunks().dictionary_encode().indices.to_numpy()
    bounds = np.flatnonzero(np.diff(codes)) + 1
    starts = np.concatenate([[0], bounds])
    stops = np.concatenate([bounds, [len(codes)]])
    return [_track(table.slice(a, b - a), str(o["obs_id"]), str(o["uuid"]))
            for a, b, o in zip(starts.tolist(), stops.tolist(), observations, strict=True)]


def _track(table: pa.Table, obs_id: str, uuid: str) -> Track:
    """One observation's rows of ``poses`` (sorted by frame) as arrays of shape (F, 15, 3)."""
    frame = table["frame"].to_numpy()
    frames, first = np.unique(frame, return_index=True)
    joint = pc.index_in(table["joint"].cast(pa.string()), pa.array(JOINT_NAMES)).to_numpy(
        zero_copy_only=False)
    xyz = np.full((len(frames), len(JOINT_NAMES), 3), np.nan)
    row = np.searchsorted(frames, frame)
    for k, axis in enumerate("xyz"):
        xyz[row, joint, k] = table[axis].to_numpy(zero_copy_only=False).astype(np.float64)
    log_time = table["log_time_ns"].to_numpy()[first].astype(np.int64)
    return Track(obs_id, uuid, log_time, xyz)


def _activity_spans(db: CatalogReader, date: dt.date, obs_ids: set[str]) -> list[ActivitySpan]:
    """The activity of each document of ``obs_ids`` over the document's frames."""
    found = rows(db, """
        SELECT d.doc_id, d.obs_id, d.segmentation, d.frame_ranges, a.topic_id, a.topic_name,
               a.proportion
        FROM night.documents d JOIN night.activities a USING (doc_id)
        ORDER BY d.doc_id""")
    if not found:
        raise NoActivitiesError(date)
    spans = []
    for r in found:
        if r["obs_id"] not in obs_ids:
            continue
        # Frame ranges are inclusive positions in the observation's frames.
        frames = np.concatenate([np.arange(fr["start_frame"], fr["end_frame"] + 1)
                                 for fr in r["frame_ranges"]]).astype(np.int64)
        spans.append(ActivitySpan(r["doc_id"], r["obs_id"], r["segmentation"], frames,
                                  int(r["topic_id"]), r["topic_name"], float(r["proportion"])))
    return spans


def _source_start(db: CatalogReader, observations: list[dict[str, object]],
                  tracks: list[Track]) -> int:
    """The log time the static messages go at: the start of the source logs the observations
    come from (so the map shows from the start of the robot's recording), else the first frame.
    ``raw_files`` is read whole: a source's row is in the partition of the date it started.
    """
    first_frame = min(int(t.log_time_ns.min()) for t in tracks)
    listed = ", ".join(lit(f) for f in sorted({str(o["file_id"]) for o in observations}))
    start = rows(db, f"SELECT min(first_time_ns) AS t FROM raw_files "
                     f"WHERE file_id IN ({listed})")[0]["t"]
    return int(start) if start is not None and start <= first_frame else first_frame


def key_object_marks(warehouse: Warehouse, date: dt.date) -> list[KeyObjectMark]:
    """The manual and the learned key objects the encoder would use on ``date``, manual first
    (either set may be missing: the export then draws the other, or none)."""
    marks = []
    for source in OBJECT_SOURCES:
        try:
            objects = key_objects_for(warehouse, source, date)
        except NoKeyObjectsError:
            log.info("no %s key objects for %s", source, date)
            continue
        marks += [KeyObjectMark(f"{source}:{o.name}", o.name, source, (o.x, o.y, o.z),
                                o.extent) for o in objects]
    return marks


def _write(out: Path, messages: Iterator[TimedMessage]) -> tuple[int, int]:
    """Write the MCAP file and its layout; return the first and last log times written (ns)."""
    span: list[tuple[int, int]] = []

    def write(tmp: Path) -> None:
        span.append(_write_mcap(tmp, messages))
        # The layout is written before the MCAP file is renamed into place: a failure here
        # leaves no export behind.
        atomic_write_bytes(layout_path(out), (json.dumps(layout(), indent=1) + "\n").encode())

    try:
        atomic_write_with(out, write)
    except OSError as err:
        raise ExportWriteError(out, err) from err
    return span[0]


def _write_mcap(path: Path, messages: Iterator[TimedMessage]) -> tuple[int, int]:
    """An MCAP file of ``messages`` (a channel a topic, each message at its log time, in the
    order given); return the first and last log times (ns)."""
    import foxglove
    from foxglove.channels import FrameTransformChannel, SceneUpdateChannel

    # A context of its own: channels of the SDK's global context would stay registered (and
    # log into any other open writer) after the export.
    context = foxglove.Context()
    channels = {}
    times = []
    with foxglove.open_mcap(path, allow_overwrite=True, context=context):
        for time_ns, topic, message in messages:
            if topic not in channels:
                kind = FrameTransformChannel if topic == TRANSFORM_TOPIC else SceneUpdateChannel
                channels[topic] = kind(topic, context=context)
            channels[topic].log(message, log_time=time_ns)
            times.append(time_ns)
    log.info("wrote %d messages on %d topics to %s", len(times), len(channels), path)
    return times[0], times[-1]
