"""What ``raw_files`` already holds, looked up by content and by path (DESIGN §6).

By content (SHA-256), so that the same bytes under any name are read once; by path, so that a
source that grew or was replaced at the same place supersedes what was read of it before. Paths
are compared resolved (absolute, links followed): ``inbox/a.mcap`` and ``./inbox/../inbox/a.mcap``
are one place.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from warehouse.lake import SOURCE_LEDGER, Warehouse
from warehouse.table_cache import read_all


@dataclass(frozen=True)
class KnownSource:
    """One row of ``raw_files``: a source already ingested."""

    file_id: str
    sha256: str
    path: str
    status: str


def place(path: Path | str) -> str:
    """The key a path is compared by: resolved and absolute."""
    return str(Path(path).resolve())


@dataclass
class KnownSources:
    """Every row of ``raw_files``, by SHA-256 and by resolved path."""

    by_sha: dict[str, KnownSource] = field(default_factory=dict)
    by_place: dict[str, list[KnownSource]] = field(default_factory=dict)

    @classmethod
    def read(cls, warehouse: Warehouse) -> KnownSources:
        known = cls()
        table = read_all(warehouse, SOURCE_LEDGER, ["file_id", "sha256", "path", "status"])
        for row in table.to_pylist():
            known.add(KnownSource(row["file_id"], row["sha256"], row["path"], row["status"]))
        return known

    def add(self, source: KnownSource) -> None:
        self.by_sha[source.sha256] = source
        self.by_place.setdefault(place(source.path), []).append(source)

    def superseded_by(self, path: Path | str, sha256: str) -> tuple[str, ...]:
        """The file_ids of the sources once read at ``path`` with other content than
        ``sha256``: the ones a source of that content at that path replaces, sorted."""
        return tuple(sorted({k.file_id for k in self.by_place.get(place(path), [])
                             if k.sha256 != sha256}))
