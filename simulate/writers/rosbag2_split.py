"""A split rosbag2 recording: one folder, several sqlite3 storage files, one ``metadata.yaml``.

``ros2 bag record --max-bag-duration/--max-bag-size`` writes ``<recording>/<recording>_<i>.db3``
and a single ``metadata.yaml`` whose ``relative_file_paths`` and ``files`` list every storage
file (path, starting_time, duration, message_count). Each storage file is written here by
rosbags' own rosbag2 writer (the same sqlite3 storage as the daily layout) in a staging folder
and moved into the recording folder when it is closed; :func:`write_metadata` then merges the
per-file metadata rosbags wrote into the recording's one file, field for field in rosbags'
format (version 9).
"""

from __future__ import annotations

import shutil
from pathlib import Path

import yaml
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability
from rosbags.interfaces import QosTime as _T
from rosbags.rosbag2 import Writer as Writer2

from ingest.msgs.definitions import ros2_typestore
from simulate.streams import TF_STATIC_TOPIC

STAGING = ".staging"
_INFO = "rosbag2_bagfile_information"

#: What a latched publisher (/tf_static) offers: keep last 1, reliable, transient local.
LATCHED_QOS = Qos(QosHistory.KEEP_LAST, 1, QosReliability.RELIABLE, QosDurability.TRANSIENT_LOCAL,
                  _T(0, 0), _T(0, 0), QosLiveliness.AUTOMATIC, _T(0, 0), False)


class Rosbag2File:
    """One storage file ``<folder>/<stem>.db3`` of a split rosbag2 recording.

    Parameters
    ----------
    path : Path
        ``<recording folder>/<recording>_<index>.db3``, the file to end up with.
    metadata : dict of str to str
        Stored as the file's ``custom_data``.
    """

    suffix = ".db3"

    def __init__(self, path: Path, metadata: dict[str, str]) -> None:
        self.path = path
        # rosbags names the storage file after its folder: stage it in a folder of that name.
        self._stage = path.parent / STAGING / path.stem
        self._stage.parent.mkdir(parents=True, exist_ok=True)
        self._store = ros2_typestore()
        self._writer = Writer2(self._stage, version=Writer2.VERSION_LATEST)
        for key, value in metadata.items():
            self._writer.set_custom_data(key, value)
        self._writer.open()
        self.metadata: dict | None = None

    def channel(self, topic: str, msgtype: str) -> object:
        """Add a connection (latched QoS on /tf_static); returns it."""
        qos = [LATCHED_QOS] if topic == TF_STATIC_TOPIC else []
        return self._writer.add_connection(topic, msgtype, typestore=self._store,
                                           offered_qos_profiles=qos)

    def write(self, channel: object, log_ns: int, sequence: int, data: bytes) -> None:
        """Write one message (rosbag2 keeps no sequence number)."""
        del sequence
        self._writer.write(channel, log_ns, data)  # type: ignore[arg-type]

    def close(self) -> None:
        """Close the storage, move it into the recording folder, keep its metadata."""
        self._writer.close()
        meta = yaml.safe_load((self._stage / "metadata.yaml").read_text(encoding="utf-8"))
        self.metadata = meta[_INFO]
        (self._stage / f"{self.path.stem}.db3").replace(self.path)
        shutil.rmtree(self._stage)
        if not any(self._stage.parent.iterdir()):
            self._stage.parent.rmdir()


def write_metadata(folder: Path, infos: list[dict]) -> Path:
    """Write the recording's ``metadata.yaml`` listing every storage file.

    Parameters
    ----------
    folder : Path
        The recording folder.
    infos : list of dict
        The ``rosbag2_bagfile_information`` of its storage files (:attr:`Rosbag2File.metadata`),
        in order.

    Returns
    -------
    Path
        The metadata file.
    """
    first = infos[0]
    start = min(i["starting_time"]["nanoseconds_since_epoch"] for i in infos)
    stop = max(i["starting_time"]["nanoseconds_since_epoch"] + i["duration"]["nanoseconds"]
               for i in infos)
    topics: dict[tuple[str, str], dict] = {}
    for info in infos:
        for t in info["topics_with_message_count"]:
            key = (t["topic_metadata"]["name"], t["topic_metadata"]["type"])
            if key in topics:
                topics[key]["message_count"] += t["message_count"]
            else:
                topics[key] = {"topic_metadata": t["topic_metadata"],
                               "message_count": t["message_count"]}
    merged = {
        **first,
        "relative_file_paths": [p for i in infos for p in i["relative_file_paths"]],
        "duration": {"nanoseconds": stop - start},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": sum(i["message_count"] for i in infos),
        "topics_with_message_count": list(topics.values()),
        "files": [e for i in infos for e in i["files"]],
    }
    path = folder / "metadata.yaml"
    path.write_text(yaml.safe_dump({_INFO: merged}, default_flow_style=False, sort_keys=False),
                    encoding="utf-8")
    return path
