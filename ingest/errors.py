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


class Cad120FormatError(IngestError):
    """A CAD-120 file, or one line of it, that does not follow the dataset's layout.

    ``line`` is 1-based, or None when the problem is the file as a whole.
    """

    def __init__(self, name: str, reason: str, line: int | None = None) -> None:
        self.name = name
        self.reason = reason
        self.line = line
        where = name if line is None else f"{name} line {line}"
        super().__init__(f"{where}: {reason}")
