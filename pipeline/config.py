"""``awh.toml``: every parameter of the pipeline, with the paper's values as defaults (DESIGN §10).

The file has one table per section (:mod:`pipeline.config_sections`). Every key is optional; a
key that is not a parameter is an error naming the closest valid key, and a value of the wrong
type is an error naming the key and the type it needs. A warehouse keeps the full configuration
it was created with in its own ``awh.toml``.
"""

from __future__ import annotations

import dataclasses
import difflib
import itertools
import json
import math
import tomllib
import typing
from dataclasses import fields
from pathlib import Path
from typing import Any

from pipeline.config_sections import (
    CALCULI,
    DEVICES,
    OBJECT_SOURCES,
    QTC_VARIANTS,
    TRACKED,
    CodewordsSection,
    Config,
    IngestSection,
    ModelsSection,
    ObjectsSection,
    ObservationsSection,
    QSRSection,
    RefineSection,
    VBSection,
    WarehouseSection,
)
from pipeline.errors import ConfigError
from transforms.codewords import GraphPathParams
from transforms.errors import InvalidParameterError
from transforms.objects_params import EvidenceParams, SegmentationParams
from transforms.params import QSRParams
from warehouse.tables import JOINT_NAMES as JOINTS

# The sections are defined in pipeline.config_sections; they are read from here too.
__all__ = [
    "CALCULI",
    "DEVICES",
    "OBJECT_SOURCES",
    "QTC_VARIANTS",
    "TRACKED",
    "CodewordsSection",
    "Config",
    "IngestSection",
    "ModelsSection",
    "ObjectsSection",
    "ObservationsSection",
    "QSRSection",
    "RefineSection",
    "VBSection",
    "WarehouseSection",
    "changed_parameters",
    "config_from_dict",
    "config_to_dict",
    "evidence_params",
    "graph_path_params",
    "load_config",
    "qsr_params",
    "segmentation_params",
    "to_toml",
    "validate",
    "with_quiet_period",
]

_TYPE_NAMES = {
    int: "an integer",
    float: "a number",
    str: "a string",
    bool: "true or false",
    list[str]: "a list of strings",
    list[float]: "a list of numbers",
    list[int]: "a list of integers",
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
    _validate_refine(config, source)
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


def _validate_refine(config: Config, source: str) -> None:
    from pose.joint_sets import JOINT_SETS

    r = config.refine
    _require(not r.joint_set or r.joint_set in JOINT_SETS, source,
             f"refine.joint_set = {r.joint_set!r}; use one of {', '.join(JOINT_SETS)}, or "
             "empty for the model file's own")
    _require(not r.input_size or (len(r.input_size) == 2 and min(r.input_size) > 0), source,
             f"refine.input_size = {r.input_size!r}; use [H, W] in pixels, or [] for the "
             "model file's own")
    _require(r.batch_size >= 1, source, f"refine.batch_size = {r.batch_size} must be >= 1")
    _require(r.device in DEVICES, source,
             f"refine.device = {r.device!r}; use auto, cpu or cuda")
    _require(r.image_tolerance_s >= 0, source,
             f"refine.image_tolerance_s = {r.image_tolerance_s} must be >= 0")
    _require(r.padding > 0, source, f"refine.padding = {r.padding} must be > 0")
    _require(math.isfinite(r.min_score), source,
             f"refine.min_score = {r.min_score} must be a finite number")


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
