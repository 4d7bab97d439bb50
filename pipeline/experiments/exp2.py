"""Experiment 2: topics learned without the manual segmentation into clips.

Experiment 2A (:func:`run_exp2a`) compares the topics learned from clips with those learned
from *concat* documents (an observation's clips joined), for LDA and LSA, matched one-to-one by
the Hungarian method on cosine similarity. Experiment 2B (:func:`run_exp2b`) learns LDA from
*whole* observations under two low-pass filters and maps the topics onto the annotated labels.

How a concat document is built (a decision, ``concat="summed"``): the bag of codewords of an
observation's clips, each encoded on its own exactly as Experiment 1 encodes it, summed. The
experiment asks whether LDA finds the same topics when a document holds several activities, so
only the documents should change between the two corpora, not the encoding of the frames. The
paper agrees: its concat matrix (210 x 3,436) differs from the clips' (493 x 3,543) in its
codewords only "due to the low-pass filter", which holds for summed bags and not for frames
encoded anew. The stored ``concat`` documents (``concat="encoded"``: the joined frames encoded
as one sequence) change the codewords in two ways, measured on a simulated week of 389 clips:

- the mode filter (QSRlib's, window n = 10) leaves a sequence shorter than 2n + 1 frames
  unfiltered, so a short clip alone gives its raw flicker (44 clips under 21 frames held 55 %
  of the clip tokens, 64 tokens a frame against 0.46 for the others) while the same frames
  inside a concat are filtered;
- paths across the joins of two clips (and intervals merged across them) are codewords no clip
  has: 16 % of the concat tokens.

The concat of a multi-clip observation then shares only 28 % of its clips' tokens, and only
996 codewords are in both filtered vocabularies (1,726 and 1,555). Matched cosine of LDA on
that week, mean of model seeds 0-4: 0.65 encoded, 0.84 summed; LSA 0.49 in both. With encoded
concats the priors (α 0.05 to 0.5, β 0.01 or 0.03), the sampler's sweeps (200 to 3,000) and K
(11 or 13) moved it by 0.04 at most; comparing over the shared codewords only gave 0.70, and a
stricter low-pass filter (f = 10) 0.72, both by leaving out some of the codewords above.

Topics are compared over the union of the two corpora's vocabularies (after each corpus's own
low-pass filter), a codeword missing from one side weighing 0 there; with summed concats the
concat vocabulary lies inside the clips', up to the filter. LSA's concepts are compared signed,
as :class:`models.lsa.LSA` fixes their signs (each concept's largest weight positive). The LSA
rank of the concat corpus is fixed to the clip corpus's elbow rank, so the two sets have the
same size. Experiment 2B's labels of a whole observation are those of the clips with its
obs_id.

What is written besides :mod:`.records`' rows: ``evaluations`` gets ``matched_cosine`` for
experiment 2A (on each concat run, with the clip run and the pairs in ``detail``) and the
consistency matrix of 2B in ``detail``.
"""

from __future__ import annotations

import dataclasses
import datetime as dt
import json
import logging
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pyarrow as pa
import scipy.sparse as sp
from numpy.typing import NDArray

from models.corpus import Corpus, low_pass
from models.evaluation import ClusterScores, score_topics
from pipeline.config import Config
from pipeline.experiments.core import (
    ExperimentError,
    FitSettings,
    MethodResult,
    NoAnnotatedDocumentsError,
    check_corpus,
    clip_labels,
    corpus_fingerprint,
    fit_method,
    fit_seeds,
    latest_date,
    load_documents,
    model_seeds,
    stored_corpus,
)
from pipeline.experiments.records import RunRows
from pipeline.progress import StageProgress
from pipeline.workspace import StageRun
from warehouse.ledger import fingerprint

log = logging.getLogger(__name__)

CONCAT_BUILDS = ("summed", "encoded")
"""How concat documents are built: summed clip bags (the default) or the stored encoding."""


# -- experiment 2A ---------------------------------------------------------------------------


@dataclass
class Exp2aResult:
    """Per method, one :class:`models.topics.TopicMatch` per model seed (one for LSA)."""

    date: dt.date
    shapes: dict[str, tuple[int, int]]
    n_topics: int
    matches: dict[str, tuple[Any, ...]]
    run_ids: dict[str, dict[str, tuple[str, ...]]]
    shared_codewords: int = 0
    seeds: tuple[int, ...] = (0,)
    concat: str = "summed"


def summed_concat(clip_corpus: Corpus, clips: pa.Table, concats: pa.Table) -> Corpus:
    """Each observation's clip bags summed: one row per observation with clips, under the doc
    id of its concat document, over the clip corpus's codewords (unfiltered)."""
    obs_of = dict(zip(clips["doc_id"].to_pylist(), clips["obs_id"].to_pylist(), strict=True))
    concat_of = dict(zip(concats["obs_id"].to_pylist(), concats["doc_id"].to_pylist(),
                         strict=True))
    owners = [obs_of[d] for d in clip_corpus.doc_ids.tolist()]
    missing = sorted(set(owners) - set(concat_of))
    if missing:
        raise ExperimentError(f"observation {missing[0]!r} has clips but no concat document; "
                              "run `awh transform --date D` again for its date")
    names = np.array(sorted({concat_of[o] for o in owners}))
    row = np.searchsorted(names, [concat_of[o] for o in owners])
    join = sp.csr_matrix((np.ones(len(owners), np.int64), (row, np.arange(len(owners)))),
                         shape=(len(names), len(owners)))
    return Corpus((join @ clip_corpus.matrix).astype(np.int64).tocsr(), names,
                  clip_corpus.codeword_ids)


def run_exp2a(run: StageRun, config: Config, *, seeds: Sequence[int] | None = None,
              concat: str = "summed") -> Exp2aResult:
    """Clip versus concat topics, for LDA (per model seed) and LSA, matched by the Hungarian
    method; ``concat`` says how concat documents are built (see the module docstring)."""
    from models.corpus import align_columns
    from models.topics import match_topics

    if concat not in CONCAT_BUILDS:
        raise ExperimentError(f"unknown concat build {concat!r}; use one of "
                              f"{', '.join(CONCAT_BUILDS)}")
    chosen = model_seeds(config, seeds)
    warehouse, f = run.warehouse, config.models.low_pass_min_docs
    clips = load_documents(warehouse, "clip")
    concats = load_documents(warehouse, "concat")
    if clips.num_rows == 0 or concats.num_rows == 0:
        raise NoAnnotatedDocumentsError("clip and concat")
    clip_full = stored_corpus(warehouse, clips)
    concat_full = (summed_concat(clip_full, clips, concats) if concat == "summed"
                   else stored_corpus(warehouse, concats))
    corpora = {"clip": low_pass(clip_full, min_documents=f)[0],
               "concat": low_pass(concat_full, min_documents=f)[0]}
    labels = clip_labels(clips, corpora["clip"])
    n_topics = len(np.unique(labels))
    for name, corpus in corpora.items():
        check_corpus(name, corpus, n_topics)
    settings = FitSettings.from_config(config, n_topics)
    rows = RunRows()
    matches, run_ids = {}, {}
    vocabulary = np.union1d(corpora["clip"].codeword_ids, corpora["concat"].codeword_ids)
    with StageProgress("exp2a", 2 * (len(chosen) + 1), "fits") as progress:
        for method in ("lda", "lsa"):
            fitted: dict[str, tuple[MethodResult, ...]] = {}
            ids: dict[str, tuple[str, ...]] = {}
            for name, corpus in corpora.items():
                with_labels = labels if name == "clip" else None
                here = settings
                # LSA: the rank of the clip corpus's elbow for both, so the topic sets compare.
                if method == "lsa" and name == "concat":
                    here = dataclasses.replace(settings, lsa_rank=fitted["clip"][0].topics)
                fitted[name] = fit_seeds(method, corpus, with_labels, here, chosen)
                extra = {"documents": name, "low_pass": f}
                if name == "concat":
                    extra["concat"] = concat
                ids[name] = tuple(rows.add("exp2a", r, corpus, extra, seeds=chosen)
                                  for r in fitted[name])
                progress.advance(len(fitted[name]), detail=f"{method} {name}")
            found = []
            for clip_fit, concat_fit, clip_id, concat_id in zip(
                    fitted["clip"], fitted["concat"], ids["clip"], ids["concat"], strict=True):
                aligned = [align_columns(fit.topic_word, corpora[n].codeword_ids, vocabulary)
                           for fit, n in ((clip_fit, "clip"), (concat_fit, "concat"))]
                match = match_topics(*aligned)
                detail = json.dumps({"clip_run": clip_id, "pairs": match.pairs.tolist(),
                                     "similarities": match.similarities.tolist()})
                rows.evaluate(concat_id, {"matched_cosine": match.mean_similarity}, detail)
                found.append(match)
            matches[method], run_ids[method] = tuple(found), ids
    date = max(latest_date(clips), latest_date(concats))
    rows.write(run, date)
    run.input_fingerprint = fingerprint([corpus_fingerprint(c) for c in corpora.values()])
    shared = len(np.intersect1d(corpora["clip"].codeword_ids, corpora["concat"].codeword_ids))
    return Exp2aResult(date, {n: c.shape for n, c in corpora.items()}, n_topics, matches,
                       run_ids, shared, chosen, concat)


# -- experiment 2B ---------------------------------------------------------------------------


@dataclass
class Consistency:
    """Topics against labels under one low-pass filter: ``matrix[i, k]`` sums θ_dk over the
    whole documents d whose labels include ``labels[i]``, counting only proportions above the
    threshold (0.5), for the first model seed (topic ids differ between seeds, so matrices do
    not average); ``scores`` and ``run_ids`` have one entry per seed."""

    low_pass: int
    shape: tuple[int, int]
    labels: list[str]
    label_documents: list[int]
    matrix: NDArray[np.float64]
    scores: tuple[ClusterScores | None, ...]
    run_ids: tuple[str, ...]


@dataclass
class Exp2bResult:
    date: dt.date
    n_topics: int
    n_documents: int
    n_unlabelled: int
    filters: list[Consistency]
    seeds: tuple[int, ...] = (0,)


CONSISTENCY_THRESHOLD = 0.5


def consistency_matrix(doc_labels: list[set[str]], doc_topic: NDArray, labels: list[str],
                       threshold: float = CONSISTENCY_THRESHOLD) -> NDArray[np.float64]:
    """The paper's Fig. 14 mapping: per label, the summed proportions above ``threshold``."""
    kept = np.where(doc_topic > threshold, doc_topic, 0.0)
    matrix = np.zeros((len(labels), doc_topic.shape[1]))
    for i, label in enumerate(labels):
        rows = [d for d, have in enumerate(doc_labels) if label in have]
        if rows:
            matrix[i] = kept[rows].sum(axis=0)
    return matrix


def _single_label_scores(result: MethodResult, doc_labels: list[set[str]],
                         settings: FitSettings) -> tuple[MethodResult, ClusterScores | None]:
    """Scores over the whole documents with exactly one label, and the result carrying them."""
    single = np.array([len(s) == 1 for s in doc_labels])
    scores = None
    if single.any():
        one = np.array([next(iter(s)) if len(s) == 1 else "" for s in doc_labels])
        scores = score_topics(one[single], result.doc_topic[single],
                              threshold=settings.threshold)
    return (dataclasses.replace(result, scores=scores,
                                note="scores over the whole documents with exactly one label"),
            scores)


def run_exp2b(run: StageRun, config: Config, filters: tuple[int, ...] = (10, 15), *,
              seeds: Sequence[int] | None = None) -> Exp2bResult:
    """LDA on whole observations under each low-pass filter and model seed; topics against
    labels."""
    chosen = model_seeds(config, seeds)
    warehouse = run.warehouse
    whole = load_documents(warehouse, "whole")
    clips = load_documents(warehouse, "clip")
    if clips.num_rows == 0:
        raise NoAnnotatedDocumentsError("clip")
    by_obs: dict[str, set[str]] = {}
    for obs_id, label in zip(clips["obs_id"].to_pylist(), clips["label"].to_pylist(),
                             strict=True):
        by_obs.setdefault(obs_id, set()).add(label)
    labels = sorted(set().union(*by_obs.values()))
    full = stored_corpus(warehouse, whole)
    obs_of = dict(zip(whole["doc_id"].to_pylist(), whole["obs_id"].to_pylist(), strict=True))
    doc_labels = [by_obs.get(obs_of[d], set()) for d in full.doc_ids.tolist()]
    settings = FitSettings.from_config(config, len(labels))
    rows, out = RunRows(), []
    with StageProgress("exp2b", len(filters) * len(chosen), "fits") as progress:
        for f in filters:
            corpus, _ = low_pass(full, min_documents=f)
            check_corpus("whole", corpus, len(labels))
            scores, run_ids, matrix = [], [], None
            for seed in chosen:
                fitted = fit_method("lda", corpus, None, settings.with_seed(seed))
                seed_matrix = consistency_matrix(doc_labels, fitted.doc_topic, labels)
                matrix = seed_matrix if matrix is None else matrix
                result, score = _single_label_scores(fitted, doc_labels, settings)
                detail = json.dumps({"consistency_threshold": CONSISTENCY_THRESHOLD,
                                     "labels": labels,
                                     "matrix": seed_matrix.round(4).tolist()})
                run_ids.append(rows.add("exp2b", result, corpus,
                                        {"documents": "whole", "low_pass": f}, detail,
                                        seeds=chosen))
                scores.append(score)
                progress.advance(detail=f"f = {f}, seed {seed}")
            out.append(Consistency(f, corpus.shape, labels,
                                   [sum(label in s for s in doc_labels) for label in labels],
                                   matrix, tuple(scores), tuple(run_ids)))
    date = latest_date(whole)
    rows.write(run, date)
    run.input_fingerprint = corpus_fingerprint(full)
    return Exp2bResult(date, len(labels), full.shape[0],
                       sum(not s for s in doc_labels), out, chosen)
