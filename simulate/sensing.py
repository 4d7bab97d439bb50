"""What the robot's skeleton tracker reports: visibility, tracking, noise and its known failures.

An OpenNI-like tracker on an Xtion-like camera (:class:`simulate.geometry.CameraModel`):

- a joint is seen when it is in the frustum and depth range and no furniture, object or other
  person is in the way; unseen joints are reported with confidence 0 (and a poor guess of a
  position), hands hidden behind the person's own body with confidence 0.5;
- a person is tracked while the torso and most joints are seen; the track starts a few frames
  after the person appears, survives short drop-outs (about 1 s), and is otherwise lost, also at
  random now and then; a person seen again gets a new uuid;
- positions get depth-dependent noise that is correlated in time (the tracker smooths) and rare
  outliers (:mod:`simulate.tracker_noise`), and left/right swaps while a person faces away (the
  tracker assumes a frontal person);
- hands touching objects snap onto them, large objects merge into the body, joints at the image
  edge freeze (:mod:`simulate.tracker_faults`).

Each failure is one source of :class:`simulate.difficulty.Difficulty` and can be turned off.

Only frames the logger keeps are simulated (every ``log_every``-th frame of the 30 Hz camera).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from simulate import difficulty as knobs
from simulate import tracker_faults, tracker_noise
from simulate.body import J
from simulate.difficulty import Difficulty
from simulate.geometry import CameraModel, CameraPose, segment_hits_boxes
from simulate.tracker_noise import draw_jitter


def _mirror(name: str) -> str:
    if name.startswith("left_"):
        return "right_" + name[5:]
    if name.startswith("right_"):
        return "left_" + name[6:]
    return name


#: Joint index -> index of its left/right mirror (itself for head, neck, torso).
_SWAP = np.array([J[_mirror(name)] for name in J])
_HANDS_ARMS = np.array([J["left_hand"], J["right_hand"], J["left_elbow"], J["right_elbow"]])

DETECT_FRAMES = 3  # logged frames a person must be seen before a track starts
MIN_TRACK_FRAMES = 10  # the logger drops shorter tracks (people glimpsed in passing)
DROPOUT_S = 4.0  # a track survives this long unseen (OpenNI keeps a lost user a while)
RANDOM_LOSS_S = 900.0  # mean tracked time between spontaneous track losses
SWAP_PROB = 0.85  # chance a facing-away stretch is reported mirrored


@dataclass
class PersonFrames:
    """A person's simulated body at logged frames.

    Attributes
    ----------
    person_id : int
    frame : ndarray of int, shape (n,)
        Logged-frame indices (frame m is at ``m * log_period`` seconds after midnight).
    joints : ndarray of shape (n, 15, 3)
        True map positions, metres.
    heading : ndarray of shape (n,)
        Direction the person faces, radians.
    """

    person_id: int
    frame: np.ndarray
    joints: np.ndarray
    heading: np.ndarray


@dataclass
class Track:
    """One tracked observation: what the skeleton topic carries for one uuid.

    Attributes
    ----------
    uuid : str
        32 hex digits.
    user_id : int
        The tracker's small user number.
    person_id : int
        Ground truth: who it is.
    session : int
        Index of the robot's session (waypoint visit) it happened in.
    frame : ndarray of int, shape (n,)
        Logged-frame indices.
    cam : ndarray of shape (n, 15, 3)
        Reported joint positions, camera optical frame, metres.
    conf : ndarray of float32, shape (n, 15)
        Reported confidences (0, 0.5 or 1).
    truth : ndarray of shape (n, 15, 3)
        True map positions of the joints as reported (after any left/right swap), metres.
    snapped : ndarray of bool, shape (n, 15)
        Joints reported on a key object they touched (``hand_snap``).
    swapped : ndarray of bool, shape (n,)
        Frames reported left/right mirrored (``left_right_swap``).
    """

    uuid: str
    user_id: int
    person_id: int
    session: int
    frame: np.ndarray
    cam: np.ndarray
    conf: np.ndarray
    truth: np.ndarray
    snapped: np.ndarray = field(default_factory=lambda: np.zeros((0, 15), dtype=bool))
    swapped: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))


def _person_occlusion(cam_xyz: np.ndarray, joints: np.ndarray, others: list[np.ndarray]
                      ) -> np.ndarray:
    """Joints hidden behind other people, modelled as vertical cylinders (r 0.2 m).

    Parameters
    ----------
    cam_xyz : ndarray of shape (3,)
        Camera origin, map frame.
    joints : ndarray of shape (n, 15, 3)
        The person's joints, map frame.
    others : list of ndarray of shape (n, 15, 3)
        Other people at the same frames (NaN where absent).
    """
    hidden = np.zeros(joints.shape[:2], dtype=bool)
    d = joints[..., :2] - cam_xyz[:2]
    dd = np.maximum(np.sum(d * d, axis=-1), 1e-9)
    for other in others:
        axis = other[:, None, 2, :2]  # torso
        top = other[:, None, 0, 2] + 0.12
        s = np.sum((axis - cam_xyz[:2]) * d, axis=-1) / dd
        closest = cam_xyz[:2] + np.clip(s, 0, 1)[..., None] * d
        dist = np.linalg.norm(closest - axis, axis=-1)
        z = cam_xyz[2] + s * (joints[..., 2] - cam_xyz[2])
        with np.errstate(invalid="ignore"):
            hidden |= (dist < 0.2) & (s > 0) & (s < 0.95) & (z < top) & (z > 0)
    return hidden


def _self_occlusion(cam_xyz: np.ndarray, joints: np.ndarray) -> np.ndarray:
    """Hands and elbows hidden behind the person's own trunk, shape (n, 4)."""
    trunk = joints[:, None, J["torso"], :2]
    arm = joints[:, _HANDS_ARMS, :2]
    d = arm - cam_xyz[:2]
    s = np.sum((trunk - cam_xyz[:2]) * d, axis=-1) / np.maximum(np.sum(d * d, axis=-1), 1e-9)
    closest = cam_xyz[:2] + np.clip(s, 0, 1)[..., None] * d
    return (np.linalg.norm(closest - trunk, axis=-1) < 0.14) & (s > 0) & (s < 0.97)


def sense_session(
    people: list[PersonFrames],
    camera: CameraPose,
    frames: tuple[int, int],
    model: CameraModel,
    occluders: tuple[np.ndarray, np.ndarray],
    log_period: float,
    session: int,
    rng: np.random.Generator,
    next_user_id: int,
    difficulty: Difficulty | None = None,
    key_boxes: tuple[np.ndarray, np.ndarray] | None = None,
) -> list[Track]:
    """The tracks of one observation session.

    Parameters
    ----------
    people : list of PersonFrames
        Everyone in the room on that day.
    camera : CameraPose
        The (static) camera during the session.
    frames : tuple of (int, int)
        Logged frames ``[first, stop)`` of the session.
    model : CameraModel
    occluders : tuple of ndarray of shape (b, 3)
        Corners of boxes that hide people.
    log_period : float
        Seconds between logged frames.
    session : int
        Session index, stored in the tracks.
    rng : numpy Generator
    next_user_id : int
        The tracker's next user number.
    difficulty : Difficulty, optional
        The tracker's failures to simulate (default: all).
    key_boxes : tuple of ndarray of shape (k, 3), optional
        Corners of the key objects' boxes, for hand snapping and object merging.

    Returns
    -------
    list of Track
    """
    difficulty = difficulty or Difficulty()
    faults = _Faults(difficulty, key_boxes, log_period)
    f0, f1 = frames
    present = [p for p in people if p.frame[0] < f1 and p.frame[-1] >= f0]
    if not present:
        return []
    lo_f = max(f0, min(int(p.frame[0]) for p in present))
    hi_f = min(f1, max(int(p.frame[-1]) for p in present) + 1)
    span = hi_f - lo_f
    # Everyone's joints on a common frame axis, NaN where absent (for person occlusion).
    grid = np.full((len(present), span, 15, 3), np.nan)
    for i, p in enumerate(present):
        sel = (p.frame >= lo_f) & (p.frame < hi_f)
        grid[i, p.frame[sel] - lo_f] = p.joints[sel]
    origin = camera.origin
    tracks: list[Track] = []
    for i, p in enumerate(present):
        sel = (p.frame >= lo_f) & (p.frame < hi_f)
        fr = p.frame[sel]
        joints = p.joints[sel]
        cam = camera.to_camera(joints)
        seen = model.in_view(cam)
        # Only joints in the frustum can be hidden: cast rays for those alone.
        flat = seen.reshape(-1)
        flat[flat] = ~segment_hits_boxes(origin, joints.reshape(-1, 3)[flat], *occluders)
        others = [grid[k, fr - lo_f] for k in range(len(present)) if k != i]
        seen &= ~_person_occlusion(origin, joints, others)
        selfocc = _self_occlusion(origin, joints)
        needed = knobs.TRACKED_JOINTS[difficulty.partial_views]
        detectable = seen[:, J["torso"]] & (seen.sum(axis=1) >= needed)
        heading = p.heading[sel]
        for a, b in _track_spans(detectable, log_period, rng):
            tracks.append(_report(p.person_id, session, fr[a:b], joints[a:b], cam[a:b],
                                  seen[a:b], selfocc[a:b], heading[a:b], camera, model, rng,
                                  next_user_id + len(tracks), faults))
    return tracks


def _track_spans(detectable: np.ndarray, log_period: float, rng: np.random.Generator
                 ) -> list[tuple[int, int]]:
    """Frame spans [a, b) the tracker keeps a person, from a per-frame detectability mask."""
    gap = max(1, round(DROPOUT_S / log_period))
    spans: list[tuple[int, int]] = []
    runs = [r for r in tracker_faults.true_runs(detectable) if r[1] - r[0] >= 1]
    # Merge runs separated by short drop-outs.
    merged: list[list[int]] = []
    for a, b in runs:
        if merged and a - merged[-1][1] <= gap:
            merged[-1][1] = b
        else:
            merged.append([a, b])
    p_loss = log_period / RANDOM_LOSS_S
    for a, b in merged:
        a += DETECT_FRAMES
        while b - a >= MIN_TRACK_FRAMES:
            loss = rng.geometric(p_loss)
            if a + loss >= b:
                spans.append((a, b))
                break
            if loss >= MIN_TRACK_FRAMES:
                spans.append((a, a + loss))
            a += loss + int(rng.integers(4, 12))  # re-detection takes 1 to 3 s
    return spans


@dataclass(frozen=True)
class _Faults:
    difficulty: Difficulty
    key_boxes: tuple[np.ndarray, np.ndarray] | None
    log_period: float


def _report(person_id: int, session: int, frame: np.ndarray, joints: np.ndarray, cam: np.ndarray,
            seen: np.ndarray, selfocc: np.ndarray, heading: np.ndarray, camera: CameraPose,
            model: CameraModel, rng: np.random.Generator, user_id: int, faults: _Faults
            ) -> Track:
    """Noise, outliers, swaps, the tracker's failures and confidences for one track."""
    on = faults.difficulty
    # The track's own generator for its failures, so turning one off leaves the others' draws.
    fault_rng = np.random.default_rng(rng.integers(2**63))
    conf = np.where(seen, 1.0, 0.0).astype(np.float32)
    arm_conf = conf[:, _HANDS_ARMS]
    arm_conf[selfocc & seen[:, _HANDS_ARMS]] = 0.5
    conf[:, _HANDS_ARMS] = arm_conf
    # Drawn whether or not jitter is on, so that turning it off leaves the other draws alone.
    jitter = draw_jitter(cam[..., 2], conf, tracker_noise.REFERENCE_CORRELATION, rng)
    out = cam.copy()
    snapped = np.zeros(conf.shape, dtype=bool)
    if faults.key_boxes is not None and on.hand_snap:
        out = tracker_faults.snap_hands(out, joints, camera, faults.key_boxes,
                                        faults.log_period, fault_rng)
        snapped = np.any(out != cam, axis=-1)
    if faults.key_boxes is not None and on.object_merge:
        out = tracker_faults.merge_objects(out, joints, camera, faults.key_boxes, fault_rng)
    if on.jitter:
        out = jitter.apply(out)
    if on.edge_loss:
        lost = tracker_faults.edge_lost(cam, model)
        out = tracker_faults.freeze_lost(out, lost)
        conf[lost] = 0.0
    truth = joints.copy()
    # Facing away: the direction faced points away from the camera.
    to_cam = np.arctan2(camera.y - joints[:, J["torso"], 1], camera.x - joints[:, J["torso"], 0])
    away = np.cos(heading - to_cam) < -0.35
    swapped = np.zeros(len(frame), dtype=bool)
    for a, b in tracker_faults.true_runs(away):
        if rng.random() < SWAP_PROB and on.left_right_swap:
            out[a:b] = out[a:b][:, _SWAP]
            conf[a:b] = conf[a:b][:, _SWAP]
            truth[a:b] = truth[a:b][:, _SWAP]
            snapped[a:b] = snapped[a:b][:, _SWAP]  # flags stay with the joint they are about
            swapped[a:b] = True
    uuid = rng.bytes(16).hex()
    return Track(uuid, int(user_id % 15 + 1), person_id, session, frame, out, conf, truth,
                 snapped, swapped)
