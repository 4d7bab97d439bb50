"""Errors of the ``models`` package."""

from __future__ import annotations

from warehouse.errors import AwhError


class ModelError(AwhError):
    """Root of the errors of the ``models`` package."""


class NotFittedError(ModelError):
    def __init__(self, name: str) -> None:
        super().__init__(f"this {name} is not fitted yet; call fit() first")


class BadCorpusError(ModelError):
    """A corpus a model cannot be fitted on (empty, too few documents, wrong shape...)."""
