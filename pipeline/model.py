"""The nightly model stage: online VB from last night's snapshot, and the day's activities.

Night 1 (no earlier snapshot) seeds the topics with collapsed Gibbs sampling on its documents
(the paper: α = 0.005, β = 0.01, as many topics as key objects). Every later night D loads the
snapshot of D-1, adds a topic, learns D's whole documents in mini-batches, prunes the topics
that went unused, and saves the snapshot of D (``models/vb/date=D/state.npz``). Then D's
documents get their topic proportions, and the ``activities`` partition of D names each
document's dominant topic.

The low-pass filter (DESIGN §9, ``vb.min_documents`` = f) runs online: a codeword enters
the model (Gibbs's vocabulary on night 1, a λ column later) once it has been seen in f documents
over all nights so far; until then the snapshot keeps its counts and held-back statistics
(`models.vb.low_pass`), and D's topic proportions are fitted on the codewords the model holds.

Randomness is seeded from the configured seed and the date, so a rerun of D from the same
snapshot writes the same bytes; it marks later snapshots stale.
"""

from __future__ import annotations

import datetime as dt
import json
import logging
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq
import torch

from models.corpus import Corpus, build_corpus
from models.gibbs import GibbsLDA
from models.topic_names import topic_name
from models.vb import OnlineLDA, VBParams
from models.vb.state import BadStateError
from pipeline.config import Config
from pipeline.errors import PipelineError
from pipeline.objects import key_objects_for
from pipeline.snapshots import (
    MODEL,
    STALE_FILE,
    STATE_FILE,
    TEXTS_FILE,
    snapshot_dates,
    snapshot_dir,
)
from pipeline.workspace import StageRun
from warehouse.atomic import atomic_write_bytes, atomic_write_with
from warehouse.damage import Damage, DamagedFileError, snapshot_remedy
from warehouse.lake import Warehouse
from warehouse.ledger import code_version, fingerprint
from warehouse.tables import TABLES
from warehouse.write_errors import reported_writes

log = logging.getLogger(__name__)

TOP_WORDS = 200


class MissingUpstreamError(PipelineError):
    def __init__(self, date: dt.date, last: dt.date) -> None:
        first_missing = last + dt.timedelta(days=1)
        before = date - dt.timedelta(days=1)
        super().__init__(
            f"no model snapshot for {before} (the last is {last}), so night {date} cannot "
            f"start from it; run `awh backfill --start {first_missing} --end {before}` first")


@dataclass
class ModelSummary:
    date: dt.date
    seeded: bool
    documents: int
    topics: int
    vocabulary: int
    added: list[int] = field(default_factory=list)
    removed: list[int] = field(default_factory=list)
    new_codewords: int = 0
    held_back: int = 0  # codewords the low-pass filter holds back after the night
    stale_marked: list[dt.date] = field(default_factory=list)


def night_seed(seed: int, date: dt.date) -> int:
    """The seed of one night, from the configured seed and the date (DESIGN §11)."""
    return (seed * 1_000_003 + date.toordinal()) % 2**31


def stale_dates(warehouse: Warehouse) -> list[dt.date]:
    """Snapshots computed before an earlier night was rerun."""
    return [d for d in snapshot_dates(warehouse)
            if (snapshot_dir(warehouse, d) / STALE_FILE).exists()]


def vb_params(config: Config, date: dt.date, n_topics: int) -> VBParams:
    """The VB hyperparameters of ``config`` for a model seeded on ``date``, its online low-pass
    filter (``vb.min_documents``) and new-topic rule (``vb.new_topic_mass``) among them."""
    v = config.vb
    return VBParams(alpha=v.alpha, eta=v.eta, kappa=v.kappa, tau0=v.tau0,
                    batch_size=v.batch_size, gamma_tolerance=v.gamma_tolerance,
                    prune_threshold=v.prune_threshold,
                    topics_added_per_night=v.topics_added_per_night,
                    new_topic_mass=v.new_topic_mass, min_documents=v.min_documents,
                    retire_below=v.retire_below, pending_nights=v.pending_nights,
                    n_topics=n_topics, seed=night_seed(config.warehouse.seed, date),
                    device=v.device, e_step_dtype=v.e_step_dtype)


@contextmanager
def torch_threads(n: int) -> Iterator[None]:
    """Run the block with ``n`` torch CPU threads, then restore the count.

    The nightly mini-batches (5 documents against K x V topics) are too small to share across
    threads: measured on a 30-day warehouse, the model stage took 3.6 to 5.5 s with 2 threads
    and 0.5 to 0.9 s with 1, and threads that wait for a busy core made single nights spike
    to 8 s. A fixed count also keeps the arithmetic, and so the snapshots' bytes, the same on
    machines with other numbers of cores.
    """
    before = torch.get_num_threads()
    torch.set_num_threads(n)
    try:
        yield
    finally:
        torch.set_num_threads(before)


def _whole_corpus(warehouse: Warehouse, date: dt.date) -> Corpus:
    counts = warehouse.read_partition("codeword_counts", date)
    documents = warehouse.read_partition("documents", date)
    whole = documents.filter(pc.equal(documents["segmentation"], "whole"))
    doc_ids = sorted(whole["doc_id"].to_pylist())
    counts = counts.filter(pc.is_in(counts["doc_id"], value_set=pa.array(doc_ids, pa.string())))
    return build_corpus(counts["doc_id"].to_numpy(zero_copy_only=False),
                        counts["codeword_id"].to_numpy(), counts["count"].to_numpy(),
                        documents=doc_ids)


def _codeword_texts(warehouse: Warehouse, date: dt.date, ids: np.ndarray) -> dict[int, str]:
    """The texts of codewords ``ids`` (the model's vocabulary after night ``date``).

    Most of them were in last night's vocabulary, whose texts its snapshot folder keeps
    (``TEXTS_FILE``); the others entered tonight, so they were first seen recently, and the
    codebook's partitions are read from ``date`` backwards until every one is found. The
    codebook gains a partition every night: reading it whole would grow with the history.
    """
    wanted = np.unique(ids)
    texts: dict[int, str] = {}
    earlier = snapshot_dir(warehouse, date - dt.timedelta(days=1)) / TEXTS_FILE
    if earlier.is_file():
        try:
            known = pq.read_table(earlier)
        except (OSError, pa.ArrowInvalid):  # a damaged cache: the codebook has every text
            log.warning("cannot read %s; reading the codebook instead", earlier)
        else:
            known = known.filter(pc.is_in(known["codeword_id"], value_set=pa.array(wanted)))
            texts.update(zip(known["codeword_id"].to_pylist(), known["text"].to_pylist(),
                             strict=True))
    missing = pa.array(np.setdiff1d(wanted, np.fromiter(texts, np.int64, len(texts))))
    for day in reversed([d for d in warehouse.partitions("codebook") if d <= date]):
        if not len(missing):
            break
        table = warehouse.read_partition("codebook", day, ["codeword_id", "text"])
        table = table.filter(pc.is_in(table["codeword_id"], value_set=missing))
        texts.update(zip(table["codeword_id"].to_pylist(), table["text"].to_pylist(),
                         strict=True))
        missing = pc.filter(missing, pc.invert(pc.is_in(missing, value_set=table["codeword_id"])))
    return texts


def _save_texts(warehouse: Warehouse, date: dt.date, texts: dict[int, str],
                ids: np.ndarray) -> None:
    """Keep the texts of the vocabulary ``ids`` beside night ``date``'s snapshot."""
    table = pa.table({"codeword_id": pa.array(ids, pa.int64()),
                      "text": pa.array([texts.get(int(i), "") for i in ids], pa.string())})

    def write(tmp: Path) -> None:
        pq.write_table(table, tmp, compression="zstd")

    with reported_writes(snapshot_dir(warehouse, date) / TEXTS_FILE):
        atomic_write_with(snapshot_dir(warehouse, date) / TEXTS_FILE, write)


def _load(warehouse: Warehouse, config: Config, date: dt.date) -> OnlineLDA | None:
    """Last night's model, None on the first night; refuses a gap in the nights."""
    earlier = [d for d in snapshot_dates(warehouse) if d < date]
    if not earlier:
        return None
    if earlier[-1] != date - dt.timedelta(days=1):
        raise MissingUpstreamError(date, earlier[-1])
    # The snapshot holds the random state too: tonight continues exactly where D-1 stopped.
    path = snapshot_dir(warehouse, earlier[-1]) / STATE_FILE
    try:
        return OnlineLDA.load(path, device=config.vb.device)
    except BadStateError as err:
        raise DamagedFileError(Damage(path, err.problem, snapshot_remedy(earlier[-1]))) from err


def seed_model(config: Config, corpus: Corpus, n_topics: int, date: dt.date) -> OnlineLDA:
    """The model of night 1: `n_topics` topics from collapsed Gibbs on the night's documents,
    over the codewords that pass the low-pass filter; the others are held back."""
    gibbs = GibbsLDA(n_topics=n_topics, alpha=config.vb.seed_alpha, beta=config.vb.seed_beta,
                     iterations=config.models.gibbs_iterations,
                     seed=night_seed(config.warehouse.seed, date))
    model = OnlineLDA(vb_params(config, date, n_topics))
    return model.seed_night(corpus.matrix, corpus.codeword_ids,
                            lambda passed: gibbs.fit(passed).topic_word_counts_)


def _save(model: OnlineLDA, warehouse: Warehouse, date: dt.date) -> None:
    target = snapshot_dir(warehouse, date)
    def write(tmp: Path) -> None:
        with open(tmp, "wb") as handle:  # a handle: numpy would add ".npz" to a bare name
            model.save(handle)

    warehouse.require_root()
    with reported_writes(target / STATE_FILE):
        target.mkdir(parents=True, exist_ok=True)
        atomic_write_with(target / STATE_FILE, write)
    (target / STALE_FILE).unlink(missing_ok=True)


def mark_snapshots_stale(warehouse: Warehouse, since: dt.date, reason: str) -> list[dt.date]:
    """Mark every snapshot of ``since`` or later stale, saying why; return their dates."""
    later = [d for d in snapshot_dates(warehouse) if d >= since]
    for day in later:
        atomic_write_bytes(snapshot_dir(warehouse, day) / STALE_FILE, f"{reason}\n".encode())
    return later


def _activities(warehouse: Warehouse, date: dt.date, run_id: str, doc_ids: list[str],
                proportions: np.ndarray, topic_ids: np.ndarray, names: dict[int, str]
                ) -> pa.Table:
    documents = {r["doc_id"]: r for r in warehouse.read_partition("documents", date).to_pylist()}
    observations = {r["obs_id"]: r for r in
                    warehouse.read_partition("observations", date).to_pylist()}
    intervals = warehouse.read_partition("qsr_intervals", date)
    close = intervals.filter(pc.and_(pc.equal(intervals["graph"], "map"),
                                     pc.or_(pc.starts_with(intervals["value"], "touch"),
                                            pc.starts_with(intervals["value"], "near"))))
    objects: dict[str, set[str]] = {}
    for doc_id, obj in zip(close["doc_id"].to_pylist(), close["object"].to_pylist(),
                           strict=True):
        objects.setdefault(doc_id, set()).add(obj)
    rows = []
    for k, doc_id in enumerate(doc_ids):
        best = int(np.argmax(proportions[k])) if proportions.shape[1] else 0
        doc = documents[doc_id]
        obs = observations[doc["obs_id"]]
        topic = int(topic_ids[best])
        rows.append({"doc_id": doc_id, "obs_id": doc["obs_id"], "run_id": run_id,
                     "topic_id": topic, "topic_name": names[topic],
                     "proportion": float(proportions[k, best]),
                     "start_time": obs["start_time"], "end_time": obs["end_time"],
                     "waypoint": obs["waypoint"],
                     "key_objects": sorted(objects.get(doc_id, ()))})
    return pa.Table.from_pylist(rows, schema=TABLES["activities"].schema)


def run_activities(run: StageRun, config: Config, date: dt.date) -> int:
    """The ``activities`` partition of ``date`` from the night's model run; returns its rows."""
    warehouse = run.warehouse
    run_id = f"{MODEL}:{date.isoformat()}"
    runs = warehouse.read_partition("model_runs", date)
    mine = runs.filter(pc.equal(runs["run_id"], run_id)).to_pylist()
    if not mine:
        raise PipelineError(f"no model run {run_id!r} to name activities from; run "
                            f"`awh nightly --date {date}` (its model stage) first")
    names = {int(k): v for k, v in json.loads(mine[0]["params"])["topic_names"].items()}
    shares = warehouse.read_partition("document_topics", date)
    shares = shares.filter(pc.equal(shares["run_id"], run_id)).sort_by(
        [("doc_id", "ascending"), ("topic_id", "ascending")])
    topic_ids = np.array(sorted(names), np.int64)
    doc_ids = sorted(set(shares["doc_id"].to_pylist()))
    proportions = shares["proportion"].to_numpy().reshape(len(doc_ids), len(topic_ids))
    table = _activities(warehouse, date, run_id, doc_ids, proportions, topic_ids, names)
    warehouse.write_partition("activities", date, table)
    run.wrote("activities", table.num_rows)
    run.input_fingerprint = fingerprint(run_id, mine[0]["input_fingerprint"])
    return table.num_rows


def run_model(run: StageRun, config: Config, date: dt.date) -> ModelSummary:
    """Update the online model with night ``date`` and write its gold partitions."""
    with torch_threads(config.vb.threads):
        return _run_model(run, config, date)


def _run_model(run: StageRun, config: Config, date: dt.date) -> ModelSummary:
    warehouse = run.warehouse
    corpus = _whole_corpus(warehouse, date)
    model = _load(warehouse, config, date)
    seeded = model is None
    summary = ModelSummary(date, seeded, corpus.shape[0], 0, 0)
    if corpus.shape[0] == 0 and model is None:
        raise PipelineError(f"night {date} has no documents and there is no earlier model to "
                            "carry over; ingest and transform a day with observations first")
    if model is None:
        n_topics = config.vb.initial_topics or len(
            key_objects_for(warehouse, config.objects.source, date))
        # A quiet first night (a robot's first day out) must not stop every night after it:
        # seed no more topics than documents, and let the nightly rule add the rest.
        n_topics = max(1, min(n_topics, corpus.shape[0]))
        model = seed_model(config, corpus, n_topics, date)
    elif corpus.shape[0]:
        night = model.nightly_update(corpus.matrix, corpus.codeword_ids)
        summary.added, summary.removed = night.added.tolist(), night.removed.tolist()
        summary.new_codewords = night.n_new_codewords
    summary.held_back = model.n_pending
    run_id = f"{MODEL}:{date.isoformat()}"
    run.input_fingerprint = fingerprint(run_id, corpus.doc_ids.tolist(),
                                        int(corpus.matrix.sum()), asdict(model.params))
    _save(model, warehouse, date)
    summary.stale_marked = mark_snapshots_stale(warehouse, date + dt.timedelta(days=1),
                                                f"computed before night {date} was rerun")

    vocabulary = model.vocabulary_
    topic_word = model.topic_word()
    topic_ids = model.topic_ids_
    tops = np.argsort(-topic_word, axis=1, kind="stable")[:, :TOP_WORDS]
    texts = _codeword_texts(warehouse, date, vocabulary)
    _save_texts(warehouse, date, texts, vocabulary)
    names, word_rows = {}, []
    for k, topic in enumerate(topic_ids.tolist()):
        top = tops[k]
        names[topic] = topic_name([texts.get(int(vocabulary[i]), "") for i in top],
                                  topic_word[k, top])
        word_rows.append(pa.table({
            "run_id": pa.array([run_id] * len(top), pa.string()),
            "topic_id": np.full(len(top), topic, np.int32),
            "codeword_id": vocabulary[top].astype(np.int64),
            "weight": topic_word[k, top]}))
    proportions = (model.transform(corpus.matrix, corpus.codeword_ids) if corpus.shape[0]
                   else np.zeros((0, len(topic_ids))))
    doc_ids = corpus.doc_ids.tolist()
    doc_rows = pa.table({
        "run_id": pa.array([run_id] * (len(doc_ids) * len(topic_ids)), pa.string()),
        "doc_id": pa.array(np.repeat(np.array(doc_ids, object), len(topic_ids)).tolist(),
                           pa.string()),
        "topic_id": np.tile(topic_ids.astype(np.int32), len(doc_ids)),
        "proportion": proportions.ravel()})
    run_row = pa.Table.from_pylist([{
        "run_id": run_id, "model_kind": "vb", "experiment": "nightly",
        "params": json.dumps(asdict(model.params) | {"topic_names": names}, sort_keys=True,
                             default=str),
        "topics": len(topic_ids), "vocabulary_size": len(vocabulary),
        "n_documents": len(doc_ids), "input_fingerprint": run.input_fingerprint,
        "code_version": code_version()}], schema=TABLES["model_runs"].schema)
    outputs = {
        "model_runs": run_row,
        "topic_words": pa.concat_tables(word_rows) if word_rows else
        TABLES["topic_words"].schema.empty_table(),
        "document_topics": doc_rows,
    }
    for name, table in outputs.items():
        # Experiments keep their runs in the same gold partitions: replace only this run's rows.
        warehouse.replace_rows(name, date, "run_id", [run_id], table)
        run.wrote(name, table.num_rows)
    summary.topics, summary.vocabulary = len(topic_ids), len(vocabulary)
    return summary
