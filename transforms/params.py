"""Parameters of the qualitative encoding: which relations are computed, and how (DESIGN §8, §10).

:class:`QSRParams` is built by ``pipeline.config`` from ``awh.toml``; its defaults are the
paper's. It is validated once, here, so that the calculi can trust it.
"""

from __future__ import annotations

import itertools
import math
import numbers
from dataclasses import dataclass

from transforms.errors import InvalidParameterError
from warehouse.tables import JOINT_NAMES

__all__ = ["CALCULI", "QTC_VARIANTS", "SKELETON_JOINTS", "QSRParams"]

SKELETON_JOINTS = JOINT_NAMES
"""The 15 joints of a ``skeleton_tracker`` skeleton (DESIGN §5)."""

QTC_VARIANTS = ("qtc_b", "qtc_c", "qtc_bc")
"""The QTC variants; at most one of them is on."""

CALCULI = ("tpcc", "qdc", *QTC_VARIANTS)
"""Every calculus :class:`QSRParams` can switch on."""

# Characters that separate the parts of a node label (`graph:subject_type:object:value`) and
# the QDC and QTC parts of a map value (`near|-,0`); a QDC label must not contain them.
_LABEL_SEPARATORS = (":", "|", ",", " ")


def _is_number(value: object) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


@dataclass(frozen=True)
class QSRParams:
    """Which QSRs the encoder computes, between which joints, with which parameters.

    Sequences may be given as lists (as TOML gives them); they are stored as tuples, so the
    object stays hashable and immutable.

    Parameters
    ----------
    tpcc_origin : str, default "head"
        TPCC origin joint (camera frame).
    tpcc_relatum : str, default "torso"
        TPCC relatum joint; origin and relatum span the plane ``head-torso``.
    tpcc_referents : tuple of str
        The joints whose TPCC relation to the plane is computed, one camera row each.
    qdc_subjects : tuple of str
        The joints whose QDC and QTC relations to each key object are computed (map frame).
    qdc_boundaries : tuple of float, metres
        QDC thresholds Δ, strictly increasing and positive.
    qdc_labels : tuple of str
        One label per QDC region, one more than ``qdc_boundaries``, nearest first. The last one
        is the "too far to matter" region: its intervals are dropped.
    qtc_quantisation : float, metres per frame, default 0.1
        How far a point must move off the QTC double cross to count as moving.
    filter_window : int, default 10
        Window ``n`` of the mode filter applied to every relation sequence.
    calculi : tuple of str, default ("tpcc", "qdc", "qtc_b")
        The calculi that are on: any of :data:`CALCULI`, with at most one QTC variant. The map
        graph needs ``qdc`` (its intervals exist where a joint is near an object), so a QTC
        variant without ``qdc`` is refused.
    qtc_distance_threshold : float, metres, default 1.22
        For ``qtc_bc`` only: at or under it the QTC_C form, over it the QTC_B form.
    """

    tpcc_origin: str = "head"
    tpcc_relatum: str = "torso"
    tpcc_referents: tuple[str, ...] = ("left_hand", "right_hand", "left_shoulder", "right_shoulder")
    qdc_subjects: tuple[str, ...] = ("left_hand", "right_hand", "torso")
    qdc_boundaries: tuple[float, ...] = (0.25, 0.5, 1.0)
    qdc_labels: tuple[str, ...] = ("touch", "near", "medium", "ignore")
    qtc_quantisation: float = 0.1
    filter_window: int = 10
    calculi: tuple[str, ...] = ("tpcc", "qdc", "qtc_b")
    qtc_distance_threshold: float = 1.22

    def __post_init__(self) -> None:
        for name in ("tpcc_referents", "qdc_subjects", "qdc_boundaries", "qdc_labels", "calculi"):
            value = getattr(self, name)
            if isinstance(value, str) or not hasattr(value, "__iter__"):
                raise InvalidParameterError(name, value, "a list")
            object.__setattr__(self, name, tuple(value))
        self._check_joints()
        self._check_qdc()
        for name in ("qtc_quantisation", "qtc_distance_threshold"):
            value = getattr(self, name)
            if not (_is_number(value) and math.isfinite(value) and value >= 0):
                raise InvalidParameterError(name, value, "a distance >= 0 in metres")
        if (
            isinstance(self.filter_window, bool)
            or not isinstance(self.filter_window, int)
            or self.filter_window < 1
        ):
            raise InvalidParameterError("filter_window", self.filter_window, "an integer >= 1")
        self._check_calculi()

    def _check_joints(self) -> None:
        for name in ("tpcc_origin", "tpcc_relatum"):
            if getattr(self, name) not in SKELETON_JOINTS:
                raise InvalidParameterError(
                    name, getattr(self, name), f"one of {', '.join(SKELETON_JOINTS)}"
                )
        if self.tpcc_origin == self.tpcc_relatum:
            raise InvalidParameterError(
                "tpcc_relatum", self.tpcc_relatum, "a joint other than tpcc_origin"
            )
        for name in ("tpcc_referents", "qdc_subjects"):
            joints = getattr(self, name)
            bad = [j for j in joints if j not in SKELETON_JOINTS]
            if bad or len(set(joints)) != len(joints):
                raise InvalidParameterError(name, joints, "distinct joint names from DESIGN §5")
        if {self.tpcc_origin, self.tpcc_relatum} & set(self.tpcc_referents):
            raise InvalidParameterError(
                "tpcc_referents", self.tpcc_referents, "joints other than the origin and relatum"
            )

    def _check_qdc(self) -> None:
        bounds = self.qdc_boundaries
        if (
            not bounds
            or not all(_is_number(b) and math.isfinite(b) for b in bounds)
            or bounds[0] <= 0
            or any(b >= a for b, a in itertools.pairwise(bounds))
        ):
            raise InvalidParameterError(
                "qdc_boundaries", bounds, "positive distances in metres, strictly increasing"
            )
        labels = self.qdc_labels
        if len(labels) != len(bounds) + 1:
            raise InvalidParameterError(
                "qdc_labels", labels, f"{len(bounds) + 1} labels, one more than qdc_boundaries"
            )
        if (
            not all(isinstance(x, str) and x for x in labels)
            or len(set(labels)) != len(labels)
            or any(sep in x for x in labels for sep in _LABEL_SEPARATORS)
        ):
            raise InvalidParameterError(
                "qdc_labels", labels, "distinct non-empty words without ':', '|', ',' or spaces"
            )

    def _check_calculi(self) -> None:
        calculi = self.calculi
        if (
            not calculi
            or any(c not in CALCULI for c in calculi)
            or len(set(calculi)) != len(calculi)
        ):
            raise InvalidParameterError(
                "calculi", calculi, f"distinct names among {', '.join(CALCULI)}"
            )
        qtc = [c for c in calculi if c in QTC_VARIANTS]
        if len(qtc) > 1:
            raise InvalidParameterError("calculi", calculi, "at most one of qtc_b, qtc_c, qtc_bc")
        if qtc and "qdc" not in calculi:
            raise InvalidParameterError(
                "calculi", calculi, "qdc alongside a QTC variant (the map graph is built on it)"
            )

    @property
    def qtc(self) -> str | None:
        """The QTC variant that is on (``"qtc_b"``, ``"qtc_c"`` or ``"qtc_bc"``), or None."""
        return next((c for c in self.calculi if c in QTC_VARIANTS), None)

    @property
    def ignore_label(self) -> str:
        """The QDC label whose intervals are dropped: the last one."""
        return self.qdc_labels[-1]
