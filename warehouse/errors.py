"""The error root of the project and the errors of the warehouse layer.

Every exception a package raises on purpose inherits from its own root (``IngestError``,
``TransformError``...), and every root inherits from :class:`AwhError`, so the command line
can print any of them as one line without a traceback.
"""

from __future__ import annotations


class AwhError(Exception):
    """Root of every error the project raises on purpose.

    The message is one line that says what went wrong, where, and what to do about it.
    """


class WarehouseError(AwhError):
    """Root of the errors of the ``warehouse`` package."""
