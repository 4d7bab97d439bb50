"""The errors of the ``transforms`` package.

Every error the pure core raises on purpose inherits from :class:`TransformError`, which
inherits from the project root :class:`~warehouse.errors.AwhError`, so the command line prints
any of them as one line. Each subclass keeps the facts as attributes and builds its message from
them: the bad value (with ``!r``) and what to do about it.
"""

from __future__ import annotations

from warehouse.errors import AwhError


class TransformError(AwhError):
    """Root of the errors of the ``transforms`` package."""


class InvalidParameterError(TransformError):
    """A parameter of a calculus, the filter or the graph-path encoder is out of bounds.

    Parameters
    ----------
    name : str
        The parameter, as the caller spells it (e.g. ``"qdc_boundaries"``).
    value : object
        The value that was given.
    expected : str
        What a valid value looks like, phrased so that it completes "expected ...".
    """

    def __init__(self, name: str, value: object, expected: str) -> None:
        self.name = name
        self.value = value
        self.expected = expected
        super().__init__(
            f"{name}={value!r} is not valid: expected {expected}; correct it in awh.toml "
            "(or in the call that passed it)"
        )


class ShapeError(TransformError):
    """An input array does not have the shape a function needs.

    Parameters
    ----------
    name : str
        The argument, as the function names it.
    shape : tuple of int
        The shape that was given.
    expected : str
        The shape that is needed, e.g. ``"(T, 2) or (2,)"``.
    """

    def __init__(self, name: str, shape: tuple[int, ...], expected: str) -> None:
        self.name = name
        self.shape = shape
        self.expected = expected
        super().__init__(f"{name} has shape {shape!r}; pass an array of shape {expected}")


class LengthMismatchError(TransformError):
    """Arrays that describe the same frames or the same intervals differ in length.

    Parameters
    ----------
    what : str
        What the arrays describe (e.g. ``"interval columns"``).
    lengths : dict of str to int
        The length of each array, by argument name.
    """

    def __init__(self, what: str, lengths: dict[str, int]) -> None:
        self.what = what
        self.lengths = dict(lengths)
        super().__init__(f"{what} differ in length ({self.lengths!r}); pass arrays of one length")


class UnknownSubjectError(TransformError):
    """A subject joint has no entry in the subject-type map of the codeword labels.

    Parameters
    ----------
    subject : str
        The joint name that is not mapped.
    known : sequence of str
        The joints the map does know.
    """

    def __init__(self, subject: str, known: tuple[str, ...]) -> None:
        self.subject = subject
        self.known = known
        super().__init__(
            f"subject {subject!r} has no subject type (known: {', '.join(known)}); "
            "add it to the subject type map in awh.toml"
        )


class MissingTrackError(TransformError):
    """The encoder needs the track of a joint that the caller did not pass.

    Parameters
    ----------
    joint : str
        The joint the parameters name.
    frame : str
        Which tracks it is missing from (``"camera"`` or ``"map"``).
    """

    def __init__(self, joint: str, frame: str) -> None:
        self.joint = joint
        self.frame = frame
        super().__init__(
            f"no {frame}-frame track for joint {joint!r}; pass it (all NaN where it was never "
            "seen) or remove it from the joints in awh.toml"
        )
