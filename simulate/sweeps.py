"""Point-cloud sweeps: depth images of the room ray-cast from the camera at several pan-tilt angles.

Each view casts a regular grid of rays (a decimated depth image) against every box of the world,
keeps hits within the sensor's range, adds depth noise along the ray (Kinect-like, growing with
the square of the distance), a little lateral jitter and a few "flying pixels" (points pushed
2 to 40 % further along their ray, as mixed depth at edges gives). The points are returned in
the camera optical frame with a packed colour; the logs carry them with the camera frame in the
header, so they are registered through tf like the skeletons.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from simulate.geometry import CameraModel, CameraPose, ray_boxes
from simulate.world import World

SWEEP_MAX_RANGE = 4.5  # metres, as the skeleton tracker
FLYING_PIXEL_RATE = 0.003


@dataclass(frozen=True)
class Cloud:
    """One sweep view.

    Attributes
    ----------
    t : float
        Capture time, seconds after midnight.
    camera : CameraPose
        Where the camera was (ground truth; the logs give it through tf).
    xyz : ndarray of float32, shape (p, 3)
        Points in the camera optical frame, metres.
    rgb : ndarray of uint32, shape (p,)
        Colours packed as 0x00RRGGBB.
    """

    t: float
    camera: CameraPose
    xyz: np.ndarray
    rgb: np.ndarray


def cast_view(world: World, camera: CameraPose, t: float, model: CameraModel,
              rng: np.random.Generator, cols: int = 160, rows: int = 120) -> Cloud:
    """Ray-cast one depth view of the world.

    Parameters
    ----------
    world : World
    camera : CameraPose
    t : float
        Capture time, seconds after midnight.
    model : CameraModel
        Field of view and noise.
    rng : numpy Generator
    cols, rows : int
        Ray grid (the 640 x 480 depth image decimated).

    Returns
    -------
    Cloud
    """
    u = (np.arange(cols) + 0.5) / cols * 2 - 1
    v = (np.arange(rows) + 0.5) / rows * 2 - 1
    uu, vv = np.meshgrid(u * np.tan(model.h_fov / 2), v * np.tan(model.v_fov / 2))
    uu = uu + rng.normal(0, 0.15 / cols, uu.shape)  # sub-pixel jitter: no aliasing between views
    vv = vv + rng.normal(0, 0.15 / rows, vv.shape)
    rays_cam = np.stack([uu.ravel(), vv.ravel(), np.ones(uu.size)], -1)
    rays_cam /= np.linalg.norm(rays_cam, axis=1, keepdims=True)
    rays_map = rays_cam @ camera.rotation.T
    lo, hi = world.box_arrays()
    dist, box = ray_boxes(camera.origin, rays_map, lo, hi)
    depth = dist * rays_cam[:, 2]
    keep = (box >= 0) & (depth >= model.min_range) & (depth <= SWEEP_MAX_RANGE)
    rays_cam, dist, box, depth = rays_cam[keep], dist[keep], box[keep], depth[keep]
    sigma = CameraModel.depth_sigma(depth)
    dist_noisy = dist + rng.normal(0.0, 1.0, len(dist)) * sigma / rays_cam[:, 2]
    xyz = rays_cam * dist_noisy[:, None]
    xyz[:, :2] += rng.normal(0.0, 0.002, (len(xyz), 2)) * depth[:, None]
    # Flying pixels: a few points land behind their surface, as mixed-depth pixels do.
    fly = rng.random(len(xyz)) < FLYING_PIXEL_RATE
    xyz[fly] *= rng.uniform(1.02, 1.4, (int(fly.sum()), 1))
    colours = np.array([(r << 16) | (g << 8) | b for r, g, b in (x.rgb for x in world.boxes)],
                       dtype=np.uint32)
    return Cloud(t, camera, xyz.astype(np.float32), colours[box])


def pack_rgb(rgb: np.ndarray) -> np.ndarray:
    """Packed 0x00RRGGBB colours as the float32 bit pattern PCL and RViz read ("rgb" field)."""
    return np.asarray(rgb, dtype=np.uint32).view(np.float32)
