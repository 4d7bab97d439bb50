"""Errors of the ``pose`` package."""

from __future__ import annotations

from warehouse.errors import AwhError


class PoseError(AwhError):
    """Root of the errors of the ``pose`` package."""


class ModelFileError(PoseError):
    """A pose model file that cannot be used: not ONNX nor TorchScript, or inputs and outputs
    that do not match what it declares."""

    def __init__(self, path: object, problem: str) -> None:
        self.path = path
        super().__init__(f"{path}: {problem}")


class TrainingDataError(PoseError):
    """A folder ``awh pose train`` cannot learn from (no images, no 2D joints, no match)."""
