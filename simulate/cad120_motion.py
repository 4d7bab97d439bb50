"""One CAD-120 video acted out: the person's joints and the objects' positions at 30 Hz.

A :class:`~simulate.cad120_script.Script` becomes, step by step, a target and a weight per hand
and frame (the hand goes from where it is to the step's goal along a minimum-jerk path, with a
step's own excursion on top: to the mouth and back when eating, circles when scrubbing, a
wobble when pouring). The body is the standing body of :func:`simulate.body.pose_sequence`,
leaning forward as far as a target on the table needs, with two-link arms reaching the targets.
An object held follows the hand rigidly from the moment it is grasped (its offset to the hand
then) to the moment it is put down, and stays where it was put; so what the hands do to which
objects, in which order, is in the positions, as in the real videos.

Everything is in the room frame (:mod:`simulate.cad120_scene`), metres, frames from 0.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from simulate.body import Dimensions, J, arm_ik, lean_forward, pose_sequence
from simulate.cad120_scene import SLOTS, TABLE_HALF, TABLE_TOP
from simulate.cad120_script import OBJECT_SIZES, SECONDS, Script, Step
from simulate.planner import Plan

FRAME_RATE_HZ = 30
VIDEO_PACE_SIGMA = 0.2  # log standard deviation of one video's pace around the subject's
_UPPER = ("torso", "neck", "head", "left_shoulder", "right_shoulder")
_LEANS = np.linspace(0.0, 0.75, 31)


@dataclass(frozen=True)
class Subject:
    """How one subject acts: body, handedness, pace and where they stand.

    Parameters
    ----------
    name : str
        ``Subject1`` ...
    height : float
        Metres.
    right_handed : bool
    speed : float
        Duration factor of every sub-activity (above 1: slower).
    stand_x : float
        Room x of where they stand behind the table (their side of it), metres.
    noise : float
        Log standard deviation of a sub-activity's duration.
    """

    name: str
    height: float
    right_handed: bool
    speed: float
    stand_x: float
    noise: float


@dataclass
class Video:
    """A video acted out.

    Attributes
    ----------
    joints : ndarray of shape (n, 15, 3)
        Room frame, metres, :data:`ingest.msgs.definitions.JOINT_NAMES` order.
    objects : ndarray of shape (k, n, 3)
        Each object's box centre, room frame, metres.
    segments : list of (Step, first_frame, last_frame)
        The sub-activities, frames from 0, inclusive.
    held : ndarray of bool, shape (k, n)
        Whether each object is in a hand.
    """

    joints: np.ndarray
    objects: np.ndarray
    segments: list[tuple[Step, int, int]]
    held: np.ndarray


def _min_jerk(x: np.ndarray) -> np.ndarray:
    x = np.clip(x, 0.0, 1.0)
    return x**3 * (10 - 15 * x + 6 * x**2)


class _Stage:
    """The person's surroundings as the script goes: planned object positions and body points."""

    def __init__(self, script: Script, subject: Subject, rng: np.random.Generator) -> None:
        self.sizes = np.array([OBJECT_SIZES[o] for o in script.objects])
        self.slots = SLOTS + rng.normal(0.0, 0.02, SLOTS.shape)
        if not subject.right_handed:  # a left-handed subject's table is set the other way round
            self.slots[:, 0] *= -1
        self.person = np.array([subject.stand_x, TABLE_HALF[1] + 0.12])
        self.pos = np.zeros((len(script.objects), 3))
        for i, start in enumerate(script.starts):
            self.pos[i] = self.place(start, i)
        self.start = self.pos.copy()
        self.open_doors: set[int] = set()

    def place(self, where: str, i: int) -> np.ndarray:
        """Where object i's centre goes for ``slot:n``, ``stack:j`` or ``in:j``."""
        kind, _, n = where.partition(":")
        h = self.sizes[i, 2]
        if kind == "slot":
            return np.array([*self.slots[int(n)], TABLE_TOP + h / 2])
        j = int(n)
        below = self.pos[j]
        if kind == "stack":
            return below + np.array([0.0, 0.0, self.sizes[j, 2] / 2 + h / 2 + 0.004])
        # Inside: on the floor of object j, pushed to its back (away from the person).
        return below + np.array([0.0, -0.06, -self.sizes[j, 2] / 2 + h / 2 + 0.02])

    def toward_person(self, p: np.ndarray) -> np.ndarray:
        d = np.r_[self.person - p[:2], 0.0]
        return d / max(float(np.linalg.norm(d)), 1e-9)

    def grasp(self, i: int, side: float) -> np.ndarray:
        """The hand's point on object i: its side facing the person (a microwave's handle)."""
        p = self.pos[i]
        toward = self.toward_person(p)
        reach = self.sizes[i, 1] / 2 + 0.03
        if self.sizes[i, 0] > 0.3:  # the door handle, on the side away from the hinge
            lateral = np.array([-toward[1], toward[0], 0.0]) * side * self.sizes[i, 0] * 0.35
            return p + toward * reach + lateral
        return p + toward * reach + [0.0, 0.0, 0.02]



def _durations(script: Script, subject: Subject, rng: np.random.Generator, time_scale: float
               ) -> np.ndarray:
    """Frames per step (at least 8): the subject's pace, that video's (people are quicker or
    slower from one take to the next), and each step's own variation."""
    base = np.array([SECONDS[s.label] for s in script.steps]) * time_scale
    pace = subject.speed * rng.lognormal(0.0, VIDEO_PACE_SIGMA)
    seconds = base * pace * rng.lognormal(0.0, subject.noise, len(base))
    return np.maximum(np.round(seconds * FRAME_RATE_HZ), 8).astype(int)


def act(script: Script, subject: Subject, rng: np.random.Generator, time_scale: float = 1.0
        ) -> Video:
    """Act out one video's script (see the module docstring); ``time_scale`` shortens (below 1)
    or lengthens every sub-activity."""
    stage = _Stage(script, subject, rng)
    frames = _durations(script, subject, rng, time_scale)
    n = int(frames.sum())
    t = np.arange(n) / FRAME_RATE_HZ
    dims = Dimensions.draw(subject.height, rng)
    heading = -np.pi / 2 + rng.normal(0.0, 0.08)  # faces the table and the camera
    plan = Plan(person_id=0, height=subject.height, knot_t=[0.0, t[-1] + 1.0],
                knot_xy=[(0.0, 0.0), (0.0, 0.0)], head_t=[0.0, t[-1] + 1.0],
                head_a=[0.0, 0.0])
    body, _ = pose_sequence(plan, dims, t, sway_phase=float(rng.uniform(0, 2 * np.pi)))
    c, s = np.cos(heading), np.sin(heading)
    to_room = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    offset = np.r_[stage.person, 0.0]
    head0 = body[0, J["head"]] @ to_room.T + offset
    neck0 = body[0, J["neck"]] @ to_room.T + offset
    forward = to_room[:, 0]
    mouth = head0 + forward * 0.13 + [0.0, 0.0, -0.09]
    chest = neck0 + forward * 0.32 + [0.0, 0.0, -0.2]

    main = 1 if subject.right_handed else 0  # hand index: 0 left, 1 right
    side = -1.0 if subject.right_handed else 1.0  # the main hand's side, room lateral sign
    target = np.zeros((2, n, 3))
    weight = np.zeros((2, n))
    cur = [chest.copy(), chest.copy()]
    w_cur = [0.0, 0.0]
    holding: list[int | None] = [None, None]
    grips: list[list[int]] = []  # [object, hand, first frame, last frame]
    segments = []
    f0 = 0
    for step, nf in zip(script.steps, frames, strict=True):
        sl = slice(f0, f0 + nf)
        x = np.linspace(0.0, 1.0, nf)
        ramp = _min_jerk(x)[:, None]
        hand = main
        if step.label == "eating" and holding[main] is not None:
            hand = 1 - main  # the pill, taken with the free hand
        goal, excursion, w_goal = _goal(step, stage, hand, holding, side, mouth, chest, x)
        if w_cur[hand] == 0.0:
            cur[hand] = goal.copy()  # from rest: only the weight ramps
        target[hand, sl] = cur[hand] + (goal - cur[hand]) * ramp + excursion
        weight[hand, sl] = w_cur[hand] + (w_goal - w_cur[hand]) * ramp[:, 0]
        other = 1 - hand
        if step.both:
            lateral = np.array([-forward[1], forward[0], 0.0]) * 0.09 * (1 if hand == 0 else -1)
            if w_cur[other] == 0.0:
                cur[other] = goal - lateral
            target[other, sl] = cur[other] + (goal - lateral - cur[other]) * ramp
            weight[other, sl] = w_cur[other] + (1.0 - w_cur[other]) * ramp[:, 0]
            cur[other], w_cur[other] = goal - lateral, 1.0
        else:
            target[other, sl] = cur[other]
            weight[other, sl] = w_cur[other] * (1 - ramp[:, 0]) if holding[other] is None \
                else w_cur[other]
            if holding[other] is None:
                w_cur[other] = 0.0
        cur[hand], w_cur[hand] = goal, w_goal
        # Grasp at the end of a reach, release at the end of a placing.
        if step.label == "reaching" and step.obj is not None and stage.sizes[step.obj, 0] < 0.3:
            holding[hand] = step.obj
            grips.append([step.obj, hand, f0 + nf - 1, n - 1])
        if step.label == "placing" and holding[hand] is not None:
            obj = holding[hand]
            stage.pos[obj] = stage.place(step.to or "slot:3", obj)
            grips[_last_grip(grips, obj)][3] = f0 + nf - 1
            holding[hand] = None
        if step.label == "moving" and holding[hand] is not None and step.to:
            stage.pos[holding[hand]] = goal - _hand_offset(stage, holding[hand])
        segments.append((step, f0, f0 + nf - 1))
        f0 += nf

    joints = _arms(body, dims, target, weight, to_room, offset)
    objects = _object_paths(stage.start, joints, grips)
    held = np.zeros((len(script.objects), n), bool)
    for obj, _, g0, g1 in grips:
        held[obj, g0:g1 + 1] = True
    return Video(joints, objects, segments, held)


def _last_grip(grips: list[list[int]], obj: int) -> int:
    return max(i for i, g in enumerate(grips) if g[0] == obj)


def _hand_offset(stage: _Stage, obj: int) -> np.ndarray:
    """Nominal hand-from-centre offset of a held object (planning only)."""
    return stage.toward_person(stage.pos[obj]) * (stage.sizes[obj, 1] / 2 + 0.03) + \
        [0.0, 0.0, 0.02]


def _goal(step: Step, stage: _Stage, hand: int, holding: list[int | None], side: float,
          mouth: np.ndarray, chest: np.ndarray, x: np.ndarray
          ) -> tuple[np.ndarray, np.ndarray, float]:
    """A step's end target (3,), its excursion (nf, 3) on top of the path, and the end weight."""
    zero = np.zeros((len(x), 3))
    held = holding[hand]
    if step.label == "null":
        return chest, zero, (0.0 if held is None else 1.0)
    if step.label in ("reaching", "opening", "closing") and step.obj is not None and \
            step.to is None:
        obj = step.obj
        goal = stage.grasp(obj, side)
        if stage.sizes[obj, 0] <= 0.3:
            return goal, zero, 1.0
        # A door swings about its hinge: the handle comes out towards the person. Opening and
        # closing move it along the arc; a reach goes to where the handle is now.
        toward = stage.toward_person(stage.pos[obj])
        lateral = np.array([-toward[1], toward[0], 0.0]) * side
        swing = toward * 0.22 - lateral * 0.16
        was_open = obj in stage.open_doors
        if step.label == "opening":
            stage.open_doors.add(obj)
        elif step.label == "closing":
            stage.open_doors.discard(obj)
        goal = goal + swing if obj in stage.open_doors else goal
        bulge = np.sin(np.pi * x)[:, None] * (toward * 0.06)
        return goal, (bulge if was_open != (obj in stage.open_doors) else zero), 1.0
    if step.label == "eating":
        bowl = chest if step.target is None else \
            stage.grasp(step.target, side) + np.array([0.0, 0.0, 0.05])
        cycles = 2.0 if step.target is not None else 1.0
        lift = np.sin(np.pi * cycles * x)[:, None] ** 2 * (mouth - bowl)
        return bowl, lift, 1.0
    where = step.to or "lift"
    if where == "mouth":
        goal = mouth
    elif where == "chest":
        goal = chest
    elif where == "lift":
        base = stage.pos[held] if held is not None else chest
        goal = base + stage.toward_person(base) * 0.08 + [0.0, 0.0, 0.16]
        if held is not None:
            goal = goal + _hand_offset(stage, held)
    else:
        kind, _, n = where.partition(":")
        obj = held if held is not None else step.obj
        if kind == "over":
            j = int(n)
            centre = stage.pos[j] + [0.0, 0.0, stage.sizes[j, 2] / 2 + 0.12
                                     + stage.sizes[obj, 2] / 2]
        else:
            centre = stage.place(where, obj)
        goal = centre + _hand_offset(stage, obj)
    excursion = zero
    if step.label == "scrubbing":
        window = np.sin(np.pi * x)[:, None]
        w = 2 * np.pi * 2.0 * x * len(x) / FRAME_RATE_HZ
        excursion = window * np.stack([0.05 * np.sin(w), 0.04 * np.cos(w), 0 * w], -1)
    elif step.label == "pouring":
        w = 2 * np.pi * 0.7 * x * len(x) / FRAME_RATE_HZ
        excursion = np.sin(np.pi * x)[:, None] * np.stack(
            [0.03 * np.sin(w), 0 * w, -0.03 * np.abs(np.sin(w))], -1)
    elif step.label == "drinking":
        excursion = np.sin(np.pi * x)[:, None] * np.array([0.0, 0.0, 0.03])
    return goal, excursion, 1.0


def _arms(body: np.ndarray, dims: Dimensions, target: np.ndarray, weight: np.ndarray,
          to_room: np.ndarray, offset: np.ndarray) -> np.ndarray:
    """The standing body (body frame) leaning and reaching for the room targets; room joints."""
    out = body.copy()
    local = (target - offset) @ to_room  # room -> body frame (rows: points)
    pelvis = (body[:, J["left_hip"]] + body[:, J["right_hip"]]) / 2
    reach = 0.92 * (dims.upper_arm + dims.forearm)
    # The smallest lean (on a grid) that brings each engaged hand's target within reach.
    need = np.zeros(len(body))
    for hand, prefix in ((0, "left"), (1, "right")):
        shoulder = body[:, J[f"{prefix}_shoulder"]]
        dist = np.stack([np.linalg.norm(lean_forward(shoulder, pelvis, np.full(len(body), a))
                                        - local[hand], axis=1) for a in _LEANS], -1)
        first = np.argmax(dist <= reach, axis=1)
        first[~(dist <= reach).any(axis=1)] = len(_LEANS) - 1
        need = np.maximum(need, _LEANS[first] * weight[hand])
    kernel = np.ones(9) / 9  # a lean comes on smoothly
    lam = np.convolve(np.pad(need, 4, mode="edge"), kernel, mode="valid")
    for name in _UPPER:
        out[:, J[name]] = lean_forward(body[:, J[name]], pelvis, lam)
    for hand, (sgn, prefix) in enumerate(((1.0, "left"), (-1.0, "right"))):
        shoulder = out[:, J[f"{prefix}_shoulder"]]
        rest = body[:, J[f"{prefix}_hand"]] - body[:, J[f"{prefix}_shoulder"]] + shoulder
        w = weight[hand][:, None]
        goal = (1 - w) * rest + w * local[hand]
        elbow, hand_pos = arm_ik(shoulder, goal, dims.upper_arm, dims.forearm, sgn)
        out[:, J[f"{prefix}_elbow"]], out[:, J[f"{prefix}_hand"]] = elbow, hand_pos
    return out @ to_room.T + offset


def _object_paths(start: np.ndarray, joints: np.ndarray, grips: list[list[int]]
                  ) -> np.ndarray:
    """Each object's centre per frame (k, n, 3) from its start (k, 3): at rest there, then
    rigidly with the hand over each grip (its offset to the hand when grasped), then where the
    hand left it."""
    n = len(joints)
    paths = np.repeat(start[:, None, :], n, axis=1)
    hand_joint = (J["left_hand"], J["right_hand"])
    for obj, hand, g0, g1 in sorted(grips, key=lambda g: g[2]):
        h = joints[:, hand_joint[hand]]
        offset = paths[obj, g0] - h[g0]
        paths[obj, g0:g1 + 1] = h[g0:g1 + 1] + offset
        paths[obj, g1 + 1:] = paths[obj, g1]
    return paths
