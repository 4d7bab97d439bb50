"""A 15-joint kinematic body: walking gait, leaning, and two-link arms reaching targets.

Everything is computed for all frame times of a person at once (arrays of shape (n, ...)).
The body frame has x forward, y left, z up, origin on the floor under the pelvis; the plan's
positions and headings place it in the map.

Segment lengths follow standard anthropometric ratios of body height H (Winter, *Biomechanics
and motor control of human movement*): pelvis at 0.52 H, shoulders 0.81 H and 0.22 H apart,
upper arm 0.17 H, forearm to the wrist 0.17 H, thigh and shank 0.245 H each; each person gets a
few per cent of individual variation on top.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ingest.msgs.definitions import JOINT_NAMES
from simulate.planner import HandEvent, Plan

J = {name: i for i, name in enumerate(JOINT_NAMES)}


@dataclass(frozen=True)
class Dimensions:
    """A person's segment lengths, metres."""

    pelvis: float
    hip_half: float
    torso: float
    neck: float
    head: float
    shoulder_z: float
    shoulder_half: float
    upper_arm: float
    forearm: float
    thigh: float
    shank: float

    @classmethod
    def draw(cls, height: float, rng: np.random.Generator) -> Dimensions:
        """Anthropometric dimensions for a body ``height`` metres tall, with some variation."""
        v = rng.normal(1.0, 0.03, 4)
        return cls(
            pelvis=0.52 * height,
            hip_half=0.058 * height * v[0],
            torso=0.12 * height,
            neck=0.30 * height,
            head=0.40 * height,
            shoulder_z=0.29 * height,
            shoulder_half=0.11 * height * v[1],
            upper_arm=0.17 * height * v[2],
            forearm=0.17 * height * v[2],
            thigh=0.245 * height * v[3],
            shank=0.245 * height * v[3],
        )


def _min_jerk(x: np.ndarray) -> np.ndarray:
    """Minimum-jerk ramp 0 -> 1 on [0, 1] (reaching movements follow it closely)."""
    x = np.clip(x, 0.0, 1.0)
    return x**3 * (10 - 15 * x + 6 * x**2)


def _event_weight(t: np.ndarray, ev: HandEvent) -> np.ndarray:
    ramp = min(0.7, (ev.t1 - ev.t0) / 3)
    return np.minimum(_min_jerk((t - ev.t0) / ramp), _min_jerk((ev.t1 - t) / ramp))


def _event_target(t: np.ndarray, ev: HandEvent) -> np.ndarray:
    frac = np.clip((t - ev.t0) / max(ev.t1 - ev.t0, 1e-6), 0.0, 1.0)[:, None]
    w = 2 * np.pi * ev.frequency * (t - ev.t0)
    # Different phases per axis make scrubbing circular rather than a straight line.
    osc = np.stack([np.sin(w), np.cos(w), np.sin(2 * w)], -1)
    return ev.p0 + (ev.p1 - ev.p0) * frac + ev.amplitude * osc


def trajectory(plan: Plan, t: np.ndarray) -> tuple[np.ndarray, ...]:
    """Floor position (n, 2), heading (n,), walking distance (n,) and speed (n,)."""
    kt = np.maximum.accumulate(np.asarray(plan.knot_t, dtype=float))
    kxy = np.asarray(plan.knot_xy)
    xy = np.stack([np.interp(t, kt, kxy[:, 0]), np.interp(t, kt, kxy[:, 1])], -1)
    ht = np.maximum.accumulate(np.asarray(plan.head_t, dtype=float))
    heading = np.interp(t, ht, np.asarray(plan.head_a))
    seg = np.r_[0.0, np.cumsum(np.hypot(*np.diff(kxy, axis=0).T))]
    dist = np.interp(t, kt, seg)
    dt = np.diff(kt)
    seg_speed = np.divide(np.diff(seg), dt, out=np.zeros_like(dt), where=dt > 1e-9)
    idx = np.clip(np.searchsorted(kt, t, side="right") - 1, 0, len(seg_speed) - 1)
    speed = seg_speed[idx] if len(seg_speed) else np.zeros_like(t)
    return xy, heading, dist, speed


def _to_body(points: np.ndarray, xy: np.ndarray, heading: np.ndarray) -> np.ndarray:
    """Map points (n, 3) into each frame's body frame (n, 3)."""
    d = points - np.c_[xy, np.zeros(len(xy))]
    c, s = np.cos(heading), np.sin(heading)
    return np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1], d[:, 2]], -1)


def arm_ik(shoulder: np.ndarray, hand: np.ndarray, l1: float, l2: float, side: float
            ) -> tuple[np.ndarray, np.ndarray]:
    """Elbow and (reach-clamped) hand of a two-link arm, body frame, shapes (n, 3)."""
    d = hand - shoulder
    dist = np.linalg.norm(d, axis=1, keepdims=True)
    reach = 0.98 * (l1 + l2)
    dist_c = np.clip(dist, 0.05, reach)
    u = d / np.maximum(dist, 1e-9)
    hand = shoulder + u * dist_c
    a = (l1**2 - l2**2 + dist_c**2) / (2 * dist_c)
    b = np.sqrt(np.maximum(l1**2 - a**2, 0.0))
    pole = np.array([-0.3, 0.6 * side, -1.0])  # elbows point down, out and a little back
    n = pole - np.sum(pole * u, axis=1, keepdims=True) * u
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-9)
    return shoulder + a * u + b * n, hand


def lean_forward(p: np.ndarray, pelvis: np.ndarray, lam: np.ndarray) -> np.ndarray:
    """Tilt points forward about the pelvis by ``lam`` radians (shapes (n, 3), (n, 3), (n,))."""
    r = p - pelvis
    c, s = np.cos(lam), np.sin(lam)
    return pelvis + np.stack([c * r[:, 0] + s * r[:, 2], r[:, 1], c * r[:, 2] - s * r[:, 0]], -1)


def pose_sequence(plan: Plan, dims: Dimensions, t: np.ndarray, sway_phase: float = 0.0
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Joint positions of a person at the given times, in the map frame.

    Parameters
    ----------
    plan : Plan
        The visit.
    dims : Dimensions
        The person's body.
    t : ndarray of shape (n,)
        Times, seconds after midnight, inside the visit.
    sway_phase : float
        Phase of the idle postural sway, radians (per person).

    Returns
    -------
    joints : ndarray of shape (n, 15, 3)
        Map coordinates, metres, joints in ``JOINT_NAMES`` order.
    heading : ndarray of shape (n,)
        Direction the body faces, radians.
    """
    n = len(t)
    xy, heading, dist, speed = trajectory(plan, t)
    g = np.clip(speed / 1.1, 0.0, 1.0)  # gait amplitude
    phi = 2 * np.pi * dist / (0.8 * plan.height)  # one stride per 0.8 H walked
    out = np.zeros((n, 15, 3))
    zero = np.zeros(n)

    bob = 0.015 * g * (1 - np.cos(2 * phi)) / 2
    pelvis = np.stack([zero, zero, dims.pelvis - bob], -1)
    sway = 0.015 * (1 - g) * np.sin(2 * np.pi * 0.2 * t + sway_phase)

    # Legs: thigh swing, knee flexing in the swing phase.
    for side, prefix, leg_phase in ((1.0, "left", phi), (-1.0, "right", phi + np.pi)):
        hip = pelvis + np.stack([zero, side * dims.hip_half + sway, zero], -1)
        theta = 0.38 * g * np.sin(leg_phase)
        kappa = 0.05 + 0.6 * g * np.maximum(0.0, np.cos(leg_phase))
        knee = hip + dims.thigh * np.stack([np.sin(theta), zero, -np.cos(theta)], -1)
        foot = knee + dims.shank * np.stack([np.sin(theta - kappa), zero,
                                             -np.cos(theta - kappa)], -1)
        out[:, J[f"{prefix}_hip"]], out[:, J[f"{prefix}_knee"]] = hip, knee
        out[:, J[f"{prefix}_foot"]] = foot

    # Hand targets (body frame) and weights, the strongest event per hand winning.
    weights = np.zeros((2, n))
    targets = np.zeros((2, n, 3))
    neck_rest = pelvis + np.array([0.0, 0.0, dims.neck])  # chest-relative targets hang off it
    for ev in plan.events:
        sel = (t > ev.t0) & (t < ev.t1)
        if not sel.any():
            continue
        w = _event_weight(t[sel], ev)
        tgt = _event_target(t[sel], ev)
        tgt = neck_rest[sel] + tgt if ev.body else _to_body(tgt, xy[sel], heading[sel])
        better = w > weights[ev.hand, sel]
        idx = np.flatnonzero(sel)[better]
        weights[ev.hand, idx] = w[better]
        targets[ev.hand, idx] = tgt[better]

    # Lean forward for low or far targets (bins, the floor, the back of the fridge).
    horiz = np.hypot(targets[..., 0], targets[..., 1])
    need = (np.clip((1.15 - targets[..., 2]) / 0.9, 0.0, 1.0) * 0.9
            + np.clip((horiz - 0.45) / 0.5, 0.0, 1.0) * 0.3)
    lam = np.max(weights * need, axis=0) + 0.03

    upper = {
        "torso": pelvis + np.stack([zero, sway, zero + dims.torso], -1),
        "neck": pelvis + np.stack([zero, 1.3 * sway, zero + dims.neck], -1),
        "head": pelvis + np.stack([zero + 0.02, 1.4 * sway, zero + dims.head], -1),
        "left_shoulder": pelvis + np.stack([zero, dims.shoulder_half + sway,
                                            zero + dims.shoulder_z], -1),
        "right_shoulder": pelvis + np.stack([zero, -dims.shoulder_half + sway,
                                             zero + dims.shoulder_z], -1),
    }
    for name, p in upper.items():
        out[:, J[name]] = lean_forward(p, pelvis, lam)

    # Arms: a swinging rest pose blended towards the targets, then two-link IK.
    for hand, (side, prefix, leg_phase) in enumerate(((1.0, "left", phi + np.pi),
                                                      (-1.0, "right", phi))):
        shoulder = out[:, J[f"{prefix}_shoulder"]]
        alpha = 0.35 * g * np.sin(leg_phase)
        beta = 0.25 + 0.25 * g
        elbow_rest = shoulder + dims.upper_arm * np.stack(
            [np.sin(alpha), zero + 0.05 * side, -np.cos(alpha)], -1)
        hand_rest = elbow_rest + dims.forearm * np.stack(
            [np.sin(alpha + beta), zero + 0.05 * side, -np.cos(alpha + beta)], -1)
        w = weights[hand][:, None]
        goal = (1 - w) * hand_rest + w * targets[hand]
        elbow, hand_pos = arm_ik(shoulder, goal, dims.upper_arm, dims.forearm, side)
        out[:, J[f"{prefix}_elbow"]], out[:, J[f"{prefix}_hand"]] = elbow, hand_pos

    # Body frame -> map frame.
    c, s = np.cos(heading)[:, None], np.sin(heading)[:, None]
    bx, by = out[..., 0].copy(), out[..., 1].copy()
    out[..., 0] = c * bx - s * by + xy[:, :1]
    out[..., 1] = s * bx + c * by + xy[:, 1:]
    return out, heading
