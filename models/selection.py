"""The elbow of a decreasing curve (Kneedle), for choosing an LSA rank or a number of clusters.

A curve such as the k-means inertia against k, or the error of LSA's rank-r approximation against
r, falls steeply and then flattens. Kneedle (Satopää et al. 2011, the ``kneed`` package) scales
both axes to [0, 1] and looks for the point farthest below the chord from the first point to the
last: the *elbow*, where the steep part ends, whose x is the k (or the rank) to use. Kneedle
returns the first such point it can confirm, so a curve that wobbles early can stop it early:
give it the smooth, convex form of a curve (LSA's error curve rather than its singular values).

Kneedle needs a bend to find. A curve with fewer than three points, a flat curve and a straight
or concave one have none; :func:`elbow` then falls back to a documented point and says why in
``Elbow.reason`` (``found`` is False), rather than returning None.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from kneed import KneeLocator
from numpy.typing import ArrayLike

from models.corpus import InvalidParameterError, LengthMismatchError

__all__ = ["Elbow", "elbow"]

_MIN_POINTS = 3


@dataclass(frozen=True)
class Elbow:
    """Where a decreasing curve bends.

    Parameters
    ----------
    index : int
        The 0-based position of the elbow in the curve.
    x : float
        The x value at the elbow (``index + 1`` unless the caller passed x values).
    found : bool
        True when Kneedle found the elbow; False when a fallback chose ``index``.
    reason : str
        How the point was chosen, for logs and reports.
    """

    index: int
    x: float
    found: bool
    reason: str


def elbow(y: ArrayLike, *, x: ArrayLike | None = None, sensitivity: float = 1.0) -> Elbow:
    """The elbow (Kneedle) of a decreasing, convex curve, with fallbacks where it has none.

    Parameters
    ----------
    y : array-like of shape (n_points,), float
        The curve, e.g. k-means inertia or LSA's approximation error; finite.
    x : array-like of shape (n_points,), float, optional
        Increasing x values (e.g. the k of each inertia). By default 1, 2, ..., n_points.
    sensitivity : float, default 1.0
        Kneedle's S: larger values need a sharper bend before calling it an elbow.

    Returns
    -------
    Elbow
        Fallbacks (``found`` False): fewer than 3 points, or a flat curve -> the first point
        (nothing shows that going further pays); no point below the chord (a straight or
        concave curve) -> the first point; a bend too gentle for the sensitivity -> the point
        farthest below the chord, Kneedle's own candidate without its threshold.
    """
    y = np.asarray(y, dtype=np.float64)
    if y.ndim != 1 or y.size == 0 or not np.all(np.isfinite(y)):
        raise InvalidParameterError("y", y.shape, "a non-empty 1-D curve of finite values")
    x = np.arange(1, y.size + 1, dtype=np.float64) if x is None else np.asarray(x, np.float64)
    if x.shape != y.shape:
        raise LengthMismatchError("x", x.size, "y", y.size)
    if not np.all(np.diff(x) > 0):
        raise InvalidParameterError("x", x.tolist(), "strictly increasing values")
    if sensitivity <= 0:
        raise InvalidParameterError("sensitivity", sensitivity, "a number > 0")

    def fallback(index: int, reason: str) -> Elbow:
        return Elbow(index=index, x=float(x[index]), found=False, reason=reason)

    if y.size < _MIN_POINTS:
        return fallback(0, f"only {y.size} points: too few for a bend")
    span = np.ptp(y)
    if span <= 1e-12 * max(1.0, float(np.abs(y).max())):
        return fallback(0, "the curve is flat")
    # Kneedle's difference curve for a decreasing convex curve: how far each point lies below
    # the chord, both axes scaled to [0, 1]. Computed here too, for the fallbacks.
    below_chord = (y.max() - y) / span - (x - x.min()) / np.ptp(x)
    if below_chord.max() <= 1e-12:
        return fallback(0, "no point lies below the chord (a straight or concave curve)")
    locator = KneeLocator(x, y, S=sensitivity, curve="convex", direction="decreasing")
    if locator.knee is None:
        return fallback(int(np.argmax(below_chord)),
                        "the bend is too gentle for Kneedle; its farthest point is used")
    index = int(np.flatnonzero(x == locator.knee)[0])
    return Elbow(index=index, x=float(x[index]), found=True, reason="Kneedle")
