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


class EmptyCorpusError(BadCorpusError):
    """A corpus with no documents, no codewords or no counts at all."""

    def __init__(self, shape: tuple[int, int], n_tokens: int) -> None:
        self.shape = shape
        self.n_tokens = n_tokens
        super().__init__(
            f"the corpus is empty (shape {shape!r}, {n_tokens} codeword occurrences); encode some "
            "documents first, or lower the low-pass filter's min_documents"
        )


class TooFewDocumentsError(BadCorpusError):
    """Fewer documents than a model needs (topics, clusters or folds)."""

    def __init__(self, n_documents: int, needed: int, what: str) -> None:
        self.n_documents = n_documents
        self.needed = needed
        self.what = what
        super().__init__(
            f"the corpus has {n_documents} documents, fewer than {what}={needed}; "
            f"lower {what} or add documents"
        )


class MissingLabelsError(ModelError):
    """A function that compares against ground truth was given no labels."""

    def __init__(self, what: str) -> None:
        self.what = what
        super().__init__(
            f"{what} needs ground-truth labels and none were given; pass one label per document "
            "(the annotations table), or skip the evaluation"
        )


class LengthMismatchError(ModelError):
    """Two inputs that should have one entry per document (or per row) differ in length."""

    def __init__(self, name: str, length: int, other: str, expected: int) -> None:
        self.name = name
        self.length = length
        self.other = other
        self.expected = expected
        super().__init__(
            f"{name} has {length} entries but {other} has {expected}; they must match"
        )


class InvalidParameterError(ModelError):
    """A hyperparameter out of its bounds."""

    def __init__(self, name: str, value: object, expected: str) -> None:
        self.name = name
        self.value = value
        self.expected = expected
        super().__init__(
            f"{name}={value!r} is not valid: expected {expected}; correct it in awh.toml "
            "(or in the call that passed it)"
        )
