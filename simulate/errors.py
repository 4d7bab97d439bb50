"""Errors of the simulator: one root, subclasses that carry the facts."""

from __future__ import annotations

from warehouse.errors import AwhError


class SimulateError(AwhError):
    """Root of every error the ``simulate`` package raises on purpose."""


class SimulationParamsError(SimulateError):
    """A simulation parameter is out of its allowed range.

    Parameters
    ----------
    name : str
        The parameter, as the command line spells it (e.g. ``days``).
    value : object
        The value given.
    bound : str
        What the value must satisfy, e.g. ``">= 1"``.
    """

    def __init__(self, name: str, value: object, bound: str) -> None:
        self.name = name
        self.value = value
        self.bound = bound
        super().__init__(f"simulate: {name}={value!r} should be {bound}; pass a valid --{name}.")


class OutputExistsError(SimulateError):
    """The output of a simulated day exists already and would be overwritten.

    Parameters
    ----------
    path : str
        The path that exists.
    """

    def __init__(self, path: str) -> None:
        self.path = path
        super().__init__(
            f"simulate: {path!r} exists already; remove it or choose another --out directory."
        )
