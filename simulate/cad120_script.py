"""The CAD-120 activities as scripts of sub-activities on the objects the dataset uses for them.

The Cornell activities dataset (CAD-120) has 10 high-level activities, each a sequence of
sub-activities (reaching, moving, placing, opening, closing, pouring, eating, drinking,
scrubbing, null) acting on a few objects (``activityLabel.txt`` names them by type). A script
here is one video's list of :class:`Step` s, drawn per video: the order of the objects, how
often a bite is taken, whether the person pauses (``null``) vary, so that two videos of one
activity differ while keeping what makes the activity what it is (which objects, in which
order, moved or not, how near the hands).

Object sizes are boxes ``(width, depth, height)`` in metres, near those of the dataset's
objects.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

ACTIVITIES = (
    "arranging_objects", "cleaning_objects", "having_meal", "making_cereal",
    "microwaving_food", "picking_objects", "stacking_objects", "taking_food",
    "taking_medicine", "unstacking_objects",
)  # fmt: skip
SUBACTIVITIES = ("reaching", "moving", "placing", "opening", "closing", "pouring", "eating",
                 "drinking", "scrubbing", "null")

#: Object type -> box size (width, depth, height), metres.
OBJECT_SIZES: dict[str, tuple[float, float, float]] = {
    "plate": (0.24, 0.24, 0.03), "bowl": (0.15, 0.15, 0.07), "cup": (0.08, 0.08, 0.10),
    "box": (0.19, 0.07, 0.28), "milk": (0.09, 0.09, 0.24), "medcinebox": (0.10, 0.05, 0.07),
    "microwave": (0.48, 0.36, 0.28), "cloth": (0.15, 0.10, 0.03), "remote": (0.05, 0.18, 0.02),
    "book": (0.17, 0.24, 0.03),
}

#: Nominal duration of a sub-activity, seconds (a subject's speed and noise scale it).
SECONDS: dict[str, float] = {
    "reaching": 0.9, "moving": 1.0, "placing": 0.8, "opening": 1.2, "closing": 1.0,
    "pouring": 1.8, "eating": 2.0, "drinking": 1.5, "scrubbing": 2.2, "null": 0.7,
}

#: The affordance an object acted on has in a sub-activity (the others are ``stationary``).
AFFORDANCE = {
    "reaching": "reachable", "moving": "movable", "placing": "placeable",
    "opening": "openable", "closing": "closeable", "pouring": "pourable",
    "eating": "containable", "drinking": "drinkable", "scrubbing": "cleaner",
}
#: The affordance of the second object of a sub-activity (poured into, cleaned).
TARGET_AFFORDANCE = {"pouring": "pourto", "scrubbing": "cleanable"}


@dataclass(frozen=True)
class Step:
    """One sub-activity of a video.

    Parameters
    ----------
    label : str
        The sub-activity (:data:`SUBACTIVITIES`).
    obj : int or None
        Index of the object acted on in the video's object list (the held one while moving).
    to : str or None
        Where the hand goes: ``slot:<n>`` (a free place on the table), ``stack:<i>`` (on top of
        object i), ``in:<i>`` (inside object i), ``over:<i>`` (above object i), ``mouth``,
        ``chest``; None for the object's own grasp point or the hands at rest.
    target : int or None
        The second object (poured into, scrubbed, eaten from).
    both : bool
        Both hands act (the other one steadies or opens).
    """

    label: str
    obj: int | None = None
    to: str | None = None
    target: int | None = None
    both: bool = False


@dataclass(frozen=True)
class Script:
    """One video's activity: its object types (``activityLabel.txt`` order, numbered from 1
    in the files), where each starts (``slot:<n>``, ``stack:<i>`` or ``in:<i>``) and its
    steps."""

    activity: str
    objects: tuple[str, ...]
    starts: tuple[str, ...]
    steps: tuple[Step, ...]


def _pick(obj: int, to: str) -> list[Step]:
    """Reach for object ``obj``, lift it (over the stack it goes on) and put it at ``to``."""
    lift = "over:" + to.partition(":")[2] if to.startswith("stack") else "lift"
    return [Step("reaching", obj), Step("moving", obj, to=lift), Step("placing", obj, to=to)]


def _pauses(rng: np.random.Generator, steps: list[Step]) -> list[Step]:
    """A ``null`` at the start and the end, and now and then one between steps with empty
    hands (people pause)."""
    out = [Step("null")]
    for i, step in enumerate(steps):
        out.append(step)
        ends_holding = step.label in ("reaching", "moving", "opening", "pouring", "drinking",
                                      "scrubbing")
        if not ends_holding and i + 1 < len(steps) and rng.random() < 0.3:
            out.append(Step("null"))
    return [*out, Step("null")]


def _arranging(rng: np.random.Generator) -> Script:
    objects = ("plate", "bowl", "cup")
    steps: list[Step] = []
    order = [int(i) for i in rng.permutation(3)]
    for k, i in enumerate(order):
        steps += _pick(i, f"slot:{3 + k}")
    if rng.random() < 0.5:  # one of them put right again, where one started
        i = order[int(rng.integers(3))]
        steps += _pick(i, f"slot:{int(rng.integers(3))}")
    return Script("arranging_objects", objects, ("slot:0", "slot:1", "slot:2"), tuple(steps))


def _cleaning(rng: np.random.Generator) -> Script:
    scrubs = int(rng.integers(1, 5))  # people scrub once or go over it again and again
    steps = [Step("reaching", 0), Step("opening", 0), Step("reaching", 1),
             Step("moving", 1, to="in:0"),
             *[Step("scrubbing", 1, to="in:0", target=0)] * scrubs,
             Step("moving", 1, to="lift"), Step("placing", 1, to="slot:3"),
             Step("reaching", 0), Step("closing", 0)]
    if rng.random() < 0.5:  # some wipe the table as well
        at = 4 + scrubs
        steps[at:at] = [Step("moving", 1, to="slot:4"), Step("scrubbing", 1, to="slot:4")]
    return Script("cleaning_objects", ("microwave", "cloth"), ("slot:5", "slot:1"),
                  tuple(steps))


def _meal(rng: np.random.Generator) -> Script:
    def bites() -> list[Step]:  # a meal is eaten at its own pace: a few bites or many
        return [Step("eating", None, target=0) for _ in range(int(rng.integers(1, 7)))]

    drink = [Step("reaching", 1), Step("moving", 1, to="mouth"), Step("drinking", 1,
                                                                      to="mouth"),
             Step("moving", 1, to="lift"), Step("placing", 1, to="slot:2")]
    steps = [*bites(), *drink, *bites()] if rng.random() < 0.7 else [*drink, *bites()]
    if rng.random() < 0.3:  # and a second drink
        steps += [*drink, *bites()]
    return Script("having_meal", ("bowl", "cup"), ("slot:0", "slot:2"), tuple(steps))


def _cereal(rng: np.random.Generator) -> Script:
    steps: list[Step] = []
    for obj in (1, 2) if rng.random() < 0.8 else (2, 1):
        pours = 1 if rng.random() < 0.7 else 2  # a little more
        steps += [Step("reaching", obj), Step("moving", obj, to="over:0"),
                  *[Step("pouring", obj, to="over:0", target=0)] * pours,
                  Step("moving", obj, to="lift"), Step("placing", obj, to=f"slot:{obj + 2}")]
    return Script("making_cereal", ("bowl", "box", "milk"), ("slot:0", "slot:1", "slot:2"),
                  tuple(steps))


def _microwaving(rng: np.random.Generator) -> Script:
    steps = [Step("reaching", 0), Step("opening", 0), Step("reaching", 1),
             Step("moving", 1, to="lift"), Step("placing", 1, to="in:0"),
             Step("reaching", 0), Step("closing", 0)]
    return Script("microwaving_food", ("microwave", "bowl"), ("slot:5", "slot:0"),
                  tuple(steps))


def _picking(rng: np.random.Generator) -> Script:
    kind = ("cup", "remote", "book", "bowl")[int(rng.integers(4))]
    steps = [Step("reaching", 0), Step("moving", 0, to="chest")]
    if rng.random() < 0.4:  # a look at it, held up
        steps.append(Step("moving", 0, to="mouth"))
    return Script("picking_objects", (kind,), (f"slot:{int(rng.integers(3))}",), tuple(steps))


def _stacking(rng: np.random.Generator) -> Script:
    kind = "plate" if rng.random() < 0.5 else "bowl"
    n = int(rng.integers(3, 6))  # the dataset's stacks are of three to five objects of a kind
    order = [int(i) for i in rng.permutation(n)]
    base, rest = order[0], order[1:]
    steps: list[Step] = []
    below = base
    for i in rest:
        steps += _pick(i, f"stack:{below}")
        below = i
    return Script("stacking_objects", (kind,) * n, tuple(f"slot:{i}" for i in range(n)),
                  tuple(steps))


def _taking_food(rng: np.random.Generator) -> Script:
    steps = [Step("reaching", 0), Step("opening", 0), Step("reaching", 1),
             Step("moving", 1, to="lift"), Step("placing", 1, to="slot:1"),
             Step("reaching", 0), Step("closing", 0)]
    return Script("taking_food", ("microwave", "bowl"), ("slot:5", "in:0"), tuple(steps))


def _medicine(rng: np.random.Generator) -> Script:
    steps = [Step("reaching", 0), Step("moving", 0, to="chest"),
             Step("opening", 0, to="chest", both=True), Step("eating", None, to="mouth"),
             Step("placing", 0, to="slot:3"),
             Step("reaching", 1), Step("moving", 1, to="mouth"), Step("drinking", 1,
                                                                      to="mouth"),
             Step("moving", 1, to="lift"), Step("placing", 1, to="slot:4")]
    return Script("taking_medicine", ("medcinebox", "cup"), ("slot:0", "slot:2"),
                  tuple(steps))


def _unstacking(rng: np.random.Generator) -> Script:
    kind = "plate" if rng.random() < 0.5 else "bowl"
    n = int(rng.integers(3, 6))
    steps: list[Step] = []
    for k, i in enumerate(range(n - 1, 0, -1)):  # from the top of the stack down
        steps += _pick(i, f"slot:{k + 1}")
    starts = ("slot:0", *(f"stack:{i}" for i in range(n - 1)))
    return Script("unstacking_objects", (kind,) * n, starts, tuple(steps))


_BUILDERS: dict[str, Callable[[np.random.Generator], Script]] = {
    "arranging_objects": _arranging, "cleaning_objects": _cleaning, "having_meal": _meal,
    "making_cereal": _cereal, "microwaving_food": _microwaving, "picking_objects": _picking,
    "stacking_objects": _stacking, "taking_food": _taking_food,
    "taking_medicine": _medicine, "unstacking_objects": _unstacking,
}


def draw_script(activity: str, rng: np.random.Generator) -> Script:
    """One video's script of ``activity`` (one of :data:`ACTIVITIES`), pauses added."""
    script = _BUILDERS[activity](rng)
    return Script(script.activity, script.objects, script.starts,
                  tuple(_pauses(rng, list(script.steps))))


def affordances(step: Step, n_objects: int) -> tuple[str, ...]:
    """One affordance per object for a ``labeling.txt`` line."""
    out = ["stationary"] * n_objects
    if step.obj is not None:
        out[step.obj] = AFFORDANCE.get(step.label, "stationary")
    if step.target is not None and step.target != step.obj:
        out[step.target] = TARGET_AFFORDANCE.get(step.label, "stationary")
    return tuple(out)
