"""The sections of ``awh.toml`` and their parameters, with the paper's values as defaults.

Each section is a frozen dataclass whose fields carry their help text (written as comments by
:func:`pipeline.config.to_toml`); :class:`Config` holds one of each. Reading, checking and
writing the file are :mod:`pipeline.config`'s.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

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
class RefineSection:
    model: str = _param("", "2D pose model file (ONNX or TorchScript) `awh refine` runs on each "
                        "tracked person's RGB crop; empty: none, and the nightly run refines "
                        "nothing")
    use: bool = _param(False, "the encoder reads the refined joints (refined_joints, from `awh "
                       "refine`) rather than the tracker's (skeleton_joints)")
    joint_set: str = _param("", "the model's joints (awh15, coco17, halpe26, body25, mpii16); "
                            "empty: the model file's own, else found by its joint count")
    input_size: list[int] = _param([], "[H, W] of the model's input, pixels; empty: the model "
                                   "file's own")
    min_score: float = _param(0.3, "a joint whose model score is under this keeps the "
                              "tracker's position")
    batch_size: int = _param(32, "person crops run through the model at once")
    device: str = _param("auto", "where the model runs: auto (CUDA when present), cpu or cuda")
    image_tolerance_s: float = _param(0.02, "an image is a skeleton message's when their header "
                                      "stamps differ by at most this, seconds")
    padding: float = _param(1.25, "a person's crop is the box of their projected joints grown "
                            "by this factor")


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
    refine: RefineSection = field(default_factory=RefineSection)
