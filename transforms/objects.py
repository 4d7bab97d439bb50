"""Learning the key-object map: fused sweeps into candidate objects (DESIGN §7, the paper §3.3).

The robot's sweeps, registered in the map frame, are fused and downsampled on a voxel grid; the
large planes (floor, walls, ceiling, counter and table tops) are removed by repeated RANSAC; the
rest is clustered by DBSCAN into *candidate objects*, each described by its centroid, its
axis-aligned box and its point count. :mod:`transforms.objects_evidence` then keeps the
candidates that people's hands reach and stop at.

Plane removal works on connected patches, not on whole infinite planes: RANSAC proposes a plane,
its inliers are split into connected patches, and only the *large* patches are removed (a
horizontal patch of at least ``support_min_area_m2``, any patch of at least
``plane_min_area_m2``). The small patches of the same plane (an object's front that happens to
be coplanar with others) are kept in the cloud and set aside from later plane searches. Areas
are estimated from point counts on the voxel grid (``points * voxel_size**2``).

Open3D does the point-cloud work (voxel fusion, normals, DBSCAN) except the plane RANSAC: Open3D's
``segment_plane`` spreads its iterations over threads and keeps whichever best model a thread
reports first, so even seeded it can return another plane when the machine is busy (Open3D issue
#7270; seen here as a test that compared two runs in one process). :func:`_ransac_plane` is the
same algorithm in numpy, seeded and in a fixed order, on a fixed, strided subsample: a given
input gives the same planes. Candidates are sorted by centroid, so their order does not depend
on DBSCAN's label order.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import open3d as o3d
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from transforms.errors import ShapeError, TransformError
from transforms.objects_params import SegmentationParams


class CloudError(TransformError):
    """A point cloud that cannot be used: empty, or without the spread of a real scene.

    Parameters
    ----------
    cloud : str
        Which cloud (the caller's name for it, e.g. ``"file_id/cloud_id"``).
    problem : str
        What is wrong with it.
    """

    def __init__(self, cloud: str, problem: str) -> None:
        self.cloud = cloud
        self.problem = problem
        super().__init__(f"point cloud {cloud!r}: {problem}; it is skipped")


@dataclass(frozen=True)
class Candidates:
    """Candidate objects, sorted by centroid (x, then y, then z).

    Attributes
    ----------
    centroid : ndarray of float64, shape (k, 3)
        Mean of the cluster's points, map frame, metres.
    box_min, box_max : ndarray of float64, shape (k, 3)
        The axis-aligned bounding box, metres.
    n_points : ndarray of int64, shape (k,)
        Points of the cluster after downsampling.
    """

    centroid: NDArray[np.float64]
    box_min: NDArray[np.float64]
    box_max: NDArray[np.float64]
    n_points: NDArray[np.int64]

    def __len__(self) -> int:
        return len(self.centroid)

    @property
    def extent(self) -> NDArray[np.float64]:
        """Box size along x, y, z, metres, shape (k, 3)."""
        return self.box_max - self.box_min

    @staticmethod
    def empty() -> Candidates:
        z = np.zeros((0, 3))
        return Candidates(z, z.copy(), z.copy(), np.zeros(0, np.int64))


@dataclass(frozen=True)
class Planes:
    """The planes plane removal found, in the order found.

    Attributes
    ----------
    model : ndarray of float64, shape (p, 4)
        ``a, b, c, d`` with ``a x + b y + c z + d = 0`` and a unit normal.
    removed : ndarray of int64, shape (p,)
        Points removed as part of the plane's large patches.
    """

    model: NDArray[np.float64]
    removed: NDArray[np.int64]


@dataclass(frozen=True)
class Segmentation:
    """What :func:`segment_candidates` found, with the counts of each step."""

    candidates: Candidates
    planes: Planes
    fused_points: int
    downsampled_points: int
    object_points: int
    points: NDArray[np.float64]
    """The points of the candidates, shape (q, 3), metres."""
    member: NDArray[np.int64]
    """The candidate of each of ``points``, shape (q,)."""


def _as_points(points: object, name: str) -> NDArray[np.float64]:
    array = np.asarray(points, dtype=np.float64)
    if array.ndim != 2 or array.shape[1] != 3:
        raise ShapeError(name, array.shape, "(n, 3)")
    return array


def check_cloud(points: NDArray[np.floating], cloud: str, min_points: int = 10,
                min_spread_m: float = 0.05) -> NDArray[np.float64]:
    """The finite points of one cloud, or :class:`CloudError` if it is empty or degenerate.

    Parameters
    ----------
    points : ndarray of shape (n, 3), metres
    cloud : str
        The cloud's name, for the error.
    min_points : int
        Fewer finite points than this is an empty cloud.
    min_spread_m : float
        A cloud whose points span less than this along two of the three axes (a point, a line)
        is degenerate.

    Returns
    -------
    ndarray of float64, shape (m, 3)
        The finite points.
    """
    array = _as_points(points, "points")
    finite = array[np.isfinite(array).all(axis=1)]
    if len(finite) < min_points:
        raise CloudError(cloud, f"{len(finite)} finite points (of {len(array)}), "
                         f"fewer than {min_points}")
    spread = np.ptp(finite, axis=0)
    if np.sort(spread)[1] < min_spread_m:
        span = tuple(round(float(v), 3) for v in spread)
        raise CloudError(cloud, f"degenerate: its points span only {span!r} m along x, y, z")
    return finite


def _cloud(points: NDArray[np.float64]) -> o3d.geometry.PointCloud:
    return o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))


def fuse_clouds(clouds: Sequence[NDArray[np.floating]], voxel_size_m: float
                ) -> NDArray[np.float64]:
    """Fuse registered clouds and downsample them on a voxel grid.

    Parameters
    ----------
    clouds : sequence of ndarray of shape (n_i, 3)
        Points in one frame (the map), metres; checked with :func:`check_cloud` beforehand.
    voxel_size_m : float
        Voxel edge, metres; each occupied voxel becomes the mean of its points.

    Returns
    -------
    ndarray of float64, shape (m, 3), sorted lexicographically (x, y, z)
    """
    if not clouds:
        return np.zeros((0, 3))
    merged = np.concatenate([_as_points(c, "clouds[i]") for c in clouds])
    down = np.asarray(_cloud(merged).voxel_down_sample(voxel_size_m).points)
    return down[np.lexsort(down.T[::-1])]


def _dbscan(points: NDArray[np.float64], eps: float, min_points: int) -> NDArray[np.int64]:
    if len(points) == 0:
        return np.zeros(0, np.int64)
    return np.asarray(_cloud(points).cluster_dbscan(eps, min_points), dtype=np.int64)


def _normals(points: NDArray[np.float64], radius_m: float) -> NDArray[np.float64]:
    """Unit surface normals from the neighbours within ``radius_m`` (zeros where too few)."""
    if len(points) < 3:
        return np.zeros_like(points)
    cloud = _cloud(points)
    cloud.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=radius_m, max_nn=30))
    return np.asarray(cloud.normals)


def _patches(points: NDArray[np.float64], index: NDArray[np.int64], eps_m: float,
             min_points: float) -> NDArray[np.int64]:
    """The points of ``index`` in connected patches of at least ``min_points`` points."""
    labels = _dbscan(points[index], eps_m, 3)
    sizes = np.bincount(labels[labels >= 0]) if (labels >= 0).any() else np.zeros(0)
    return index[np.isin(labels, np.flatnonzero(sizes >= min_points))]


def _thicken(points: NDArray[np.float64], pool: NDArray[np.int64], patch: NDArray[np.int64],
             model: NDArray[np.float64], p: SegmentationParams) -> NDArray[np.int64]:
    """The patch and the points of ``pool`` within the band of its plane that touch it.

    Depth noise leaves a thin shell of a removed surface just outside the RANSAC distance; it
    would bridge the objects that stand on a counter. The band takes it with the patch.
    """
    band = pool[np.abs(points[pool] @ model[:3] + model[3]) <= p.plane_band_m]
    band = np.setdiff1d(band, patch, assume_unique=True)
    if not len(band):
        return patch
    distance, _ = cKDTree(points[patch]).query(points[band], k=1,
                                               distance_upper_bound=p.cluster_eps_m)
    return np.union1d(patch, band[np.isfinite(distance)])


def remove_planes(points: NDArray[np.float64], params: SegmentationParams
                  ) -> tuple[NDArray[np.bool_], Planes]:
    """Remove the large planar patches by repeated RANSAC.

    Parameters
    ----------
    points : ndarray of shape (n, 3), metres, downsampled on the voxel grid
    params : SegmentationParams

    Returns
    -------
    keep : ndarray of bool, shape (n,)
        True for the points that are not part of a large plane.
    planes : Planes
    """
    points = _as_points(points, "points")
    p = params
    cell = p.voxel_size_m ** 2
    keep = np.ones(len(points), bool)
    searchable = np.ones(len(points), bool)
    models, removed = [], []
    smallest = min(p.plane_min_area_m2, p.support_min_area_m2) / cell
    normals = _normals(points, 3 * p.voxel_size_m)
    rng = np.random.default_rng(p.seed)
    for _ in range(p.max_planes):
        pool = np.flatnonzero(searchable)
        if len(pool) < max(3, smallest):
            break
        sample = pool[:: max(1, len(pool) // p.plane_sample_points)]
        model = _ransac_plane(points[sample], p.plane_distance_m, p.plane_iterations, rng)
        inliers = pool[np.abs(points[pool] @ model[:3] + model[3]) <= p.plane_distance_m]
        if len(inliers) < smallest:
            break
        horizontal = abs(model[2]) >= 1 - p.horizontal_tolerance
        limit = (p.support_min_area_m2 if horizontal else p.plane_min_area_m2) / cell
        gone = np.zeros(0, np.int64)
        if len(inliers) >= limit:  # else no patch of this plane can be large
            # A patch is made of points that face the plane's way: the strip where a counter
            # top's plane cuts through the fridge beside it is not part of the counter top.
            facing = inliers[np.abs(normals[inliers] @ model[:3]) >= p.plane_normal_min_cos]
            patch = _patches(points, facing, p.cluster_eps_m, limit)
            if len(patch) and p.plane_band_m > p.plane_distance_m:
                patch = _thicken(points, pool, patch, model, p)
            gone = patch
        keep[gone] = False
        searchable[inliers] = False
        models.append(model)
        removed.append(len(gone))
    planes = Planes(np.array(models).reshape(-1, 4), np.array(removed, np.int64))
    return keep, planes


def _ransac_plane(points: NDArray[np.float64], distance_m: float, iterations: int,
                  rng: np.random.Generator) -> NDArray[np.float64]:
    """The plane through most of ``points`` (RANSAC), refitted to its inliers.

    Parameters
    ----------
    points : ndarray of shape (n, 3), metres
    distance_m : float
        A point within this distance of a plane is its inlier.
    iterations : int
        Planes through 3 random points tried; the first with the most inliers wins.
    rng : numpy Generator

    Returns
    -------
    ndarray of shape (4,), float64
        (a, b, c, d) with a unit normal: a x + b y + c z + d = 0.
    """
    triples = points[rng.integers(0, len(points), size=(iterations, 3))]
    normals = np.cross(triples[:, 1] - triples[:, 0], triples[:, 2] - triples[:, 0])
    length = np.linalg.norm(normals, axis=1)
    usable = length > 1e-12  # three collinear points span no plane
    normals = normals[usable] / length[usable, None]
    offsets = -np.einsum("ij,ij->i", normals, triples[usable, 0])
    counts = np.zeros(len(normals), np.int64)
    step = max(1, (1 << 22) // max(1, len(points)))  # distance blocks of about 32 MB
    for start in range(0, len(normals), step):
        block = slice(start, start + step)
        distances = np.abs(points @ normals[block].T + offsets[block])
        counts[block] = (distances <= distance_m).sum(axis=0)
    if not len(counts):
        return np.full(4, np.nan)  # no plane: nothing is its inlier
    best = int(np.argmax(counts))
    inliers = points[np.abs(points @ normals[best] + offsets[best]) <= distance_m]
    # The least-squares plane of the inliers (as Open3D refits): through their centroid, normal
    # along the direction of least spread.
    centroid = inliers.mean(axis=0)
    normal = np.linalg.svd(inliers - centroid, full_matrices=False)[2][-1]
    return np.append(normal, -normal @ centroid)


def cluster_candidates(points: NDArray[np.float64], params: SegmentationParams
                       ) -> tuple[Candidates, NDArray[np.int64]]:
    """DBSCAN the points left after plane removal into candidate objects.

    Parameters
    ----------
    points : ndarray of shape (n, 3), metres
    params : SegmentationParams
        Uses ``cluster_eps_m``, ``cluster_min_points`` and the ``candidate_*`` limits.

    Returns
    -------
    candidates : Candidates
        Sorted by centroid.
    member : ndarray of int64, shape (n,)
        The candidate of each point, -1 for noise and rejected clusters.
    """
    points = _as_points(points, "points")
    labels = _dbscan(points, params.cluster_eps_m, params.cluster_min_points)
    member = np.full(len(points), -1, np.int64)
    if len(labels) == 0 or labels.max() < 0:
        return Candidates.empty(), member
    order = np.argsort(labels, kind="stable")
    labels_sorted = labels[order]
    starts = np.searchsorted(labels_sorted, np.arange(labels.max() + 1))
    stops = np.searchsorted(labels_sorted, np.arange(labels.max() + 1), side="right")
    rows = []
    for start, stop in zip(starts, stops, strict=True):
        members = points[order[start:stop]]
        if len(members) < params.candidate_min_points:
            continue
        lo, hi = members.min(axis=0), members.max(axis=0)
        size = np.sort(hi - lo)
        if size[2] > params.candidate_max_extent_m or size[1] < params.candidate_min_width_m:
            continue
        rows.append((members.mean(axis=0), lo, hi, len(members), order[start:stop]))
    if not rows:
        return Candidates.empty(), member
    centroid = np.array([r[0] for r in rows])
    rank = np.lexsort(np.round(centroid, 6).T[::-1])
    for k, row in enumerate(rank):
        member[rows[row][4]] = k
    candidates = Candidates(centroid[rank], np.array([r[1] for r in rows])[rank],
                            np.array([r[2] for r in rows])[rank],
                            np.array([r[3] for r in rows], np.int64)[rank])
    return candidates, member


def segment_candidates(clouds: Sequence[NDArray[np.floating]], params: SegmentationParams
                       ) -> Segmentation:
    """Fuse registered clouds, remove the large planes and cluster the rest.

    Parameters
    ----------
    clouds : sequence of ndarray of shape (n_i, 3)
        Registered clouds, map frame, metres, each checked with :func:`check_cloud`.
    params : SegmentationParams

    Returns
    -------
    Segmentation
    """
    fused = sum(len(c) for c in clouds)
    down = fuse_clouds(clouds, params.voxel_size_m)
    keep, planes = remove_planes(down, params)
    rest = down[keep]
    candidates, member = cluster_candidates(rest, params)
    kept = member >= 0
    return Segmentation(candidates, planes, fused, len(down), len(rest), rest[kept],
                        member[kept])
