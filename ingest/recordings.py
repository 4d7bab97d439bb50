"""Which recording a source belongs to, from the names real recorders give split files.

A recorder that splits a long recording by size or duration names the pieces after the
recording with a running index:

- ``ros2 bag record`` writes one folder per recording, ``<name>/<name>_<index>.mcap`` (or
  ``.db3``) with one ``metadata.yaml``: the folder is one source, and so one recording;
- ``rosbag record --split`` writes ``<prefix>_<YYYY-MM-DD-HH-MM-SS>_<index>.bag``;
- MCAP recorders that write loose files use ``<name>_<index>.mcap`` the same way.

The pieces share what was published once at the start (``/tf_static``, latched) and a track
or a tf time series runs on from one piece into the next, so the transform stage reads them
together. The key is the folder's name and the file's stem without its trailing ``_<index>``:
it survives the files being moved into another inbox, and two robots' recordings that happen
to share a name stay apart when their folders differ. A file with no index is a recording of
its own.
"""

from __future__ import annotations

import re
from pathlib import Path

_INDEX = re.compile(r"^(?P<name>.+)_(?P<index>\d+)$")


def split_name(path: Path) -> tuple[str, int | None]:
    """(recording name, index) of one file's stem; index None when it has none.

    >>> split_name(Path("robot_1_2026-12-07-07-40-13_3.mcap"))
    ('robot_1_2026-12-07-07-40-13', 3)
    >>> split_name(Path("robot_1_2026-12-07.mcap"))
    ('robot_1_2026-12-07', None)
    """
    stem = path.stem
    match = _INDEX.match(stem)
    if match is None:
        return stem, None
    return match["name"], int(match["index"])


def recording_key(path: Path, is_folder: bool) -> str:
    """The recording a source belongs to: ``<folder name>/<recording name>``.

    Parameters
    ----------
    path : Path
        The source: a file, or a rosbag2 (or Leeds) folder.
    is_folder : bool
        True for a folder source, which is a whole recording by itself.
    """
    if is_folder:
        return f"{path.parent.name}/{path.name}"
    name, _ = split_name(path)
    return f"{path.parent.name}/{name}"
