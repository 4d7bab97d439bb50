"""Which videos a simulated CAD-120 set has: its subjects, their videos and the videos' ids.

As in the dataset, four subjects (``Subject1``, ``3``, ``4``, ``5``) each do every activity a few
times. Each subject recorded on one day; a video's id is its start time ``MMDDhhmmss`` (2011),
ten digits that may begin with 0, the subject's videos following one another in a shuffled order
with a pause of a minute or more between them. Subjects differ in height, handedness, pace,
where they stand at the table and how regular they are, each drawn from the seed.
"""

from __future__ import annotations

import datetime as dt
from dataclasses import dataclass

import numpy as np

from simulate.cad120_motion import Subject
from simulate.cad120_script import ACTIVITIES

SUBJECTS = ("Subject1", "Subject3", "Subject4", "Subject5")
#: The day each subject was recorded (2011); most ids then begin with 0.
RECORDING_DAYS = {"Subject1": dt.date(2011, 5, 10), "Subject3": dt.date(2011, 6, 14),
                  "Subject4": dt.date(2011, 7, 12), "Subject5": dt.date(2011, 11, 30)}
_FIRST_VIDEO = dt.time(10, 0, 0)
_STREAM_SUBJECTS, _STREAM_ORDER, _STREAM_VIDEO = 1, 2, 3


def stream(seed: int, *key: int) -> np.random.Generator:
    """The random stream of a part of the set (independent of every other part)."""
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=key))


@dataclass(frozen=True)
class PlannedVideo:
    """One video to simulate: its id, subject, activity and repetition, and its random stream."""

    video: str
    subject: Subject
    activity: str
    repetition: int
    key: tuple[int, ...]


def draw_subjects(seed: int) -> list[Subject]:
    """The four subjects; one of them at least is left-handed, as people are."""
    rng = stream(seed, _STREAM_SUBJECTS)
    left = int(rng.integers(len(SUBJECTS)))
    out = []
    for i, name in enumerate(SUBJECTS):
        out.append(Subject(name=name, height=float(np.clip(rng.normal(1.72, 0.08), 1.55, 1.92)),
                           right_handed=i != left, speed=float(rng.uniform(0.65, 1.5)),
                           stand_x=float(rng.uniform(-0.3, 0.3)),
                           noise=float(rng.uniform(0.12, 0.3))))
    return out


def plan_videos(seed: int, videos_per_activity: int, subjects: tuple[str, ...] = SUBJECTS,
                activities: tuple[str, ...] = ACTIVITIES) -> list[PlannedVideo]:
    """Every video of the set, in id order within each subject.

    The ids' times assume each video lasts at most a minute (simulated ones last seconds), so
    that consecutive ids never overlap.
    """
    by_name = {s.name: s for s in draw_subjects(seed)}
    planned = []
    for s_index, name in enumerate(SUBJECTS):
        if name not in subjects:
            continue
        rng = stream(seed, _STREAM_ORDER, s_index)
        jobs = [(a, r) for a in activities for r in range(videos_per_activity)]
        order = rng.permutation(len(jobs))
        clock = dt.datetime.combine(RECORDING_DAYS[name], _FIRST_VIDEO)
        for j in order.tolist():
            activity, repetition = jobs[j]
            planned.append(PlannedVideo(
                video=clock.strftime("%m%d%H%M%S"), subject=by_name[name], activity=activity,
                repetition=repetition,
                key=(_STREAM_VIDEO, s_index, ACTIVITIES.index(activity), repetition)))
            clock += dt.timedelta(seconds=60 + int(rng.integers(20, 240)))
    return planned
