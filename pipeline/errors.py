"""Errors of the ``pipeline`` package: configuration, stages and the command line."""

from __future__ import annotations

from warehouse.errors import AwhError


class PipelineError(AwhError):
    """Root of the errors of the ``pipeline`` package."""


class ConfigError(PipelineError):
    """A configuration file that cannot be used: bad TOML, an unknown key, a wrong type or value."""

    def __init__(self, source: str, problem: str) -> None:
        self.source = source
        self.problem = problem
        super().__init__(f"{source}: {problem}")
