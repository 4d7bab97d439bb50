"""The experiments report: the paper's Tables 1 to 3 and its figures beside ours.

Runs are found in ``model_runs`` by their experiment (``exp1``, ``exp2a``, ``exp2b``,
``sensitivity``, ``exp3``, ``vb_study``), their scores in ``evaluations``, their scree data
and parameters in ``model_runs.params``, their topics in ``topic_words`` and
``document_topics``. Where an
experiment has several runs of a method, the one in the latest date partition is shown (ties:
the run over the most model seeds, then the smallest run id). A run over several model seeds
wrote one run per seed, ``...:seed<s>``: the seeds of the run shown are gathered and each
figure reads ``mean ± sd`` (the sample standard deviation over the seeds); figures drawn from
one run's topics (confusion matrices, similarity and consistency matrices, topic words) show
its first seed. An experiment that has not run says how to run it. The paper's figures arrive
as :class:`PaperFigures` (the pipeline owns them).

Modules: :mod:`.runs` finds the runs and makes the cells every section shows; :mod:`.exp1`,
:mod:`.exp2` and :mod:`.tables` (Tables 2 and 3, and the VB study) build the sections; this
module puts them on the page.
"""

from __future__ import annotations

from warehouse.lake import Warehouse

from .. import html
from ..context import ReportSettings, provenance_section
from . import exp1, exp2, tables
from .runs import PaperFigures

__all__ = ["SECTIONS", "PaperFigures", "experiments_report"]

SECTIONS = (
    ("table1", "Table 1: Experiment 1, clustering the annotated clips"),
    ("confusion", "Confusion matrices"),
    ("scree", "Scree plots"),
    ("exp2a", "Experiment 2A: clip topics against concatenated topics"),
    ("exp2b", "Experiment 2B: topics of whole observations against labels"),
    ("table2", "Table 2: sensitivity of the encoding"),
    ("table3", "Table 3: Experiment 3, incremental against batch learning"),
    ("vbstudy", "Online VB settings: the study behind Table 3"),
    ("topics", "Topic-word summaries"),
    ("provenance", "Provenance"),
)
"""(anchor, heading) of each section, in page order."""


def experiments_report(warehouse: Warehouse, settings: ReportSettings,
                       paper: PaperFigures) -> str:
    """The HTML of the experiments report; sections of experiments not run say so."""
    sets, groups = exp1.exp1_sets(warehouse)
    exp2a, runs2a = exp2.exp2a(warehouse, paper)
    exp2b, runs2b = exp2.exp2b(warehouse)
    table2, runs2 = tables.table2(warehouse, paper)
    table3, runs3 = tables.table3(warehouse, paper)
    study, runs_study = tables.vb_study(warehouse, paper)
    bodies = {
        "table1": exp1.table1(warehouse, sets, groups, paper),
        "confusion": exp1.confusion_section(warehouse, sets),
        "scree": exp1.scree_section(sets),
        "exp2a": exp2a,
        "exp2b": exp2b,
        "table2": table2,
        "table3": table3,
        "vbstudy": study,
        "topics": exp1.topic_summaries(warehouse, sets),
    }
    used = [r for m in groups.values() for g in m.values() for r in g]
    used += runs2a + runs2b + runs2 + runs3 + runs_study
    used = list({r.run_id: r for r in used}.values())  # a clip run serves both concat builds
    inputs = [(f"run {r.run_id} ({r.n_documents} documents, {r.vocabulary_size} codewords)",
               r.input_fingerprint, r.code_version) for r in used]
    sections = [html.Section(a, t, bodies[a]) for a, t in SECTIONS if a in bodies]
    sections.append(provenance_section(settings, inputs))
    done = sum(1 for x in (sets, runs2a, runs2b, runs2, runs3, runs_study) if x)
    return html.page("Experiments: ours beside the paper's",
                     f"{done} of 6 experiments run; figures of Duckworth et al. in grey.",
                     sections, footer="activity warehouse: the experiments report",
                     back_link="index.html")

