"""Where the files of one CAD-120 video are (the Cornell activities dataset's own layout).

The dataset unpacks into one folder per subject and kind::

    <root>/Subject1_annotations/<activity>/activityLabel.txt        one line per video
                                          /labeling.txt             sub-activity segments
                                          /<id>.txt                 skeleton
                                          /<id>_obj<k>.txt          object k's boxes
                                          /<id>_globalTransform.txt camera to world
    <root>/Subject1_rgbd_images/<activity>/<id>/RGB_<f>.png, Depth_<f>.png

A video is one source (:mod:`ingest.sources`): its path is the skeleton file, and its bytes are
those of the files above that it is read from (the RGB images are not read). ``<id>`` is a
string of digits that may begin with 0 and stays a string. This module only lists files; it
imports nothing heavy, so that finding sources stays cheap.
"""

from __future__ import annotations

import re
from pathlib import Path

LABELS_FILE = "activityLabel.txt"
SEGMENTS_FILE = "labeling.txt"
_VIDEO_FILE = re.compile(r"^(?P<id>\d+)\.txt$")
# k is kept to 9 digits so that it fits object_tracks.object_number (int32).
_OBJECT_FILE = re.compile(r"^(?P<id>\d+)_obj(?P<k>\d{1,9})\.txt$")
_DEPTH_FILE = re.compile(r"^Depth_(?P<f>\d+)\.png$")
_ANNOTATIONS_FOLDER = re.compile(r"^(?P<subject>.+)_annotations$")
IMAGE_FOLDER = re.compile(r"^Subject\d+_rgbd_(images|rawtext)$")
"""The dataset's image folders: read through the videos that use them, never sources."""


def is_activity_folder(folder: Path) -> bool:
    """A CAD-120 activity folder: ``activityLabel.txt`` and at least one ``<id>.txt``."""
    return (folder / LABELS_FILE).is_file() and bool(video_files_in(folder))


def is_video_file(path: Path) -> bool:
    """A video's skeleton file, ``<id>.txt`` in an activity folder."""
    return bool(_VIDEO_FILE.match(path.name)) and (path.parent / LABELS_FILE).is_file()


def video_files_in(folder: Path) -> list[Path]:
    """The skeleton file of every video of an activity folder, sorted by name."""
    return sorted(p for p in folder.iterdir() if _VIDEO_FILE.match(p.name) and p.is_file())


def video_id(skeleton: Path) -> str:
    """The video's id, as the string its file is named by (leading zeros kept)."""
    return skeleton.stem


def object_files(skeleton: Path) -> dict[int, Path]:
    """``<id>_obj<k>.txt`` beside a skeleton file, by k."""
    found = {}
    for path in skeleton.parent.iterdir():
        match = _OBJECT_FILE.match(path.name)
        if match and match["id"] == skeleton.stem and path.is_file():
            found[int(match["k"])] = path
    return dict(sorted(found.items()))


def transform_file(skeleton: Path) -> Path:
    return skeleton.with_name(f"{skeleton.stem}_globalTransform.txt")


def dataset_root(skeleton: Path) -> Path:
    """The folder holding ``Subject<N>_annotations`` (file names are hashed relative to it)."""
    return skeleton.parent.parent.parent


def image_folder(skeleton: Path) -> Path | None:
    """``<root>/<subject>_rgbd_images/<activity>/<id>``, or None when the skeleton is not in
    a ``<subject>_annotations`` folder (then no images can be found)."""
    activity = skeleton.parent
    match = _ANNOTATIONS_FOLDER.match(activity.parent.name)
    if match is None:
        return None
    return (activity.parent.parent / f"{match['subject']}_rgbd_images" / activity.name /
            skeleton.stem)


def depth_images(skeleton: Path) -> dict[int, Path]:
    """``Depth_<f>.png`` of the video by frame number f (from 1); empty when none."""
    folder = image_folder(skeleton)
    if folder is None or not folder.is_dir():
        return {}
    found = {}
    for path in folder.iterdir():
        match = _DEPTH_FILE.match(path.name)
        if match and path.is_file():
            found[int(match["f"])] = path
    return dict(sorted(found.items()))


def video_source_files(skeleton: Path) -> list[Path]:
    """Every file one video is read from, sorted: what its hash, size and stats cover.

    The activity folder's shared ``activityLabel.txt`` and ``labeling.txt`` are among them,
    so that a corrected label re-reads the videos of that folder.
    """
    files = [skeleton, *object_files(skeleton).values(), transform_file(skeleton)]
    files += [skeleton.parent / LABELS_FILE, skeleton.parent / SEGMENTS_FILE]
    files += list(depth_images(skeleton).values())
    return sorted(p for p in files if p.is_file())
