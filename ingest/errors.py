"""Errors of the ``ingest`` package."""

from __future__ import annotations

from pathlib import Path

from warehouse.errors import AwhError


class IngestError(AwhError):
    """Root of the errors of the ``ingest`` package."""


class NotALogError(IngestError):
    """A path that is none of the formats ``awh ingest`` reads."""

    def __init__(self, path: Path, reason: str) -> None:
        self.path = path
        self.reason = reason
        super().__init__(f"{str(path)!r} is not a robot log: {reason}")


class DamagedSourceError(IngestError):
    """A source that stops making sense part-way; what came before the damage is kept."""

    def __init__(self, path: Path, reason: str) -> None:
        self.path = path
        self.reason = reason
        super().__init__(f"{str(path)!r} is damaged: {reason}")


class MissingPathError(IngestError):
    def __init__(self, path: Path) -> None:
        self.path = path
        super().__init__(f"{str(path)!r} does not exist; check the path")
