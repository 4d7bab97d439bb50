"""What people do: the activity classes, their hand motions and durations, and daily routines.

The 11 labelled classes are the source paper's, with its counts over a week (Table: wash cup 82,
take object from fridge 81, ...). Unlabelled behaviours (taking a cup from the shelves, reading
the notice board, cutting a birthday cake...) happen too: annotators did not label them, but they
are in the poses, as in real data.

A class's motion is a few *phases*: over a fraction of the activity's duration, one hand (the
active one, the other one, or both) moves to a target near the key object's interaction point
(or in front of the body), possibly drifting and oscillating (scrubbing, tapping, pouring).
Offsets are in the object's frame as seen by its user: ``x`` from the object towards the person,
``y`` to the person's left, ``z`` up, metres.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import numpy as np
from scipy.optimize import nnls

Vec = tuple[float, float, float]
_Z: Vec = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class Phase:
    """One hand motion of an activity.

    Parameters
    ----------
    start, end : float
        Fractions of the activity's duration, 0..1.
    hand : str
        ``active``, ``other`` or ``both``.
    offset0, offset1 : tuple of 3 float
        Target offset at the start and end of the phase (linear drift), metres.
    amplitude : tuple of 3 float
        Oscillation amplitude around the target, metres.
    frequency : float
        Oscillation frequency, Hz.
    body : bool
        Target relative to the chest (x forward, y left, z up from the neck), not the object.
    """

    start: float
    end: float
    hand: str
    offset0: Vec = _Z
    offset1: Vec | None = None
    amplitude: Vec = _Z
    frequency: float = 0.0
    body: bool = False


@dataclass(frozen=True)
class ActivityClass:
    """A kind of activity.

    Parameters
    ----------
    name : str
        Identifier, e.g. ``wash_cup``.
    label : str or None
        The ground-truth label annotators give it; ``None`` for unlabelled behaviours.
    target : str
        Key object or place (see :mod:`simulate.world`) it happens at.
    median_s, sigma : float
        Duration is lognormal with this median (seconds) and log standard deviation: a long tail.
    phases : tuple of Phase
        The hand motions.
    """

    name: str
    label: str | None
    target: str
    median_s: float
    sigma: float
    phases: tuple[Phase, ...]


_CHEST: Vec = (0.3, 0.0, -0.15)

CLASSES: dict[str, ActivityClass] = {
    c.name: c
    for c in (
        ActivityClass("wash_cup", "wash_cup", "sink", 45.1, 0.9, (
            Phase(0.02, 0.12, "active", (0.05, 0.0, 0.2), amplitude=(0.0, 0.0, 0.0)),  # tap
            Phase(0.1, 0.95, "both", (0.05, 0.0, 0.02), amplitude=(0.04, 0.05, 0.03),
                  frequency=2.2),
        )),
        ActivityClass("take_object_from_fridge", "take_object_from_fridge", "fridge", 22.5, 0.9, (
            Phase(0.0, 0.3, "active", _Z, (0.35, 0.25, 0.0)),  # open the door along its arc
            Phase(0.3, 0.75, "other", (-0.15, -0.3, -0.15), amplitude=(0.05, 0.05, 0.05),
                  frequency=0.6),
            Phase(0.75, 1.0, "active", (0.35, 0.25, 0.0), _Z),
        )),
        ActivityClass("use_kettle", "use_kettle", "kettle", 48.3, 0.9, (
            Phase(0.0, 0.15, "active", _Z, (0.0, 0.0, 0.12)),
            Phase(0.15, 0.5, "active", (0.05, 0.0, 0.14), (0.12, 0.2, 0.1),
                  amplitude=(0.0, 0.0, 0.03), frequency=0.5),
            Phase(0.5, 0.6, "active", (0.12, 0.2, 0.1), _Z),
            Phase(0.2, 0.5, "other", (0.15, 0.28, -0.02)),  # holds the cup
        )),
        ActivityClass("throw_trash_in_bin", "throw_trash_in_bin", "waste_bin", 6, 0.6, (
            Phase(0.1, 0.8, "active", (0.08, 0.0, 0.1), (0.0, 0.0, 0.02)),
        )),
        ActivityClass("take_paper_towel", "take_paper_towel", "paper_towel_dispenser", 7.5, 0.6, (
            Phase(0.05, 0.4, "active", _Z, (0.05, 0.0, -0.15)),
            Phase(0.45, 0.75, "active", _Z, (0.05, 0.0, -0.15)),
            Phase(0.8, 1.0, "both", _CHEST, amplitude=(0.03, 0.03, 0.02), frequency=2.0,
                  body=True),  # dries the hands
        )),
        ActivityClass("take_tea_coffee", "take_tea_coffee", "tea_coffee_pot", 29, 0.9, (
            Phase(0.0, 0.2, "active", _Z, (0.0, 0.0, 0.1)),
            Phase(0.2, 0.7, "active", (0.08, -0.15, 0.12), (0.08, -0.15, 0.08),
                  amplitude=(0.0, 0.0, 0.02), frequency=0.8),
            Phase(0.15, 0.75, "other", (0.12, -0.25, -0.04)),
            Phase(0.7, 0.85, "active", (0.08, -0.15, 0.08), _Z),
        )),
        ActivityClass("use_printer_interface", "use_printer_interface", "printer_screen", 32.2,
                      0.9, (
            Phase(0.05, 0.95, "active", _Z, amplitude=(0.02, 0.06, 0.02), frequency=1.1),
        )),
        ActivityClass("use_water_cooler", "use_water_cooler", "water_cooler", 22.5, 0.9, (
            Phase(0.05, 0.9, "both", (0.02, 0.0, -0.06), amplitude=(0.0, 0.0, 0.01),
                  frequency=0.3),
        )),
        ActivityClass("take_printout_from_tray", "take_printout_from_tray", "paper_tray", 11.3,
                      0.9, (
            Phase(0.1, 0.5, "active", _Z, (0.05, 0.0, 0.03)),
            Phase(0.55, 1.0, "both", _CHEST, amplitude=(0.0, 0.0, 0.01), frequency=0.2,
                  body=True),  # reads the printout
        )),
        ActivityClass("microwave_food", "microwave_food", "microwave", 80.5, 0.9, (
            Phase(0.0, 0.08, "active", (0.0, 0.12, 0.0), (0.3, 0.3, 0.0)),
            Phase(0.08, 0.18, "both", (-0.15, 0.0, -0.05)),
            Phase(0.18, 0.24, "active", (0.3, 0.3, 0.0), (0.0, 0.12, 0.0)),
            Phase(0.24, 0.3, "active", (0.0, -0.2, 0.05), amplitude=(0.02, 0.0, 0.0),
                  frequency=2.0),  # keypad
            Phase(0.85, 0.9, "active", (0.0, 0.12, 0.0), (0.3, 0.3, 0.0)),
            Phase(0.9, 0.98, "both", (-0.15, 0.0, -0.05), (0.1, 0.0, 0.0)),
        )),
        ActivityClass("opening_double_doors", "opening_double_doors", "double_door", 5.2, 0.6, (
            Phase(0.0, 0.9, "active", (0.35, 0.3, 0.0), (-0.05, 0.3, 0.0)),
            Phase(0.3, 0.9, "other", (0.3, -0.3, 0.0), (-0.05, -0.3, 0.0)),
        )),
        # Unlabelled behaviours.
        ActivityClass("take_cup_from_shelves", None, "shelves", 4.0, 0.4, (
            Phase(0.1, 0.7, "active", _Z, (0.1, 0.0, -0.1)),
        )),
        ActivityClass("read_notice_board", None, "notice_board", 20.0, 0.8, (
            Phase(0.3, 0.45, "active", (0.05, 0.1, 0.0)),  # points at a notice
        )),
        ActivityClass("cut_birthday_cake", None, "table", 40.0, 0.3, (
            Phase(0.05, 0.9, "active", (0.2, 0.0, 0.05), amplitude=(0.06, 0.0, 0.04),
                  frequency=1.5),
            Phase(0.05, 0.9, "other", (0.25, -0.2, 0.04)),
        )),
        ActivityClass("water_the_plant", None, "plant", 12.0, 0.4, (
            Phase(0.1, 0.9, "active", (0.1, 0.0, 0.1), (0.0, 0.1, 0.1)),
        )),
        ActivityClass("stretch", None, "here", 6.0, 0.4, (
            Phase(0.1, 0.8, "both", (0.05, 0.0, 0.55), body=True),
        )),
        ActivityClass("pick_up_from_floor", None, "here", 4.0, 0.4, (
            Phase(0.15, 0.75, "active", (0.45, 0.0, -1.25), (0.35, 0.0, -0.9), body=True),
        )),
        ActivityClass("phone_call", None, "here", 45.0, 0.9, (
            Phase(0.0, 1.0, "active", (0.05, 0.05, 0.28), body=True),
        )),
    )
}

#: Activities that use a neighbour's object too (``shared_objects``): the second object and the
#: hand motions there, in that object's frame. The kettle is filled at the sink, tea is poured
#: from the kettle, a washed cup is put down by the kettle, a print job is released at the
#: printer's screen and a printout picked up from the tray.
SHARED: dict[str, tuple[str, tuple[Phase, ...]]] = {
    "use_kettle": ("sink", (Phase(0.0, 0.14, "active", (0.05, 0.0, 0.18)),)),
    "take_tea_coffee": ("kettle", (Phase(0.38, 0.58, "active", (0.0, 0.0, 0.12),
                                         (0.08, 0.15, 0.1)),)),
    "wash_cup": ("kettle", (Phase(0.9, 1.0, "active", (0.1, -0.2, -0.08)),)),
    "use_printer_interface": ("paper_tray", (Phase(0.82, 1.0, "active", _Z, (0.05, 0.0, 0.03)),)),
    "take_printout_from_tray": ("printer_screen", (
        Phase(0.0, 0.14, "active", _Z, amplitude=(0.02, 0.04, 0.02), frequency=1.0),)),
}

#: The paper's annotated counts over its week, by label (total 493).
PAPER_COUNTS: dict[str, int] = {
    "wash_cup": 82,
    "take_object_from_fridge": 81,
    "use_kettle": 70,
    "throw_trash_in_bin": 65,
    "take_paper_towel": 45,
    "take_tea_coffee": 35,
    "use_printer_interface": 35,
    "use_water_cooler": 26,
    "take_printout_from_tray": 24,
    "microwave_food": 19,
    "opening_double_doors": 11,
}
LABELS: tuple[str, ...] = tuple(PAPER_COUNTS)

#: Routines: the labelled activities a visitor does, in order, as they go together in life.
#: Unlabelled steps (shelves) are added by :mod:`simulate.behaviour`.
ROUTINES: tuple[tuple[str, ...], ...] = (
    ("wash_cup", "take_paper_towel", "throw_trash_in_bin"),
    ("wash_cup",),
    ("wash_cup", "use_kettle", "take_tea_coffee"),
    ("use_kettle", "take_object_from_fridge", "take_tea_coffee"),
    ("use_kettle", "take_tea_coffee"),
    ("use_kettle", "take_object_from_fridge"),
    ("use_kettle", "wash_cup"),
    ("take_object_from_fridge",),
    ("take_object_from_fridge", "microwave_food"),
    ("take_object_from_fridge", "throw_trash_in_bin"),
    ("microwave_food", "throw_trash_in_bin"),
    ("throw_trash_in_bin",),
    ("take_paper_towel", "throw_trash_in_bin"),
    ("take_paper_towel",),
    ("use_printer_interface", "take_printout_from_tray"),
    ("use_printer_interface",),
    ("take_printout_from_tray", "throw_trash_in_bin"),
    ("use_water_cooler",),
    ("wash_cup", "use_water_cooler"),
    ("opening_double_doors",),
    ("take_object_from_fridge", "opening_double_doors"),
    ("wash_cup", "use_kettle", "take_object_from_fridge", "take_tea_coffee"),
    ("take_object_from_fridge", "microwave_food", "throw_trash_in_bin", "wash_cup"),
    ("use_printer_interface", "take_printout_from_tray", "throw_trash_in_bin"),
    ("use_kettle", "take_tea_coffee", "wash_cup", "take_paper_towel", "throw_trash_in_bin"),
    ("take_object_from_fridge", "use_kettle", "opening_double_doors"),
    ("use_printer_interface", "take_printout_from_tray", "opening_double_doors"),
    ("wash_cup", "take_paper_towel", "throw_trash_in_bin", "opening_double_doors"),
    ("use_printer_interface", "take_printout_from_tray", "use_water_cooler"),
    ("use_water_cooler", "throw_trash_in_bin"),
    ("take_printout_from_tray", "use_water_cooler", "opening_double_doors"),
)

#: Measured on the default deployment: how much more often than the geometric visibility of
#: :func:`simulate.day.label_visibility` predicts an activity of a class goes unannotated
#: (people half hidden, tracks lost, clips seen too briefly). Targets are scaled by it.
CALIBRATION: dict[str, float] = {
    "wash_cup": 0.785,
    "take_object_from_fridge": 1.008,
    "use_kettle": 1.068,
    "throw_trash_in_bin": 0.53,
    "take_paper_towel": 0.882,
    "take_tea_coffee": 1.088,
    "use_printer_interface": 1.415,
    "use_water_cooler": 1.174,
    "take_printout_from_tray": 1.258,
    "microwave_food": 1.244,
    "opening_double_doors": 2.379,
}

#: Share of observed people who do none of the labelled activities (paper: 77 of 287).
NO_ACTIVITY_SHARE = 77 / 287


#: Mean number of labelled activities of a visitor who does any (the paper has 493 clips over
#: 210 people with some: 2.35).
ACTIVITIES_PER_ACTIVE_VISITOR = 2.2


@cache
def routine_weights(visibility: tuple[tuple[str, float], ...] = ()) -> np.ndarray:
    """Probabilities of the routines, fitted so expected label counts follow the paper's.

    Non-negative least squares: the routine-by-label count matrix times the weights should give
    :data:`ACTIVITIES_PER_ACTIVE_VISITOR` labelled activities per visitor, split in the target
    proportions, with the weights summing to one (a heavily weighted extra row). Targets are
    the paper's counts scaled by :data:`CALIBRATION` and divided by ``visibility``: per label,
    the chance that the robot sees where it happens (it depends on the waypoints; floored at
    0.3 so rarely watched places do not flood the day). What the robot ends up annotating then
    has roughly the paper's proportions.

    Parameters
    ----------
    visibility : tuple of (label, probability) pairs
        Missing labels count as 1.

    Returns
    -------
    ndarray of shape (len(ROUTINES),)
        Probabilities summing to 1.
    """
    vis = dict(visibility)
    target = np.array([PAPER_COUNTS[lb] * CALIBRATION[lb] / max(vis.get(lb, 1.0), 0.3)
                       for lb in LABELS])
    target *= ACTIVITIES_PER_ACTIVE_VISITOR / target.sum()
    counts = np.array([[r.count(lb) for r in ROUTINES] for lb in LABELS], dtype=float)
    sum_weight = 30.0
    w, _ = nnls(np.vstack([counts, np.full(len(ROUTINES), sum_weight)]),
                np.r_[target, sum_weight])
    # Every routine keeps a little weight, so rarer co-occurrences still happen.
    w = np.maximum(w, 0.004)
    return w / w.sum()
