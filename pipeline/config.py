"""``awh.toml``: every parameter of the pipeline, with the paper's values as defaults (DESIGN §10).

The file has one table per section below. Every key is optional; a key that is not a parameter
is an error naming the closest valid key, and a value of the wrong type is an error naming the
key and the type it needs. A warehouse keeps the full configuration it was created with in its
own ``awh.toml``.
"""

from __future__ import annotations

import dataclasses
import difflib
import itertools
import json
import tomllib
import typing
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

from pipeline.errors import ConfigError
from transforms.codewords import GraphPathParams
from transforms.errors import InvalidParameterError
from transforms.objects_params import EvidenceParams, SegmentationParams
from transforms.params import QSRParams
from warehouse.tables import JOINT_NAMES as JOINTS

CALCULI = ("tpcc", "qdc", "qtc")
QTC_VARIANTS = ("qtc_b", "qtc_c", "qtc_bc")
TRACKED = "tracked"
"""The object source of datasets with moving objects only (CAD-120): no static key objects."""
OBJECT_SOURCES = ("manual", "learned", TRACKED)
DEVICES = ("auto", "cpu", "cuda")


def _param(default: Any, help: str) -> Any:
    """A field with its help text, written as a comment by :func:`to_toml`."""
    if isinstance(default, list | dict):
        return field(default_factory=lambda: type(default)(default), metadata={"help": help})
    return field(default=default, metadata={"help": help})


@dataclass(frozen=True)
class WarehouseSection:
    time_zone: str = _param("UTC", "IANA time zone that defines an observation's date partition")
    seed: int = _param(0, "base seed; each night's seed is derived from it and the date")
    inbox: str = _param("", "folder the nightly run ingests new logs from; "
                        "empty: <warehouse>/inbox")


@dataclass(frozen=True)
class IngestSection:
    workers: int = _param(0, "processes that read sources in parallel; 0: one per core")
    topic_roles: dict[str, str] = _param(
        {}, "topic -> role (skeleton, tf, robot_pose, joint_states, point_cloud, image) for "
        "robots whose topics the message type alone does not place"
    )
    quiet_period_s: float = _param(
        30.0, "a source is read once its files have not changed for this long, seconds (a "
        "copy or recording still under way waits for a later run); 0: read everything now")
    tracker_gap_s: float = _param(
        2.0, "openni_tracker, Azure Kinect and mapped trackers number their people: a number "
        "unseen for longer than this starts a new person (uuid), seconds")
    azure_joints: dict[str, str] = _param(
        {}, "our joint -> Azure Kinect body-tracking joint (e.g. torso = \"SPINE_CHEST\"), "
        "over the defaults (torso SPINE_NAVEL, hands HAND_*, feet FOOT_*)")
    trackers: dict[str, dict[str, str]] = _param(
        {}, "other trackers: [ingest.trackers.<name>] tables of topic, msgtype, people, "
        "person_id, joints, joint, position, confidence and our joint names (README)")


@dataclass(frozen=True)
class ObservationsSection:
    gap_split_s: float = _param(2.0, "a uuid's frames are split into observations at gaps longer "
                                "than this, seconds")
    camera_height_m: float = _param(1.66, "camera height above the robot base for sources "
                                    "without tf, metres")
    tf_margin_s: float = _param(30.0, "transforms and robot states read beyond each edge of a "
                                "day, from the neighbouring days, seconds")


@dataclass(frozen=True)
class ObjectsSection:
    source: str = _param("manual", "static key objects the encoder uses: manual, learned, or "
                         "tracked (none: only each observation's moving objects, which are "
                         "always used where object_tracks has them)")
    manual_file: str = _param("", "YAML or CSV file of named key objects, imported as the "
                              "manual set")
    voxel_size_m: float = _param(0.02, "learned set: voxel grid the fused sweeps are "
                                 "downsampled on, metres")
    plane_distance_m: float = _param(0.02, "learned set: RANSAC inlier distance to a plane, "
                                     "metres")
    plane_band_m: float = _param(0.04, "learned set: points this close to a removed plane and "
                                 "touching it are removed with it (its noise shell), metres")
    plane_iterations: int = _param(500, "learned set: RANSAC iterations per plane")
    plane_sample_points: int = _param(20000, "learned set: RANSAC proposes each plane from at "
                                      "most this many points (a strided subsample)")
    horizontal_tolerance: float = _param(0.05, "learned set: a plane is horizontal when "
                                         "|normal z| >= 1 - this")
    plane_normal_min_cos: float = _param(0.8, "learned set: a plane's patches hold only points "
                                         "whose surface normal is this close to the plane's "
                                         "(cosine)")
    max_planes: int = _param(40, "learned set: most planes searched by repeated RANSAC")
    plane_min_area_m2: float = _param(1.8, "learned set: a connected planar patch this large "
                                      "is structure (wall, floor) and removed, square metres")
    support_min_area_m2: float = _param(0.25, "learned set: a horizontal patch this large is a "
                                        "support surface (counter or table top) and removed, "
                                        "square metres")
    cluster_eps_m: float = _param(0.05, "learned set: DBSCAN neighbourhood radius, metres")
    cluster_min_points: int = _param(8, "learned set: DBSCAN core-point count")
    candidate_min_points: int = _param(20, "learned set: clusters with fewer points are noise")
    candidate_max_extent_m: float = _param(2.0, "learned set: clusters longer than this along "
                                           "an axis are structure, not objects, metres")
    candidate_min_width_m: float = _param(0.08, "learned set: clusters narrower than this "
                                          "along two axes are edges, not objects, metres")
    reach_m: float = _param(0.2, "learned set: a hand this close to a candidate's points is "
                            "within reach, metres")
    slow_speed_m_s: float = _param(0.15, "learned set: a hand slower than this has stopped to "
                                   "interact, metres per second")
    min_support: int = _param(20, "learned set: slow hand samples within reach, accumulated "
                              "over the nights seen, that make a candidate a key object")
    max_gap_s: float = _param(2.0, "learned set: no hand speed across a gap between samples "
                              "longer than this, seconds")
    match_radius_m: float = _param(0.2, "learned set: a candidate keeps the id of the previous "
                                   "night's candidate within this distance, metres")
    evaluation_radius_m: float = _param(0.3, "evaluation: a learned object matches a manual "
                                        "one within this distance, metres")


@dataclass(frozen=True)
class QSRSection:
    calculi: list[str] = _param(list(CALCULI), "calculi used: tpcc, qdc, qtc")
    tpcc_origin: str = _param("head", "TPCC origin joint (camera frame)")
    tpcc_relatum: str = _param("torso", "TPCC relatum joint")
    tpcc_referents: list[str] = _param(
        ["left_hand", "right_hand", "left_shoulder", "right_shoulder"], "TPCC referent joints"
    )
    qdc_subjects: list[str] = _param(["left_hand", "right_hand", "torso"],
                                     "joints related to each key object by QDC and QTC (map "
                                     "frame)")
    qdc_boundaries_m: list[float] = _param([0.25, 0.5, 1.0], "QDC distance boundaries Δ, metres")
    qdc_labels: list[str] = _param(["touch", "near", "medium", "ignore"],
                                   "QDC labels, one more than boundaries; the last is dropped")
    qtc_variant: str = _param("qtc_b", "QTC variant: qtc_b, qtc_c or qtc_bc")
    qtc_bc_threshold_m: float = _param(1.22, "QTC_BC only: at or under this distance the QTC_C "
                                       "form, over it the QTC_B form, metres")
    qtc_quantisation_m: float = _param(0.1, "QTC quantisation: movement at or under this per "
                                       "frame counts as still, metres; the paper gives none, "
                                       "0.1 scored best in `awh experiment sensitivity`")
    filter_window: int = _param(10, "window n of the mode filter applied to every relation")


@dataclass(frozen=True)
class CodewordsSection:
    max_path_nodes: int = _param(4, "η: the longest graph path, in nodes")
    max_rows: int = _param(2, "ρ: the most distinct interval rows one path may involve")
    subject_types: dict[str, str] = _param(
        {"left_hand": "hand", "right_hand": "hand", "left_shoulder": "shoulder",
         "right_shoulder": "shoulder", "torso": "torso"},
        "joint -> subject type in codeword labels",
    )


@dataclass(frozen=True)
class ModelsSection:
    low_pass_min_docs: int = _param(5, "low-pass filter f: keep codewords present in at least "
                                    "this many documents")
    alpha: float = _param(0.5, "LDA document-topic prior α (batch Gibbs)")
    beta: float = _param(0.03, "LDA topic-word prior β (batch Gibbs)")
    gibbs_iterations: int = _param(1000, "collapsed Gibbs sweeps over the corpus")
    lsa_rank: int = _param(0, "LSA rank; 0: the elbow of the singular values")
    classification_threshold: float = _param(0.3, "a document is classified when its largest "
                                             "topic proportion exceeds this")


@dataclass(frozen=True)
class VBSection:
    seed_alpha: float = _param(0.005, "α of the Gibbs run that seeds the first night")
    seed_beta: float = _param(0.01, "β of the Gibbs run that seeds the first night")
    alpha: float = _param(0.5, "online VB document-topic prior α: batch LDA's (models.alpha), "
                          "not the paper's 0.005, which in benchmarks/vb_study.py scored "
                          "V-measure 0.484 against 0.498 and in the planted nightly test 1.05x "
                          "batch LDA's held-out perplexity against 1.015x")
    eta: float = _param(0.03, "online VB topic-word prior η, also given to new codewords: batch "
                        "LDA's β (models.beta), not the paper's 0.01, which in "
                        "benchmarks/vb_study.py scored held-out perplexity 630 against 608 "
                        "(V-measure within 0.01)")
    batch_size: int = _param(5, "documents per mini-batch")
    kappa: float = _param(0.7, "learning-rate decay κ in (0.5, 1]: rate (τ0 + t)^-κ")
    tau0: float = _param(10.0, "learning-rate delay τ0 >= 0")
    gamma_tolerance: float = _param(1e-3, "E-step stops when the mean change of γ is under this")
    initial_topics: int = _param(0, "topics on the first night; 0: the number of key objects")
    topics_added_per_night: int = _param(1, "topics added each night")
    new_topic_mass: float = _param(0.1, "a topic added at night starts at η plus this share of "
                                   "the current topics' mean mass, spread evenly; 0: at the "
                                   "prior (the paper's), where it takes the first tokens of "
                                   "every new codeword (planted nightly test: 1.15x batch "
                                   "LDA's held-out perplexity at 0, 1.015x at 0.1)")
    min_documents: int = _param(3, "online VB's low-pass filter f: a codeword enters the model "
                                "once seen in this many documents over the nights so far, "
                                "held back until then; 1: none (the paper's Experiment 3), "
                                "where VB's V-measure fell 0.08 under batch LDA's, against "
                                "0.01 at 3 (benchmarks/vb_study.py)")
    prune_threshold: float = _param(0.01, "a topic whose share of use falls under this is pruned")
    retire_below: float = _param(0.01, "at the end of a night, a codeword whose mass in the model "
                                 "(expected tokens over every topic) has decayed under this is "
                                 "dropped, and comes back as a new one; 0: every codeword stays "
                                 "(the paper's), and the model widens every night")
    pending_nights: int = _param(30, "a codeword the low-pass filter holds back is forgotten "
                                 "after this many nights without a document bringing it; 0: "
                                 "held back for ever, and the held-back set grows every night")
    device: str = _param("auto", "torch device: auto (CUDA when present), cpu or cuda")
    threads: int = _param(1, "CPU threads of the VB update; 1 is fastest on small mini-batches")
    e_step_dtype: str = _param("float64", "VB E-step precision: float64 repeats scikit-learn's "
                                          "loop; float32 is ~1.3x faster on large mini-batches")


@dataclass(frozen=True)
class Config:
    """The whole configuration; ``Config()`` is the paper's defaults."""

    warehouse: WarehouseSection = field(default_factory=WarehouseSection)
    ingest: IngestSection = field(default_factory=IngestSection)
    observations: ObservationsSection = field(default_factory=ObservationsSection)
    objects: ObjectsSection = field(default_factory=ObjectsSection)
    qsr: QSRSection = field(default_factory=QSRSection)
    codewords: CodewordsSection = field(default_factory=CodewordsSection)
    models: ModelsSection = field(default_factory=ModelsSection)
    vb: VBSection = field(default_factory=VBSection)


_TYPE_NAMES = {
    int: "an integer",
    float: "a number",
    str: "a string",
    bool: "true or false",
    list[str]: "a list of strings",
    list[float]: "a list of numbers",
    dict[str, str]: "a table of strings",
    dict[str, dict[str, str]]: "a table of tables of strings",
}


def _fits(value: Any, expected: Any) -> bool:
    if expected is bool:
        return isinstance(value, bool)
    if expected is int:
        return isinstance(value, int) and not isinstance(value, bool)
    if expected is float:
        return isinstance(value, int | float) and not isinstance(value, bool)
    if expected is str:
        return isinstance(value, str)
    origin, args = typing.get_origin(expected), typing.get_args(expected)
    if origin is list:
        return isinstance(value, list) and all(_fits(item, args[0]) for item in value)
    if origin is dict:
        return isinstance(value, dict) and all(
            _fits(k, args[0]) and _fits(v, args[1]) for k, v in value.items()
        )
    raise TypeError(f"unsupported parameter type {expected!r}")


def _closest(name: str, options: list[str]) -> str:
    match = difflib.get_close_matches(name, options, n=1, cutoff=0.0)
    return f"; did you mean {match[0]!r}?" if match else ""


def _build_section(source: str, section: str, cls: type, values: dict[str, Any]) -> Any:
    hints = typing.get_type_hints(cls)
    known = [f.name for f in fields(cls)]
    kwargs = {}
    for key, value in values.items():
        if key not in hints:
            options = [f"{section}.{k}" for k in known]
            raise ConfigError(source, f"unknown key {section + '.' + key!r}"
                              f"{_closest(f'{section}.{key}', options)}")
        if not _fits(value, hints[key]):
            raise ConfigError(
                source,
                f"{section}.{key} must be {_TYPE_NAMES[hints[key]]}, got {value!r} "
                f"({type(value).__name__})",
            )
        kwargs[key] = float(value) if hints[key] is float else value
    return cls(**kwargs)


def config_from_dict(data: dict[str, Any], source: str = "configuration") -> Config:
    """Build and validate a :class:`Config` from parsed TOML."""
    hints = typing.get_type_hints(Config)
    sections = {}
    for section, values in data.items():
        if section not in hints:
            keys = list(hints) + [f"{s}.{f.name}" for s in hints for f in fields(hints[s])]
            raise ConfigError(source, f"unknown key {section!r}{_closest(section, keys)}")
        if not isinstance(values, dict):
            raise ConfigError(source, f"{section} must be a table ([{section}]), got {values!r}")
        sections[section] = _build_section(source, section, hints[section], values)
    config = Config(**sections)
    validate(config, source)
    return config


def load_config(path: Path) -> Config:
    """Read ``path`` (TOML) into a validated :class:`Config`."""
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError(str(path), "no such configuration file") from None
    except OSError as err:
        raise ConfigError(str(path), f"cannot read it ({err.strerror})") from err
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ConfigError(str(path), f"invalid TOML: {err}") from err
    return config_from_dict(data, str(path))


def _require(condition: bool, source: str, problem: str) -> None:
    if not condition:
        raise ConfigError(source, problem)


def _validate_trackers(config: Config, source: str) -> None:
    from ingest.k4abt import JointMapError, joint_slots
    from ingest.tracker_mapping import TrackerMappingError, mappings_of

    ingest = config.ingest
    _require(ingest.tracker_gap_s > 0, source,
             f"ingest.tracker_gap_s = {ingest.tracker_gap_s!r} must be positive")
    try:
        joint_slots(ingest.azure_joints)
        mappings_of(ingest.trackers)
    except (JointMapError, TrackerMappingError) as err:
        raise ConfigError(source, f"ingest: {err}") from err


def validate(config: Config, source: str = "configuration") -> None:
    """Check the values that a type alone does not constrain."""
    _validate_trackers(config, source)
    q, c, m, v = config.qsr, config.codewords, config.models, config.vb
    joints = set(JOINTS)
    for key in ("tpcc_origin", "tpcc_relatum"):
        _require(getattr(q, key) in joints, source,
                 f"qsr.{key} = {getattr(q, key)!r} is not a joint; use one of {', '.join(JOINTS)}")
    for key in ("tpcc_referents", "qdc_subjects"):
        bad = [j for j in getattr(q, key) if j not in joints]
        _require(not bad, source, f"qsr.{key} has {bad[0] if bad else ''!r}, which is not a "
                 f"joint; use some of {', '.join(JOINTS)}")
    bad_calculi = [name for name in q.calculi if name not in CALCULI]
    _require(not bad_calculi and bool(q.calculi), source,
             f"qsr.calculi = {q.calculi!r}; use a non-empty list of {', '.join(CALCULI)}")
    b = q.qdc_boundaries_m
    increasing = all(x < y for x, y in itertools.pairwise(b))
    _require(bool(b) and all(x > 0 for x in b) and increasing,
             source, f"qsr.qdc_boundaries_m = {b!r} must be positive and increasing")
    _require(len(q.qdc_labels) == len(b) + 1, source,
             f"qsr.qdc_labels has {len(q.qdc_labels)} labels for {len(b)} boundaries; "
             "give one more label than boundaries")
    _require(q.qtc_variant in QTC_VARIANTS, source,
             f"qsr.qtc_variant = {q.qtc_variant!r}; use one of {', '.join(QTC_VARIANTS)}")
    _require(q.qtc_quantisation_m >= 0, source,
             f"qsr.qtc_quantisation_m = {q.qtc_quantisation_m} must be >= 0")
    _require(q.filter_window >= 1, source, f"qsr.filter_window = {q.filter_window} must be >= 1")
    _require(c.max_path_nodes >= 1, source,
             f"codewords.max_path_nodes = {c.max_path_nodes} must be >= 1")
    _require(c.max_rows >= 1, source, f"codewords.max_rows = {c.max_rows} must be >= 1")
    _require(config.objects.source in OBJECT_SOURCES, source,
             f"objects.source = {config.objects.source!r}; use manual or learned (static "
             "key objects), or tracked (moving objects only)")
    _validate_objects(config, source)
    _require(config.observations.gap_split_s > 0, source, "observations.gap_split_s must be > 0")
    _require(config.observations.tf_margin_s >= 0, source,
             f"observations.tf_margin_s = {config.observations.tf_margin_s} must be >= 0")
    _require(m.low_pass_min_docs >= 1, source, "models.low_pass_min_docs must be >= 1")
    for key in ("alpha", "beta"):
        _require(getattr(m, key) > 0, source, f"models.{key} must be > 0")
    for key in ("seed_alpha", "seed_beta", "alpha", "eta", "gamma_tolerance"):
        _require(getattr(v, key) > 0, source, f"vb.{key} must be > 0")
    _require(0.5 < v.kappa <= 1.0, source, f"vb.kappa = {v.kappa} must be in (0.5, 1]")
    _require(v.tau0 >= 0, source, f"vb.tau0 = {v.tau0} must be >= 0")
    _require(v.batch_size >= 1, source, f"vb.batch_size = {v.batch_size} must be >= 1")
    _require(0 <= v.prune_threshold < 1, source, "vb.prune_threshold must be in [0, 1)")
    _require(v.new_topic_mass >= 0, source, f"vb.new_topic_mass = {v.new_topic_mass} must be >= 0")
    _require(v.min_documents >= 1, source, f"vb.min_documents = {v.min_documents} must be >= 1")
    _require(v.device in DEVICES, source, f"vb.device = {v.device!r}; use auto, cpu or cuda")
    _require(v.threads >= 1, source, f"vb.threads = {v.threads} must be >= 1")
    _require(v.e_step_dtype in ("float64", "float32"), source,
             f"vb.e_step_dtype = {v.e_step_dtype!r}; use float64 or float32")
    _require(0 < m.classification_threshold < 1, source,
             "models.classification_threshold must be in (0, 1)")
    _require(config.ingest.workers >= 0, source, "ingest.workers must be >= 0")
    _require(config.ingest.quiet_period_s >= 0, source,
             f"ingest.quiet_period_s = {config.ingest.quiet_period_s} must be >= 0")
    try:
        import zoneinfo

        zoneinfo.ZoneInfo(config.warehouse.time_zone)
    except (zoneinfo.ZoneInfoNotFoundError, ValueError):
        raise ConfigError(source, f"warehouse.time_zone = {config.warehouse.time_zone!r} is not "
                          "an IANA time zone (e.g. 'UTC', 'Europe/London')") from None


def _validate_objects(config: Config, source: str) -> None:
    o = config.objects
    try:
        segmentation_params(config)
        evidence_params(config)
    except InvalidParameterError as err:
        raise ConfigError(source, f"objects.{err.name} = {err.value!r} is not valid: expected "
                          f"{err.expected}") from None
    _require(o.evaluation_radius_m > 0, source,
             f"objects.evaluation_radius_m = {o.evaluation_radius_m} must be > 0")


def segmentation_params(config: Config, seed: int = 0) -> SegmentationParams:
    """Fusion, plane removal, clustering (:class:`~transforms.objects_params.SegmentationParams`).

    ``seed`` seeds RANSAC; the stage derives it from the configured seed and the date.
    """
    o = config.objects
    names = ("voxel_size_m", "plane_distance_m", "plane_band_m", "plane_iterations",
             "plane_sample_points", "horizontal_tolerance", "plane_normal_min_cos",
             "max_planes", "plane_min_area_m2", "support_min_area_m2", "cluster_eps_m",
             "cluster_min_points", "candidate_min_points", "candidate_max_extent_m",
             "candidate_min_width_m")
    return SegmentationParams(**{name: getattr(o, name) for name in names}, seed=seed)


def evidence_params(config: Config) -> EvidenceParams:
    """Interaction evidence and id matching (:class:`transforms.objects_params.EvidenceParams`)."""
    o = config.objects
    return EvidenceParams(reach_m=o.reach_m, slow_speed_m_s=o.slow_speed_m_s,
                          min_support=o.min_support, match_radius_m=o.match_radius_m,
                          max_gap_s=o.max_gap_s)


def qsr_params(config: Config) -> QSRParams:
    """The encoder's parameters (:class:`transforms.params.QSRParams`) from the configuration."""
    q = config.qsr
    calculi = [q.qtc_variant if name == "qtc" else name for name in q.calculi]
    return QSRParams(
        tpcc_origin=q.tpcc_origin, tpcc_relatum=q.tpcc_relatum, tpcc_referents=q.tpcc_referents,
        qdc_subjects=q.qdc_subjects, qdc_boundaries=q.qdc_boundaries_m, qdc_labels=q.qdc_labels,
        qtc_quantisation=q.qtc_quantisation_m, filter_window=q.filter_window, calculi=calculi,
        qtc_distance_threshold=q.qtc_bc_threshold_m,
    )


def graph_path_params(config: Config) -> GraphPathParams:
    """η, ρ and subject types (:class:`transforms.codewords.GraphPathParams`)."""
    c = config.codewords
    return GraphPathParams(max_length=c.max_path_nodes, max_rows=c.max_rows,
                           subject_types=dict(c.subject_types))


def with_quiet_period(config: Config, seconds: float | None) -> Config:
    """``config`` with ``ingest.quiet_period_s`` set for one run (``--quiet-period``);
    ``None`` keeps the configured value."""
    if seconds is None:
        return config
    changed = dataclasses.replace(config, ingest=dataclasses.replace(
        config.ingest, quiet_period_s=float(seconds)))
    validate(changed, "--quiet-period")
    return changed


def config_to_dict(config: Config) -> dict[str, dict[str, Any]]:
    return dataclasses.asdict(config)


def _inline_table(value: dict[str, Any]) -> str:
    """A TOML inline table of strings, or of such tables."""
    items = ", ".join(f"{json.dumps(k)} = "
                      f"{_inline_table(v) if isinstance(v, dict) else json.dumps(v)}"
                      for k, v in value.items())
    return f"{{ {items} }}" if items else "{}"


def to_toml(config: Config) -> str:
    """The full configuration as TOML, every key with its help as a comment."""
    lines = ["# activity-warehouse configuration (awh.toml). Every key is optional;",
             "# the values below are the defaults of the source paper unless changed.", ""]
    for section in fields(Config):
        lines.append(f"[{section.name}]")
        values = getattr(config, section.name)
        for param in fields(values):
            lines.append(f"# {param.metadata['help']}")
            value = getattr(values, param.name)
            if isinstance(value, dict):
                lines.append(f"{param.name} = {_inline_table(value)}")
            else:
                # JSON scalars and lists of them are valid TOML, and stay on one line.
                lines.append(f"{param.name} = {json.dumps(value)}")
        lines.append("")
    return "\n".join(lines)


def changed_parameters(old: Config, new: Config) -> list[tuple[str, Any, Any]]:
    """``(section.key, old value, new value)`` for every parameter that differs."""
    changes = []
    old_dict, new_dict = config_to_dict(old), config_to_dict(new)
    for section, values in new_dict.items():
        for key, value in values.items():
            if old_dict[section][key] != value:
                changes.append((f"{section}.{key}", old_dict[section][key], value))
    return changes
