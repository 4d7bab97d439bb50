"""Vectorised serialisation of fixed-layout messages, in CDR (ROS 2) and ROS 1 wire formats.

A skeleton message with the same frame id, uuid length and joint names always has the same byte
layout, so a whole track is encoded at once: a template row built field by field (with CDR
alignment where it applies), tiled to one row per message, and the numeric fields written into
their columns with numpy. Decoding the result with the reference decoders (mcap_ros2, rosbags) is
part of the tests.

CDR here is little-endian plain CDR with the 4-byte encapsulation header ``00 01 00 00`` and
alignment of each primitive to its size, counted from the end of that header (what rmw_fastrtps
writes and mcap_ros2 reads). ROS 1 has no header, no alignment and a ``seq`` in ``Header``.
"""

from __future__ import annotations

import struct

import numpy as np

_CDR_HEADER = b"\x00\x01\x00\x00"


class Layout:
    """A message's byte layout, built field by field.

    Parameters
    ----------
    cdr : bool
        CDR (aligned, with encapsulation header) rather than ROS 1.
    """

    def __init__(self, cdr: bool) -> None:
        self.cdr = cdr
        self.buf = bytearray(_CDR_HEADER if cdr else b"")
        self.base = len(self.buf)
        self.fields: dict[str, tuple[int, np.dtype, int]] = {}

    def _align(self, size: int) -> None:
        if self.cdr:
            pad = (-(len(self.buf) - self.base)) % size
            self.buf += b"\x00" * pad

    def prim(self, fmt: str, value: float | int = 0, name: str | None = None, count: int = 1
             ) -> None:
        """Append ``count`` primitives of struct format ``fmt`` (``I``, ``i``, ``f``, ``d``, ``B``).

        A named field can later be filled column-wise with :meth:`fill`.
        """
        size = struct.calcsize("<" + fmt)
        self._align(size)
        if name is not None:
            self.fields[name] = (len(self.buf), np.dtype("<" + fmt), count)
        self.buf += struct.pack("<" + fmt * count, *([value] * count))

    def string(self, text: str, name: str | None = None) -> None:
        """Append a string of fixed content (a named one can be refilled, same length)."""
        raw = text.encode("utf-8")
        if self.cdr:
            self.prim("I", len(raw) + 1)
            if name is not None:
                self.fields[name] = (len(self.buf), np.dtype("u1"), len(raw))
            self.buf += raw + b"\x00"
        else:
            self.prim("I", len(raw))
            if name is not None:
                self.fields[name] = (len(self.buf), np.dtype("u1"), len(raw))
            self.buf += raw

    def raw(self, data: bytes) -> None:
        """Append bytes as they are (a uint8 sequence's payload)."""
        self.buf += data

    def header(self, frame_id: str, seq: bool = True) -> None:
        """``std_msgs/Header`` with fields ``seq`` (ROS 1), ``sec``, ``nanosec``."""
        if not self.cdr and seq:
            self.prim("I", 0, "seq")
        self.prim("i" if self.cdr else "I", 0, "sec")
        self.prim("I", 0, "nanosec")
        self.string(frame_id)

    def rows(self, n: int) -> np.ndarray:
        """The template repeated: ``n`` messages, shape (n, size), dtype uint8."""
        return np.tile(np.frombuffer(bytes(self.buf), dtype=np.uint8), (n, 1))

    def fill(self, rows: np.ndarray, name: str, values: np.ndarray) -> None:
        """Write a named field of every row.

        Parameters
        ----------
        rows : ndarray of uint8, shape (n, size)
        name : str
        values : ndarray of shape (n,) or (n, count)
            Numbers for a primitive field; uint8 of shape (n, length) for a string.
        """
        off, dtype, count = self.fields[name]
        vals = np.ascontiguousarray(np.asarray(values, dtype=dtype).reshape(len(rows), count))
        rows[:, off : off + count * dtype.itemsize] = vals.view(np.uint8)

    def fill_stamps(self, rows: np.ndarray, stamp_ns: np.ndarray) -> None:
        """Write header stamps from int64 nanoseconds (and ``seq`` = row number in ROS 1)."""
        stamp_ns = np.asarray(stamp_ns, dtype=np.int64)
        self.fill(rows, "sec", stamp_ns // 1_000_000_000)
        self.fill(rows, "nanosec", stamp_ns % 1_000_000_000)
        if "seq" in self.fields:
            self.fill(rows, "seq", np.arange(len(rows)))


def skeleton_layout(cdr: bool, frame_id: str, joint_names: tuple[str, ...], uuid_len: int = 32
                    ) -> Layout:
    """Layout of ``skeleton_tracker/Skeleton`` (either form; they share the wire format).

    Fields: ``sec``, ``nanosec`` (``seq``), ``uuid`` (uint8 of ``uuid_len``), ``user_id``,
    ``pose_<i>`` (7 float64: position x y z, orientation x y z w) and ``conf_<i>`` per joint.
    """
    lay = Layout(cdr)
    lay.header(frame_id)
    lay.string("0" * uuid_len, "uuid")
    lay.prim("i", 0, "user_id")
    lay.prim("I", len(joint_names))
    for i, name in enumerate(joint_names):
        lay.string(name)
        lay.prim("d", 0.0, f"pose_{i}", 7)
        lay.prim("f", 0.0, f"conf_{i}")
    return lay


def encode_skeletons(lay: Layout, stamp_ns: np.ndarray, uuid: str, user_id: int,
                     cam: np.ndarray, conf: np.ndarray) -> np.ndarray:
    """Serialise one track's skeleton messages.

    Parameters
    ----------
    lay : Layout
        From :func:`skeleton_layout`.
    stamp_ns : ndarray of int64, shape (n,)
    uuid : str
    user_id : int
    cam : ndarray of shape (n, 15, 3)
        Joint positions, camera frame, metres.
    conf : ndarray of shape (n, 15)

    Returns
    -------
    ndarray of uint8, shape (n, size)
        One serialised message per row.
    """
    n = len(stamp_ns)
    rows = lay.rows(n)
    lay.fill_stamps(rows, stamp_ns)
    lay.fill(rows, "uuid", np.tile(np.frombuffer(uuid.encode(), dtype=np.uint8), (n, 1)))
    lay.fill(rows, "user_id", np.full(n, user_id))
    pose = np.zeros((n, 7))
    pose[:, 6] = 1.0  # identity orientation: the tracker gives positions only
    for i in range(cam.shape[1]):
        pose[:, :3] = cam[:, i]
        lay.fill(rows, f"pose_{i}", pose)
        lay.fill(rows, f"conf_{i}", conf[:, i])
    return rows


def tf_layout(cdr: bool, frames: tuple[tuple[str, str], ...]) -> Layout:
    """Layout of ``tf2_msgs/TFMessage`` with fixed (parent, child) pairs.

    Fields per transform i: ``sec_<i>``, ``nanosec_<i>``, ``tf_<i>`` (7 float64: translation
    x y z, rotation x y z w).
    """
    lay = Layout(cdr)
    lay.prim("I", len(frames))
    for i, (parent, child) in enumerate(frames):
        if not cdr:
            lay.prim("I", 0)
        lay.prim("i" if cdr else "I", 0, f"sec_{i}")
        lay.prim("I", 0, f"nanosec_{i}")
        lay.string(parent)
        lay.string(child)
        lay.prim("d", 0.0, f"tf_{i}", 7)
    return lay


def encode_tf(lay: Layout, stamp_ns: np.ndarray, transforms: np.ndarray) -> np.ndarray:
    """Serialise TF messages; ``transforms`` has shape (n, k, 7), stamps shape (n,) int64 ns."""
    n = len(stamp_ns)
    rows = lay.rows(n)
    stamp_ns = np.asarray(stamp_ns, dtype=np.int64)
    for i in range(transforms.shape[1]):
        lay.fill(rows, f"sec_{i}", stamp_ns // 1_000_000_000)
        lay.fill(rows, f"nanosec_{i}", stamp_ns % 1_000_000_000)
        lay.fill(rows, f"tf_{i}", transforms[:, i])
    return rows


def pose_stamped_layout(cdr: bool, frame_id: str) -> Layout:
    """Layout of ``geometry_msgs/PoseStamped``; field ``pose`` (7 float64)."""
    lay = Layout(cdr)
    lay.header(frame_id)
    lay.prim("d", 0.0, "pose", 7)
    return lay


def joint_state_layout(cdr: bool, names: tuple[str, ...]) -> Layout:
    """Layout of ``sensor_msgs/JointState``; fields ``position``, ``velocity`` (float64 each
    joint), no effort."""
    lay = Layout(cdr)
    lay.header("")
    lay.prim("I", len(names))
    for name in names:
        lay.string(name)
    lay.prim("I", len(names))
    lay.prim("d", 0.0, "position", len(names))
    lay.prim("I", len(names))
    lay.prim("d", 0.0, "velocity", len(names))
    lay.prim("I", 0)
    return lay


def encode_rows(lay: Layout, stamp_ns: np.ndarray, **fields: np.ndarray) -> np.ndarray:
    """Serialise messages of a layout whose only varying fields are the stamp and ``fields``."""
    rows = lay.rows(len(stamp_ns))
    lay.fill_stamps(rows, stamp_ns)
    for name, values in fields.items():
        lay.fill(rows, name, values)
    return rows


def encode_point_cloud(cdr: bool, frame_id: str, stamp_ns: int, xyz: np.ndarray,
                       rgb_float: np.ndarray) -> bytes:
    """Serialise one ``sensor_msgs/PointCloud2`` with fields x, y, z, rgb (float32 each).

    Parameters
    ----------
    cdr : bool
    frame_id : str
    stamp_ns : int
    xyz : ndarray of float32, shape (p, 3)
        Points, metres, in ``frame_id``.
    rgb_float : ndarray of float32, shape (p,)
        Packed colours (:func:`simulate.sweeps.pack_rgb`).
    """
    points = np.empty((len(xyz), 4), dtype="<f4")
    points[:, :3] = xyz
    points[:, 3] = rgb_float
    data = points.tobytes()
    lay = Layout(cdr)
    lay.header(frame_id)
    lay.prim("I", 1)  # height: an unorganised cloud
    lay.prim("I", len(xyz))  # width
    lay.prim("I", 4)
    for i, name in enumerate(("x", "y", "z", "rgb")):
        lay.string(name)
        lay.prim("I", 4 * i)  # offset
        lay.prim("B", 7)  # FLOAT32
        lay.prim("I", 1)  # count
    lay.prim("B", 0)  # is_bigendian
    lay.prim("I", 16)  # point_step
    lay.prim("I", 16 * len(xyz))  # row_step
    lay.prim("I", len(data))
    lay.raw(data)
    lay.prim("B", 1)  # is_dense
    rows = lay.rows(1)
    lay.fill_stamps(rows, np.array([stamp_ns]))
    return rows[0].tobytes()


def encode_compressed_image(cdr: bool, frame_id: str, stamp_ns: int, image_format: str,
                            data: bytes) -> bytes:
    """Serialise one ``sensor_msgs/CompressedImage``.

    Parameters
    ----------
    cdr : bool
    frame_id : str
    stamp_ns : int
    image_format : str
        What ``data`` is, as image_transport names it (``jpeg``).
    data : bytes
        The compressed image.
    """
    lay = Layout(cdr)
    lay.header(frame_id)
    lay.string(image_format)
    lay.prim("I", len(data))
    lay.raw(data)
    rows = lay.rows(1)
    lay.fill_stamps(rows, np.array([stamp_ns]))
    return rows[0].tobytes()


def camera_info_layout(cdr: bool, frame_id: str, width: int, height: int) -> Layout:
    """Layout of ``sensor_msgs/CameraInfo`` (plumb_bob, no distortion, no binning, full ROI);
    fields ``k`` (9), ``r`` (9) and ``p`` (12), float64, row-major."""
    lay = Layout(cdr)
    lay.header(frame_id)
    lay.prim("I", height)
    lay.prim("I", width)
    lay.string("plumb_bob")
    lay.prim("I", 5)  # d: five distortion coefficients, all zero
    lay.prim("d", 0.0, count=5)
    lay.prim("d", 0.0, "k", 9)
    lay.prim("d", 0.0, "r", 9)
    lay.prim("d", 0.0, "p", 12)
    lay.prim("I", 0, count=2)  # binning x, y: none
    lay.prim("I", 0, count=4)  # roi: x and y offset, height, width (0: the full image)
    lay.prim("B", 0)  # roi.do_rectify
    return lay
