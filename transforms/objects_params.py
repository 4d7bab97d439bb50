"""Parameters of the key-object learner (:mod:`transforms.objects`, ``objects_evidence``).

They live apart from the point-cloud code so that reading a configuration does not load Open3D.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from transforms.errors import InvalidParameterError


@dataclass(frozen=True)
class SegmentationParams:
    """Parameters of fusion, plane removal and clustering (metres, points).

    Attributes
    ----------
    voxel_size_m : float
        Edge of the downsampling voxel grid.
    plane_distance_m : float
        RANSAC inlier distance to a plane.
    plane_band_m : float
        Points this close to a removed patch's plane and touching the patch go with it (the
        noise shell of the surface); at or under ``plane_distance_m``, only the inliers go.
    plane_iterations : int
        RANSAC iterations per plane.
    plane_sample_points : int
        RANSAC proposes each plane from at most this many points (a strided subsample); the
        inliers are then taken from the whole cloud.
    max_planes : int
        Most RANSAC planes searched.
    plane_min_area_m2 : float
        A connected planar patch of at least this area is removed, whatever its orientation
        (walls, floor, ceiling, counter fronts).
    support_min_area_m2 : float
        A connected *horizontal* patch of at least this area is removed (counter and table
        tops): a key object stands on a support surface, it is not one.
    horizontal_tolerance : float
        A plane is horizontal when ``|normal_z| >= 1 - horizontal_tolerance``.
    plane_normal_min_cos : float
        A plane's patches hold only points whose surface normal (from their neighbours within
        three voxels) is this close to the plane's, as a cosine.
    cluster_eps_m : float
        DBSCAN neighbourhood radius (also the connectivity of planar patches).
    cluster_min_points : int
        DBSCAN core-point count.
    candidate_min_points : int
        Clusters with fewer points are noise.
    candidate_max_extent_m : float
        Clusters longer than this along any axis are structure, not objects.
    candidate_min_width_m : float
        Clusters whose box is narrower than this along two axes are edges or lines (the noise
        left along the edge of a removed counter), not objects.
    seed : int
        Seed of Open3D's random generator (RANSAC).
    """

    voxel_size_m: float = 0.02
    plane_distance_m: float = 0.02
    plane_band_m: float = 0.04
    plane_iterations: int = 500
    plane_sample_points: int = 20000
    max_planes: int = 40
    plane_min_area_m2: float = 1.8
    support_min_area_m2: float = 0.25
    horizontal_tolerance: float = 0.05
    plane_normal_min_cos: float = 0.8
    cluster_eps_m: float = 0.05
    cluster_min_points: int = 8
    candidate_min_points: int = 20
    candidate_max_extent_m: float = 2.0
    candidate_min_width_m: float = 0.08
    seed: int = 0

    def __post_init__(self) -> None:
        positive = ("voxel_size_m", "plane_distance_m", "plane_band_m", "plane_min_area_m2",
                    "support_min_area_m2", "cluster_eps_m", "candidate_max_extent_m",
                    "candidate_min_width_m")
        for name in positive:
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise InvalidParameterError(name, value, "a positive number")
        for name in ("plane_iterations", "plane_sample_points", "cluster_min_points",
                     "candidate_min_points"):
            if getattr(self, name) < 1:
                raise InvalidParameterError(name, getattr(self, name), "an integer >= 1")
        if self.max_planes < 0:
            raise InvalidParameterError("max_planes", self.max_planes, "an integer >= 0")
        if not 0 <= self.plane_normal_min_cos <= 1:
            raise InvalidParameterError("plane_normal_min_cos", self.plane_normal_min_cos,
                                        "a number in [0, 1]")
        if not 0 <= self.horizontal_tolerance < 1:
            raise InvalidParameterError("horizontal_tolerance", self.horizontal_tolerance,
                                        "a number in [0, 1)")
        if self.plane_sample_points < 3:
            raise InvalidParameterError("plane_sample_points", self.plane_sample_points,
                                        "an integer >= 3")



@dataclass(frozen=True)
class EvidenceParams:
    """Parameters of the interaction evidence and of the id matching.

    Attributes
    ----------
    reach_m : float
        A hand this close to a candidate's box (metres) is within reach of it.
    slow_speed_m_s : float
        A hand slower than this (metres per second) has stopped to interact.
    min_support : int
        Hand samples, accumulated over nights, that make a candidate a learned key object.
    match_radius_m : float
        Tonight's candidate keeps the id of last night's within this distance (metres).
    max_gap_s : float
        Consecutive samples further apart than this (seconds) give no speed.
    """

    reach_m: float = 0.15
    slow_speed_m_s: float = 0.1
    min_support: int = 10
    match_radius_m: float = 0.2
    max_gap_s: float = 2.0

    def __post_init__(self) -> None:
        for name in ("reach_m", "slow_speed_m_s", "match_radius_m", "max_gap_s"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise InvalidParameterError(name, value, "a positive number")
        if self.min_support < 1:
            raise InvalidParameterError("min_support", self.min_support, "an integer >= 1")
