"""Mean and spread over model seeds: what every experiment prints beside the paper's figure.

The spread is the sample standard deviation over the seeds (n - 1 in the denominator), shown
as ``mean ± sd``; a run under one seed shows its value alone, as before seeds existed.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from pipeline.experiments.core import MethodResult

SPREAD_NOTE = "mean ± standard deviation over the model seeds"


@dataclass(frozen=True)
class Spread:
    """The values of one figure, one per model seed (NaN where a seed had none)."""

    values: tuple[float, ...]

    @classmethod
    def of(cls, values: Iterable[float | None]) -> Spread:
        return cls(tuple(math.nan if v is None else float(v) for v in values))

    @property
    def n(self) -> int:
        """How many seeds have a value."""
        return int(np.sum(~np.isnan(self.values))) if self.values else 0

    @property
    def mean(self) -> float:
        return float(np.nanmean(self.values)) if self.n else math.nan

    @property
    def sd(self) -> float:
        """The sample standard deviation; 0 for one value."""
        return float(np.nanstd(self.values, ddof=1)) if self.n > 1 else 0.0

    def text(self, digits: int = 2) -> str:
        """``0.81 ± 0.02``; the value alone for one seed; ``n/a`` for none."""
        if not self.n:
            return "n/a"
        if len(self.values) == 1:
            return f"{self.mean:.{digits}f}"
        return f"{self.mean:.{digits}f} ± {self.sd:.{digits}f}"


def metric_values(results: Sequence[MethodResult], metric: str) -> Spread:
    """One metric of one method over its seeds: a cluster score, ``accuracy`` or
    ``perplexity``."""
    values: list[float | None] = []
    for r in results:
        if metric in ("accuracy", "perplexity"):
            values.append(getattr(r, metric))
        else:
            values.append(getattr(r.scores, metric) if r.scores is not None else None)
    return Spread.of(values)


def seeds_line(seeds: Sequence[int], with_lsa: bool = True) -> str:
    """The header line that says what a ``±`` means, or nothing for a single seed."""
    if len(seeds) < 2:
        return ""
    line = f"  {SPREAD_NOTE} ({len(seeds)} seeds: {', '.join(map(str, seeds))})"
    return line + ("; LSA is deterministic and fitted once" if with_lsa else "")
