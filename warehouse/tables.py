"""The registry of every table in the lake: its Arrow schema, layer and file layout (DESIGN §4).

A table lives at ``lake/<name>/date=YYYY-MM-DD/<part>.parquet``. The partition column ``date`` is
not stored in the files: it comes from the directory name (hive partitioning), so the schemas below
leave it out and the catalog adds it as a ``DATE`` column.

Bronze tables keep one file per source (``<file_id>.parquet``) so that one source can be replaced
without touching the others; silver and gold tables keep one file per partition
(``part-0.parquet``) and a recomputed partition is replaced whole.

Conventions: snake_case names; times are int64 nanoseconds since the epoch (``*_ns``) with a UTC
``TIMESTAMP`` (microseconds) beside them where a person reads them; distances are metres; angles
radians.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

import pyarrow as pa

from warehouse.errors import WarehouseError

PARTITION_COLUMN = "date"
"""Name of the hive partition column of every partitioned table."""

JOINT_NAMES = (
    "head", "neck", "torso",
    "left_shoulder", "left_elbow", "left_hand",
    "right_shoulder", "right_elbow", "right_hand",
    "left_hip", "left_knee", "left_foot",
    "right_hip", "right_knee", "right_foot",
)  # fmt: skip
"""The 15 joints of the skeleton tracker, the values of ``skeleton_joints.joint`` (DESIGN §5)."""

TIMESTAMP = pa.timestamp("us", tz="UTC")
"""Human-readable times: microseconds, UTC (DuckDB's TIMESTAMPTZ); exact times are ``*_ns``."""


class Layer(StrEnum):
    """Where a table stands in the pipeline."""

    BRONZE = "bronze"
    SILVER = "silver"
    GOLD = "gold"
    LEDGER = "ledger"


class FileLayout(StrEnum):
    """How a partition is split into files."""

    PER_SOURCE = "per_source"
    """One file per source file (``<file_id>.parquet``); sources are replaced one at a time."""
    PER_PARTITION = "per_partition"
    """One file per partition (``part-0.parquet``); a partition is replaced whole."""


@dataclass(frozen=True)
class TableSpec:
    """One table of the lake.

    Attributes
    ----------
    name : str
        Table name, also its directory under ``lake/`` and its view in the catalog.
    layer : Layer
        Bronze (ingest), silver (transforms), gold (models) or ledger.
    schema : pyarrow.Schema
        Columns stored in the Parquet files, without the partition column.
    layout : FileLayout
        One file per source or one per partition.
    description : str
        One line for ``awh status`` and the README.
    """

    name: str
    layer: Layer
    schema: pa.Schema
    layout: FileLayout
    description: str

    @property
    def per_source(self) -> bool:
        return self.layout is FileLayout.PER_SOURCE


def _schema(*fields: tuple[str, pa.DataType]) -> pa.Schema:
    return pa.schema([pa.field(name, dtype) for name, dtype in fields])


_TOPIC_COUNT = pa.struct(
    [
        ("topic", pa.string()),
        ("msgtype", pa.string()),
        ("role", pa.string()),  # skeleton, tf, robot_pose, ...; null for a type we do not read
        ("messages", pa.int64()),
        ("dead_letters", pa.int64()),
    ]
)

_FRAME_RANGE = pa.struct([("start_frame", pa.int32()), ("end_frame", pa.int32())])

_STAMPED = (
    ("file_id", pa.string()),
    ("topic", pa.string()),
    ("log_time_ns", pa.int64()),
    ("stamp_ns", pa.int64()),
)

_SPECS: tuple[TableSpec, ...] = (
    # Bronze: what the logs hold, decoded, one file per source.
    TableSpec(
        "raw_files",
        Layer.BRONZE,
        _schema(
            ("file_id", pa.string()),
            ("path", pa.string()),
            ("size", pa.int64()),
            ("sha256", pa.string()),
            ("format", pa.string()),
            ("profile", pa.string()),
            ("topic_counts", pa.list_(_TOPIC_COUNT)),
            ("first_time_ns", pa.int64()),
            ("last_time_ns", pa.int64()),
            ("first_time", TIMESTAMP),
            ("last_time", TIMESTAMP),
            ("status", pa.string()),  # ok | partial | failed
            ("error", pa.string()),
            ("recording", pa.string()),  # <folder>/<name>: the split files of one recording
            ("static_transforms", pa.int64()),  # /tf_static transforms it logged
            ("ingested_at", TIMESTAMP),
            ("code_version", pa.string()),
        ),
        FileLayout.PER_SOURCE,
        "one row per source file: hash, format, message counts per topic, status",
    ),
    TableSpec(
        "skeleton_joints",
        Layer.BRONZE,
        _schema(
            *_STAMPED,
            ("uuid", pa.string()),
            ("user_id", pa.int32()),
            ("frame_id", pa.string()),
            ("joint", pa.string()),
            ("x", pa.float64()),
            ("y", pa.float64()),
            ("z", pa.float64()),
            ("confidence", pa.float32()),
        ),
        FileLayout.PER_SOURCE,
        "one row per joint per skeleton message, camera frame, metres; missing joints are null",
    ),
    TableSpec(
        "robot_poses",
        Layer.BRONZE,
        _schema(
            *_STAMPED,
            ("frame_id", pa.string()),
            ("x", pa.float64()),
            ("y", pa.float64()),
            ("z", pa.float64()),
            ("qx", pa.float64()),
            ("qy", pa.float64()),
            ("qz", pa.float64()),
            ("qw", pa.float64()),
        ),
        FileLayout.PER_SOURCE,
        "the robot's pose in the map",
    ),
    TableSpec(
        "joint_states",
        Layer.BRONZE,
        _schema(
            *_STAMPED,
            ("name", pa.string()),
            ("position", pa.float64()),
            ("velocity", pa.float64()),
            ("effort", pa.float64()),
        ),
        FileLayout.PER_SOURCE,
        "one row per named joint per message (ptu_pan, ptu_tilt in radians)",
    ),
    TableSpec(
        "tf",
        Layer.BRONZE,
        _schema(
            *_STAMPED,
            ("parent", pa.string()),
            ("child", pa.string()),
            ("tx", pa.float64()),
            ("ty", pa.float64()),
            ("tz", pa.float64()),
            ("qx", pa.float64()),
            ("qy", pa.float64()),
            ("qz", pa.float64()),
            ("qw", pa.float64()),
            ("is_static", pa.bool_()),
        ),
        FileLayout.PER_SOURCE,
        "one row per transform of /tf and /tf_static",
    ),
    TableSpec(
        "point_clouds",
        Layer.BRONZE,
        _schema(
            *_STAMPED,
            ("cloud_id", pa.string()),
            ("frame_id", pa.string()),
            ("width", pa.int32()),
            ("height", pa.int32()),
            ("n_points", pa.int64()),
            ("fields", pa.string()),
            ("is_dense", pa.bool_()),
        ),
        FileLayout.PER_SOURCE,
        "one header row per point-cloud sweep; points in cloud_points",
    ),
    TableSpec(
        "cloud_points",
        Layer.BRONZE,
        _schema(
            ("file_id", pa.string()),
            ("cloud_id", pa.string()),
            ("x", pa.float32()),
            ("y", pa.float32()),
            ("z", pa.float32()),
            ("rgb", pa.uint32()),
        ),
        FileLayout.PER_SOURCE,
        "the points of each sweep, in the cloud's own frame, metres",
    ),
    TableSpec(
        "images",
        Layer.BRONZE,
        _schema(
            *_STAMPED,
            ("frame_id", pa.string()),
            ("format", pa.string()),
            ("size_bytes", pa.int64()),
        ),
        FileLayout.PER_SOURCE,
        "references to logged images (no pixels)",
    ),
    TableSpec(
        "dead_letters",
        Layer.BRONZE,
        _schema(
            ("file_id", pa.string()),
            ("topic", pa.string()),
            ("log_time_ns", pa.int64()),
            ("msgtype", pa.string()),
            ("error", pa.string()),
        ),
        FileLayout.PER_SOURCE,
        "messages that failed to decode, with the error",
    ),
    TableSpec(
        "tracker_joints",
        Layer.BRONZE,
        _schema(
            ("file_id", pa.string()),
            ("topic", pa.string()),
            ("tracker", pa.string()),  # openni, azure, or the name of an awh.toml mapping
            ("joint", pa.string()),  # ours, one of JOINT_NAMES
            ("source_joint", pa.string()),  # the tracker's: head_<N>, SPINE_NAVEL, ...
            ("log_time_ns", pa.int64()),  # the topic's first message in the source
        ),
        FileLayout.PER_SOURCE,
        "which of a tracker's joints each of our 15 was read from, per source and topic",
    ),
    TableSpec(
        "annotations",
        Layer.BRONZE,
        _schema(
            ("annotation_id", pa.string()),
            ("file_id", pa.string()),
            ("uuid", pa.string()),
            ("label", pa.string()),
            ("start_frame", pa.int32()),
            ("end_frame", pa.int32()),
            ("start_ns", pa.int64()),
            ("end_ns", pa.int64()),
        ),
        FileLayout.PER_SOURCE,
        "ground-truth activity segments where a dataset has them (inclusive frames)",
    ),
    TableSpec(
        "subactivities",
        Layer.BRONZE,
        _schema(
            ("annotation_id", pa.string()),
            ("file_id", pa.string()),
            ("uuid", pa.string()),
            ("activity", pa.string()),  # the annotation (high-level activity) it is part of
            ("label", pa.string()),
            ("affordances", pa.list_(pa.string())),  # one per object, in object-file order
            ("start_frame", pa.int32()),
            ("end_frame", pa.int32()),
            ("start_ns", pa.int64()),
            ("end_ns", pa.int64()),
        ),
        FileLayout.PER_SOURCE,
        "segments inside an annotated activity (CAD-120 sub-activities; inclusive frames)",
    ),
    TableSpec(
        "object_tracks",
        Layer.BRONZE,
        _schema(
            *_STAMPED,
            ("uuid", pa.string()),  # the person's uuid in skeleton_joints (the video)
            ("frame", pa.int32()),  # 0-based frame of the video
            ("frame_id", pa.string()),  # frame of x, y, z, as skeleton_joints.frame_id
            ("object_id", pa.string()),  # the object's type, suffixed _<k> where repeated
            ("object_type", pa.string()),
            ("object_number", pa.int32()),  # k of the dataset's <video>_obj<k> file
            ("u1", pa.int32()),  # the image box used (inclusive pixels), null before the
            ("v1", pa.int32()),  # first valid one
            ("u2", pa.int32()),
            ("v2", pa.int32()),
            ("box_reused", pa.bool_()),  # this frame's box was empty or out of range
            ("x", pa.float64()),
            ("y", pa.float64()),
            ("z", pa.float64()),
            ("n_points", pa.int32()),  # depth pixels behind x, y, z
        ),
        FileLayout.PER_SOURCE,
        "per-frame 3D positions of moving objects, camera optical frame, metres; null unknown",
    ),
    # Silver: derived by the pure transforms, one file per partition.
    TableSpec(
        "refined_joints",
        Layer.SILVER,
        _schema(
            *_STAMPED,
            ("uuid", pa.string()),
            ("joint", pa.string()),
            ("x", pa.float64()),  # camera optical frame, metres: refined, or the tracker's
            ("y", pa.float64()),
            ("z", pa.float64()),  # the tracker's depth of the same body joint (pose.merge)
            ("u", pa.float64()),  # the pose model's pixel in the image; null where kept
            ("v", pa.float64()),
            ("score", pa.float32()),  # the model's score; null where it did not run
            ("refined", pa.bool_()),
            ("image_log_time_ns", pa.int64()),  # the image used; null where none
            ("model", pa.string()),  # first 16 hex digits of the model file's SHA-256
        ),
        FileLayout.PER_PARTITION,
        "skeleton_joints with each joint's pixel from a 2D pose model on the RGB frame "
        "(awh refine)",
    ),
    TableSpec(
        "observations",
        Layer.SILVER,
        _schema(
            ("obs_id", pa.string()),
            ("uuid", pa.string()),
            ("file_id", pa.string()),
            ("start_ns", pa.int64()),
            ("end_ns", pa.int64()),
            ("start_time", TIMESTAMP),
            ("end_time", TIMESTAMP),
            ("n_frames", pa.int32()),
            ("waypoint", pa.string()),
            ("robot_x", pa.float64()),
            ("robot_y", pa.float64()),
            ("status", pa.string()),  # ok | failed
            ("error", pa.string()),
        ),
        FileLayout.PER_PARTITION,
        "one tracked person: a uuid's frames, split at gaps",
    ),
    TableSpec(
        "poses",
        Layer.SILVER,
        _schema(
            ("obs_id", pa.string()),
            ("frame", pa.int32()),
            ("log_time_ns", pa.int64()),
            ("joint", pa.string()),
            ("cx", pa.float64()),
            ("cy", pa.float64()),
            ("cz", pa.float64()),
            ("x", pa.float64()),
            ("y", pa.float64()),
            ("z", pa.float64()),
            ("confidence", pa.float32()),
        ),
        FileLayout.PER_PARTITION,
        "joints per observation frame: camera xyz and map xyz, metres",
    ),
    TableSpec(
        "object_poses",
        Layer.SILVER,
        _schema(
            ("obs_id", pa.string()),
            ("frame", pa.int32()),  # frame of the observation, as poses.frame
            ("log_time_ns", pa.int64()),
            ("object_id", pa.string()),  # object_tracks.object_id: the object's type
            ("x", pa.float64()),
            ("y", pa.float64()),
            ("z", pa.float64()),
        ),
        FileLayout.PER_PARTITION,
        "moving objects per observation frame (from object_tracks): map xyz, metres; null "
        "unknown",
    ),
    TableSpec(
        "key_objects",
        Layer.SILVER,
        _schema(
            ("object_id", pa.string()),
            ("name", pa.string()),
            ("x", pa.float64()),
            ("y", pa.float64()),
            ("z", pa.float64()),
            ("extent_x", pa.float64()),
            ("extent_y", pa.float64()),
            ("extent_z", pa.float64()),
            ("source", pa.string()),  # manual | learned | candidate (the learner's state)
            ("support", pa.int64()),
        ),
        FileLayout.PER_PARTITION,
        "key objects in the map frame, manual or learned; the partition date is the map date",
    ),
    TableSpec(
        "documents",
        Layer.SILVER,
        _schema(
            ("doc_id", pa.string()),
            ("obs_id", pa.string()),
            ("segmentation", pa.string()),  # whole | clip | concat
            ("frame_ranges", pa.list_(_FRAME_RANGE)),
            ("n_frames", pa.int32()),
            ("label", pa.string()),
            ("start_ns", pa.int64()),
            ("start_time", TIMESTAMP),
        ),
        FileLayout.PER_PARTITION,
        "what the encoder runs on: a whole observation, an annotated clip, or their concatenation",
    ),
    TableSpec(
        "qsr_intervals",
        Layer.SILVER,
        _schema(
            ("doc_id", pa.string()),
            ("interval_id", pa.int32()),
            ("graph", pa.string()),  # camera | map
            ("subject", pa.string()),
            ("object", pa.string()),
            ("value", pa.string()),
            ("start_frame", pa.int32()),
            ("end_frame", pa.int32()),
        ),
        FileLayout.PER_PARTITION,
        "maximal runs of an equal qualitative relation (inclusive frames)",
    ),
    TableSpec(
        "interval_edges",
        Layer.SILVER,
        _schema(
            ("doc_id", pa.string()),
            ("src", pa.int32()),
            ("dst", pa.int32()),
            ("allen", pa.string()),
        ),
        FileLayout.PER_PARTITION,
        "arcs of the interval graphs, labelled with the normalised Allen relation",
    ),
    TableSpec(
        "codebook",
        Layer.SILVER,
        _schema(
            ("codeword_id", pa.int64()),
            ("text", pa.string()),
            ("length", pa.int8()),
            ("first_seen", pa.date32()),
        ),
        FileLayout.PER_PARTITION,
        "append-only: each codeword once, in the partition of the date it was first seen",
    ),
    TableSpec(
        "codeword_counts",
        Layer.SILVER,
        _schema(
            ("doc_id", pa.string()),
            ("codeword_id", pa.int64()),
            ("count", pa.int32()),
        ),
        FileLayout.PER_PARTITION,
        "the bag of codewords of each document",
    ),
    # Gold: model outputs.
    TableSpec(
        "model_runs",
        Layer.GOLD,
        _schema(
            ("run_id", pa.string()),
            ("model_kind", pa.string()),  # random | kmeans | lsa | lda_gibbs | vb | svm
            ("experiment", pa.string()),
            ("params", pa.string()),  # JSON
            ("topics", pa.int32()),
            ("vocabulary_size", pa.int32()),
            ("n_documents", pa.int32()),
            ("input_fingerprint", pa.string()),
            ("code_version", pa.string()),
        ),
        FileLayout.PER_PARTITION,
        "one row per model fit, with its parameters and the fingerprint of its inputs",
    ),
    TableSpec(
        "topic_words",
        Layer.GOLD,
        _schema(
            ("run_id", pa.string()),
            ("topic_id", pa.int32()),
            ("codeword_id", pa.int64()),
            ("weight", pa.float64()),
        ),
        FileLayout.PER_PARTITION,
        "the weight of each codeword in each topic",
    ),
    TableSpec(
        "document_topics",
        Layer.GOLD,
        _schema(
            ("run_id", pa.string()),
            ("doc_id", pa.string()),
            ("topic_id", pa.int32()),
            ("proportion", pa.float64()),
        ),
        FileLayout.PER_PARTITION,
        "topic proportions of each document",
    ),
    TableSpec(
        "activities",
        Layer.GOLD,
        _schema(
            ("doc_id", pa.string()),
            ("obs_id", pa.string()),
            ("run_id", pa.string()),
            ("topic_id", pa.int32()),
            ("topic_name", pa.string()),
            ("proportion", pa.float64()),
            ("start_time", TIMESTAMP),
            ("end_time", TIMESTAMP),
            ("waypoint", pa.string()),
            ("key_objects", pa.list_(pa.string())),
        ),
        FileLayout.PER_PARTITION,
        "per document its dominant topic with a readable name, time, place and key objects",
    ),
    TableSpec(
        "evaluations",
        Layer.GOLD,
        _schema(
            ("run_id", pa.string()),
            ("metric", pa.string()),
            ("value", pa.float64()),
            ("detail", pa.string()),
        ),
        FileLayout.PER_PARTITION,
        "metrics of model runs and object maps (v_measure, nmi, precision, ...)",
    ),
)

TABLES: dict[str, TableSpec] = {spec.name: spec for spec in _SPECS}
"""Every table of the lake by name, in pipeline order."""


class UnknownTableError(WarehouseError):
    def __init__(self, name: str) -> None:
        self.name = name
        super().__init__(
            f"unknown table {name!r}; the tables are: {', '.join(TABLES)}"
        )


def table_spec(name: str) -> TableSpec:
    """Return the spec of table ``name``; raise :class:`UnknownTableError` if there is none."""
    try:
        return TABLES[name]
    except KeyError:
        raise UnknownTableError(name) from None
