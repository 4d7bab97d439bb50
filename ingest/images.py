"""The pixels of a log's camera images, and the cameras' intrinsics, read back from the source.

Bronze ``images`` keeps references only (DESIGN §4); what needs pixels (``awh refine``,
``awh pose train``) reads them from the logged file with this module. Both ROS image types are
read: ``sensor_msgs/CompressedImage`` (JPEG or PNG, decoded with OpenCV) and ``sensor_msgs/Image``
(rgb8, bgr8, rgba8, bgra8, mono8 and mono16). ``sensor_msgs/CameraInfo`` gives each camera frame
its intrinsics; a camera's first one is taken, as its intrinsics do not change in a recording.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from ingest.convert import field, stamp_ns
from ingest.decode import Decoders, NoDefinitionError
from ingest.errors import DamagedSourceError, IngestError
from ingest.log_readers import open_log
from ingest.reader import MessageBatch
from ingest.sources import Source, SourceFormat

COMPRESSED = "sensor_msgs/msg/CompressedImage"
RAW = "sensor_msgs/msg/Image"
CAMERA_INFO = "sensor_msgs/msg/CameraInfo"
IMAGE_TYPES = frozenset({COMPRESSED, RAW})


class ImageDecodeError(IngestError):
    """An image message whose pixels cannot be read (an unknown encoding, corrupt data)."""


@dataclass(frozen=True)
class CameraInfo:
    """A camera's intrinsics, from its ``sensor_msgs/CameraInfo``.

    Attributes
    ----------
    frame_id : str
        Its optical frame (without a leading slash).
    width, height : int
        Image size, pixels.
    k : ndarray of shape (3, 3)
        Intrinsic matrix (ROS's convention: the centre of pixel (0, 0) at (0, 0)).
    d : ndarray of shape (m,)
        Distortion coefficients (m = 0: none).
    distortion_model : str
        ``plumb_bob``, ``rational_polynomial``, ``equidistant`` or empty.
    """

    frame_id: str
    width: int
    height: int
    k: np.ndarray
    d: np.ndarray
    distortion_model: str


@dataclass(frozen=True)
class LoggedImage:
    """One image message, not yet decoded.

    Attributes
    ----------
    topic : str
    log_time_ns, stamp_ns : int
        Log time and header stamp, nanoseconds since the epoch.
    frame_id : str
    msgtype : str
        :data:`COMPRESSED` or :data:`RAW`.
    message : object
        The decoded message (its ``data`` holds the pixels).
    """

    topic: str
    log_time_ns: int
    stamp_ns: int
    frame_id: str
    msgtype: str
    message: object

    def rgb(self) -> np.ndarray:
        """The pixels, uint8 RGB of shape (h, w, 3); :class:`ImageDecodeError` if unreadable."""
        return decode_rgb(self.msgtype, self.message, f"{self.topic} at {self.log_time_ns}")


def _source(path: Path, format: str) -> Source:
    return Source(path, SourceFormat(format))


def _batches(path: Path, format: str, types: frozenset[str]) -> Iterator[MessageBatch]:
    for batch in open_log(_source(path, format)).batches():
        if batch.connection.msgtype in types:
            yield batch


class ImageStream:
    """The image messages of one source, read as a stream, and its cameras' intrinsics so far.

    Iterating yields each wanted image in file order, undecoded, so that a day of images is
    never held at once; :attr:`cameras` fills as the stream passes each camera's first
    ``sensor_msgs/CameraInfo`` (logged beside its images, so it is there by the images after
    the first few). A source damaged part-way (a file cut short by a copy or a crash) yields
    the images before the damage and ends, with :attr:`damage` saying what it is.

    Parameters
    ----------
    path : Path
        The source (``raw_files.path``).
    format : str
        ``raw_files.format``: ``mcap``, ``rosbag1`` or ``rosbag2``.
    wanted : dict of str to set of int, optional
        Per topic, the log times to keep (all of every image topic when None): the messages of
        other times are skipped before they are decoded.
    """

    def __init__(self, path: Path, format: str,
                 wanted: dict[str, set[int]] | None = None) -> None:
        self.path, self.format, self.wanted = path, format, wanted
        self.cameras: dict[str, CameraInfo] = {}
        self.damage = ""

    def __iter__(self) -> Iterator[LoggedImage]:
        try:
            yield from self._images()
        except DamagedSourceError as err:  # as ingest does: what came before the damage stands
            self.damage = err.reason

    def _images(self) -> Iterator[LoggedImage]:
        decoders = Decoders()
        for batch in _batches(self.path, self.format, IMAGE_TYPES | {CAMERA_INFO}):
            conn = batch.connection
            try:
                decode = decoders.for_connection(conn)
            except NoDefinitionError:
                continue
            if conn.msgtype == CAMERA_INFO:  # the first of a camera is enough
                if len(batch.log_times):
                    info = _camera_info(decode(_payload(batch, 0)))
                    self.cameras.setdefault(info.frame_id, info)
                continue
            keep = self.wanted.get(conn.topic, set()) if self.wanted is not None else None
            for i, log_time in enumerate(batch.log_times.tolist()):
                if keep is not None and log_time not in keep:
                    continue
                message = decode(_payload(batch, i))
                header = field(message, "header")
                yield LoggedImage(
                    conn.topic, log_time, stamp_ns(header),
                    str(field(header, "frame_id", default="")).lstrip("/"), conn.msgtype,
                    message)


def read_images(path: Path, format: str, wanted: dict[str, set[int]] | None = None
                ) -> tuple[list[LoggedImage], dict[str, CameraInfo]]:
    """The image messages of one source, and the intrinsics of its cameras.

    Parameters
    ----------
    path, format, wanted
        As :class:`ImageStream`'s.

    Returns
    -------
    images : list of LoggedImage
        In file order.
    cameras : dict of str to CameraInfo
        By frame id.
    """
    stream = ImageStream(path, format, wanted)
    images = list(stream)
    return images, stream.cameras


def _payload(batch: MessageBatch, i: int) -> bytes:
    start = int(batch.starts[i])
    return batch.data[start:start + int(batch.lengths[i])].tobytes()


def _camera_info(message: object) -> CameraInfo:
    frame_id = str(field(field(message, "header"), "frame_id", default="")).lstrip("/")
    k = np.asarray(field(message, "k", "K"), dtype=np.float64).reshape(3, 3)
    d = np.asarray(field(message, "d", "D", default=[]), dtype=np.float64).reshape(-1)
    return CameraInfo(frame_id, int(field(message, "width")), int(field(message, "height")), k,
                      d, str(field(message, "distortion_model", default="")))


#: Raw encodings read: channels, and the OpenCV conversion to RGB.
_RAW_CHANNELS = {"rgb8": (3, None), "bgr8": (3, cv2.COLOR_BGR2RGB),
                 "rgba8": (4, cv2.COLOR_RGBA2RGB), "bgra8": (4, cv2.COLOR_BGRA2RGB),
                 "mono8": (1, cv2.COLOR_GRAY2RGB), "mono16": (1, cv2.COLOR_GRAY2RGB)}


def decode_rgb(msgtype: str, message: object, where: str) -> np.ndarray:
    """An image message's pixels as uint8 RGB of shape (h, w, 3).

    Parameters
    ----------
    msgtype : str
        :data:`COMPRESSED` or :data:`RAW`.
    message : object
        The decoded message.
    where : str
        Named in the error (topic and time).
    """
    data = np.asarray(field(message, "data", default=b""), dtype=np.uint8).reshape(-1)
    if msgtype == COMPRESSED:
        image = cv2.imdecode(data, cv2.IMREAD_COLOR) if data.size else None
        if image is None:
            fmt = field(message, "format", default="")
            raise ImageDecodeError(f"{where}: the {fmt or 'compressed'} image cannot be decoded")
        return cv2.cvtColor(image, cv2.COLOR_BGR2RGB)
    encoding = str(field(message, "encoding", default=""))
    if encoding not in _RAW_CHANNELS:
        raise ImageDecodeError(f"{where}: image encoding {encoding!r} is not read; "
                               f"known: {', '.join(_RAW_CHANNELS)}")
    channels, conversion = _RAW_CHANNELS[encoding]
    height, width = int(field(message, "height")), int(field(message, "width"))
    step = int(field(message, "step", default=0))
    depth = 2 if encoding == "mono16" else 1
    if step < width * channels * depth or data.size < step * height:
        raise ImageDecodeError(f"{where}: {data.size} bytes do not hold a {width}x{height} "
                               f"{encoding} image (step {step})")
    rows = data[:step * height].reshape(height, step)[:, :width * channels * depth]
    if depth == 2:
        big = bool(field(message, "is_bigendian", default=0))
        pixels = rows.copy().view(">u2" if big else "<u2").reshape(height, width)
        pixels = (pixels >> 8).astype(np.uint8)
    else:
        pixels = np.ascontiguousarray(rows).reshape(height, width, channels)
    if conversion is None:
        return pixels
    return cv2.cvtColor(pixels, conversion)
