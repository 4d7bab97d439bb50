"""What the CLI prints after ingest and after a night: the lines, built from the summaries."""

from __future__ import annotations

from pipeline.ingest import STATUSES, IngestSummary
from pipeline.late_data import LateData
from pipeline.nightly import NightSummary


def ingest_lines(summary: IngestSummary, late: LateData | None) -> list[str]:
    """The summary of ``awh ingest``: sources that need a word, counts, rows, late data."""
    lines = outcome_lines(summary)
    counts = [f"{summary.count(s)} {s}" for s in STATUSES if summary.count(s)]
    if summary.superseding:
        counts.append(f"{len(summary.superseding)} superseded")
    messages = sum(o.messages for o in summary.outcomes)
    lines.append(f"ingested {len(summary.outcomes)} sources ({', '.join(counts) or 'none'}): "
                 f"{messages:,} messages in {summary.seconds:.1f} s")
    lines += [f"  {table:<16} {rows:>12,} rows" for table, rows in sorted(summary.rows.items())]
    if late is not None:
        lines.append(late.line())
    return lines


def outcome_lines(summary: IngestSummary, skipped: bool = True) -> list[str]:
    """One line per source that needs a word: not read as usual, waiting, or superseding;
    ``skipped=False`` leaves out the ones already in (a night's inbox keeps its files)."""
    lines = []
    for outcome in summary.outcomes:
        if outcome.status == "skipped" and not skipped and not outcome.superseded:
            continue
        if outcome.superseded:
            note = f"; {outcome.error}" if outcome.error else ""
            lines.append(f"  {outcome.status:<8} {outcome.path}: superseded "
                         f"{', '.join(outcome.superseded)} (read before at this path){note}")
        elif outcome.status != "ok":
            lines.append(f"  {outcome.status:<8} {outcome.path}: {outcome.error}")
    return lines


def night_lines(night: NightSummary) -> list[str]:
    stages = night.stages
    lines = [f"night {night.date}:"]
    if "ingest" in stages:
        ingest = stages["ingest"]
        extra = "".join(f", {n} {what}" for n, what in (
            (ingest.count("partial"), "partial"), (ingest.count("failed"), "failed"),
            (ingest.count("waiting"), "waiting"), (len(ingest.superseding), "superseded"))
            if n)
        lines.append(f"  ingest     {len(ingest.outcomes)} sources "
                     f"({ingest.count('ok')} new, {ingest.count('skipped')} already in{extra})")
        lines.extend("  " + line for line in outcome_lines(ingest, skipped=False))
    if "transform" in stages:
        t = stages["transform"]
        lines.append(f"  transform  {t.observations} observations ({t.failed_observations} "
                     f"failed), {t.frames:,} frames, {t.codewords:,} codewords "
                     f"({t.new_codewords:,} new)")
    if "model" in stages:
        m = stages["model"]
        how = "seeded by Gibbs" if m.seeded else (f"+{len(m.added)} -{len(m.removed)} topics, "
                                                  f"{m.new_codewords:,} new codewords")
        lines.append(f"  model      {m.documents} documents, {m.topics} topics ({how}), "
                     f"vocabulary {m.vocabulary:,}")
        if m.stale_marked:
            lines.append(f"  stale      later snapshots {', '.join(map(str, m.stale_marked))}: "
                         f"rerun them with `awh backfill --start {m.stale_marked[0]} --end "
                         f"{m.stale_marked[-1]}`")
    if night.late is not None:
        lines.append(f"  late       {night.late.line()}")
    return lines
