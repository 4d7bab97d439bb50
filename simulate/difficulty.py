"""What makes the simulated people as hard to read as real ones: nine sources, each a switch.

The paper's robot saw people through an OpenNI skeleton tracker on a head-mounted depth camera,
in a kitchen where the things people use stand side by side, and its clips were marked by
volunteers. Each source below is one way that world departs from clean, separable data; every
one is on by default (``Difficulty()``), ``Difficulty.none()`` is the clean simulator, and
``awh simulate --difficulty all,-hand_snap`` turns one off (the README's calibration table
gives what each does to the experiments).

The tracker (:mod:`simulate.sensing`):

- ``jitter``: depth-dependent noise correlated in time, and rare outliers.
- ``left_right_swap``: the skeleton mirrored while the person faces away (the tracker assumes a
  frontal person).
- ``edge_loss``: joints near the image edge or out of it are lost; the tracker reports them at
  their last seen position (frozen), with confidence 0.
- ``hand_snap``: a hand that touches an object is snapped onto it (hand and object are one depth
  blob), and stays stuck there a moment after it leaves.
- ``object_merge``: a person standing against a large object has part of it merged into the
  body: torso, shoulders and hips are pulled towards it.

The people (:mod:`simulate.behaviour`):

- ``shared_objects``: activities use their neighbours' objects (the kettle is filled at the sink,
  tea is poured from the kettle, a print job is released at the printer's screen), from a spot
  between them; people stand less exactly where they stand.
- ``interruptions``: an activity is paused half-way (a look at the phone, a word to someone) or
  another one is done in the middle of it (getting the tea while the kettle boils): one clip
  then holds two activities.

The annotators (:mod:`simulate.day`):

- ``partial_views``: activities are labelled when a quarter of them is in view, not half, and
  the tracker keeps people of whom fewer joints are seen, so clips hold people entering and
  leaving the field of view.
- ``boundary_noise``: clip boundaries are a second or two off, as a volunteer marks them.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace

from simulate.errors import SimulationParamsError

# -- magnitudes (calibrated: the README's calibration table) ---------------------------------

EDGE_MARGIN_PX = 48.0
"""Joints within this many pixels of the image border are lost (``edge_loss``)."""
SNAP_DISTANCE_M = 0.07
"""A hand this close to a key object's box is one blob with it (``hand_snap``)."""
SNAP_PROB = 0.7
"""Chance a contact is snapped (the tracker does not always fail)."""
SNAP_HOLD_S = (0.4, 2.0)
"""How long a snapped hand stays on the object after it leaves, seconds (uniform)."""
MERGE_DISTANCE_M = 0.35
"""A torso this close to a large key object's box merges with it (``object_merge``)."""
MERGE_MIN_VOLUME_M3 = 0.05
"""Key objects at least this big merge into bodies (fridge, water cooler, microwave, bins)."""
MERGE_PULL = (0.15, 0.45)
"""Fraction of the way to the object's centre the body joints move, per contact (uniform)."""
MERGE_PROB = 0.6
"""Chance a stretch of standing against an object is merged."""
SHARED_STAND_SIGMA_M = 0.12
"""Spread of where people stand along the counter (``shared_objects``; else 0.06 m)."""
SHARED_STAND_TOWARDS = 0.4
"""A shared activity is done from this fraction of the way to its second object's spot."""
INTERRUPT_PROB = 0.6
"""Chance an activity is paused half-way (``interruptions``)."""
INTERRUPT_S = 12.0
"""Median length of a pause, seconds (lognormal, log sd 0.6)."""
OWN_DURATION_SHARE = 0.6
"""With ``interruptions``, an activity's own time is this share of its class's duration: the
class durations are fitted to the paper's clip lengths, which hold the pauses and nested
activities too (so clips keep the paper's length, mean 137 poses, either way)."""
NEST_PROB = 0.9
"""Chance the next activity of a routine is done in the middle of this one, when it is near."""
NEST_DISTANCE_M = 2.5
"""How near (between the places people stand) the next activity must be to be nested."""
ANNOTATED_SHARE = (0.5, 0.25)
"""Share of an activity's frames a track must hold to be labelled: (clean, ``partial_views``)."""
TRACKED_JOINTS = (8, 6)
"""Joints that must be seen (torso among them) to track a person: (clean, ``partial_views``)."""
BOUNDARY_SIGMA_S = 1.5
"""Standard deviation of an annotator's error at each clip boundary, seconds."""
BOUNDARY_MAX_S = 3.0
"""The largest error at a boundary, seconds."""


@dataclass(frozen=True)
class Difficulty:
    """Which sources of difficulty the simulator applies; all on by default.

    Each attribute is one source of the module docstring, ``True`` when applied.
    """

    jitter: bool = True
    left_right_swap: bool = True
    edge_loss: bool = True
    hand_snap: bool = True
    object_merge: bool = True
    shared_objects: bool = True
    interruptions: bool = True
    partial_views: bool = True
    boundary_noise: bool = True

    @classmethod
    def none(cls) -> Difficulty:
        """The clean simulator: every source off."""
        return cls(**{name: False for name in cls.sources()})

    @classmethod
    def sources(cls) -> tuple[str, ...]:
        """The sources' names, in the docstring's order."""
        return tuple(f.name for f in fields(cls))

    @classmethod
    def parse(cls, spec: str) -> Difficulty:
        """A difficulty from ``all``, ``none``, or names joined by commas.

        ``all,-hand_snap`` is everything but hand snapping; ``none,jitter`` only jitter; a bare
        list of names (``jitter,edge_loss``) turns on just those.
        """
        items = [s.strip() for s in spec.split(",") if s.strip()]
        if not items:
            raise SimulationParamsError("difficulty", spec, _SPEC_HELP)
        first = items[0]
        base = cls() if first == "all" else cls.none()
        if first in ("all", "none"):
            items = items[1:]
        changes = {}
        for item in items:
            name = item.lstrip("+-")
            if name not in cls.sources():
                raise SimulationParamsError("difficulty", spec, _SPEC_HELP)
            changes[name] = not item.startswith("-")
        return replace(base, **changes)

    def spec(self) -> str:
        """The shortest :meth:`parse` string for this difficulty."""
        on = [name for name in self.sources() if getattr(self, name)]
        off = [name for name in self.sources() if not getattr(self, name)]
        if not off:
            return "all"
        if not on:
            return "none"
        if len(off) <= len(on):
            return ",".join(["all", *(f"-{name}" for name in off)])
        return ",".join(on)


_SPEC_HELP = ("'all', 'none', or source names joined by commas, '-name' to turn one off "
              f"(sources: {', '.join(Difficulty.sources())})")
