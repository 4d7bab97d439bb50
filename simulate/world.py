"""The simulated environment: a university kitchen / common area, its objects and the robot's views.

The room is 7 m x 5 m (map x east, y north, z up; origin at the south-west inner corner) with
walls 2.6 m high, a kitchen counter along the north wall, a double door in the east wall and a
single door in the south wall. The 12 key objects of DESIGN §7 stand where they would in a real
office kitchen; some are close together as in the source paper (the microwave 0.3 m from the
water cooler; the paper-towel dispenser above a waste bin). Furniture and clutter (a table with
chairs, a sofa, a copier body, a cabinet, a plant, a coat stand, boxes) are *not* key objects but
show up in the sweeps like them, so a key-object learner must tell them apart.

Every solid is an axis-aligned box: enough for ray casting the sweeps, for occlusion, and for
people's paths.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cache

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

ROOM_X = 7.0
ROOM_Y = 5.0
WALL_HEIGHT = 2.6
WALL_THICKNESS = 0.1


@dataclass(frozen=True)
class Box:
    """A solid axis-aligned box.

    Parameters
    ----------
    name : str
        What it is, e.g. ``fridge`` or ``wall_north``.
    lo, hi : tuple of 3 float
        Opposite corners in the map frame, metres.
    kind : str
        ``structure`` (walls, floor, ceiling), ``furniture`` (counters, tables), ``key`` (part
        of a key object) or ``clutter``.
    rgb : tuple of 3 int
        Colour for the sweeps, 0..255.
    """

    name: str
    lo: tuple[float, float, float]
    hi: tuple[float, float, float]
    kind: str
    rgb: tuple[int, int, int] = (180, 180, 180)


@dataclass(frozen=True)
class KeyObject:
    """A key object people interact with.

    Parameters
    ----------
    name : str
        One of the 12 names of DESIGN §7 (snake_case).
    location : tuple of 3 float
        Where a person marking the map would put it: the centre of its visible bulk, metres.
    interaction : tuple of 3 float
        Where hands go when using it, metres (within about 0.35 m of ``location``).
    stand : tuple of 2 float
        Where a user stands (x, y), metres; they face ``interaction``.
    extent : tuple of 3 float
        Size of the object along x, y, z, metres.
    """

    name: str
    location: tuple[float, float, float]
    interaction: tuple[float, float, float]
    stand: tuple[float, float]
    extent: tuple[float, float, float]


@dataclass(frozen=True)
class Waypoint:
    """An observation waypoint of a robot: where it parks and where its camera looks.

    Parameters
    ----------
    name : str
        Topological node name, e.g. ``WayPoint1``.
    x, y, yaw : float
        Robot pose (metres, radians).
    pan, tilt : float
        Pan-tilt angles while observing, radians (a positive tilt looks down).
    share : float
        Relative share of the day the robot spends here.
    """

    name: str
    x: float
    y: float
    yaw: float
    pan: float
    tilt: float
    share: float


@dataclass(frozen=True, eq=False)  # compared and hashed by identity (used as a cache key)
class World:
    """The whole static environment.

    Attributes
    ----------
    boxes : tuple of Box
        Every solid, walls included.
    key_objects : dict of str to KeyObject
        The 12 key objects by name.
    places : dict of str to tuple of 3 float
        Other places people go to: doors, the table, the notice board, the plant.
    entrances : dict of str to tuple of (outside, inside) points
        Where people come in and leave, (x, y) metres.
    waypoints : tuple of Waypoint
        Candidate observation waypoints; a robot uses the first ``n`` (3 to 6).
    nav_nodes : ndarray of shape (n, 2)
        Points of the walking graph, metres.
    """

    boxes: tuple[Box, ...]
    key_objects: dict[str, KeyObject]
    places: dict[str, tuple[float, float, float]]
    entrances: dict[str, tuple[tuple[float, float], tuple[float, float]]]
    waypoints: tuple[Waypoint, ...]
    nav_nodes: np.ndarray = field(repr=False)

    def box_arrays(self, kinds: tuple[str, ...] | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Box corners as arrays, shape (b, 3) each, optionally only some kinds."""
        sel = [b for b in self.boxes if kinds is None or b.kind in kinds]
        lo = np.array([b.lo for b in sel], dtype=float).reshape(-1, 3)
        hi = np.array([b.hi for b in sel], dtype=float).reshape(-1, 3)
        return lo, hi

    def path(self, start: tuple[float, float], goal: tuple[float, float]) -> np.ndarray:
        """A collision-free walking path between two floor points.

        Parameters
        ----------
        start, goal : tuple of 2 float
            Floor points (x, y), metres.

        Returns
        -------
        ndarray of shape (k, 2)
            Corner points from ``start`` to ``goal`` inclusive.
        """
        nodes = np.vstack([self.nav_nodes, start, goal])
        n = len(nodes)
        lo, hi = _obstacles(self)
        i, j = np.triu_indices(n, 1)
        free = ~_segments_hit(nodes[i], nodes[j], lo, hi)
        w = np.linalg.norm(nodes[i] - nodes[j], axis=1)
        graph = csr_matrix((w[free], (i[free], j[free])), shape=(n, n))
        _, pred = dijkstra(graph, directed=False, indices=n - 2, return_predecessors=True)
        route = [n - 1]
        while route[-1] != n - 2 and pred[route[-1]] >= 0:
            route.append(int(pred[route[-1]]))
        if route[-1] != n - 2:  # unreachable: walk straight (never happens in the default room)
            return np.array([start, goal], dtype=float)
        return nodes[route[::-1]]


def _obstacles(world: World) -> tuple[np.ndarray, np.ndarray]:
    """Floor footprints of everything people cannot walk through, inflated by a body radius."""
    sel = [b for b in world.boxes if b.kind != "structure" and b.lo[2] < 1.0]
    lo = np.array([b.lo[:2] for b in sel]) - 0.22
    hi = np.array([b.hi[:2] for b in sel]) + 0.22
    return lo, hi


def _segments_hit(a: np.ndarray, b: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Whether 2D segments a-b (shape (n, 2)) cross any of the rectangles lo-hi (shape (r, 2))."""
    d = (b - a)[:, None, :]
    with np.errstate(divide="ignore", invalid="ignore"):
        t0 = (lo[None] - a[:, None]) / d
        t1 = (hi[None] - a[:, None]) / d
    tmin = np.where(np.isnan(t0), -np.inf, np.minimum(t0, t1))
    tmax = np.where(np.isnan(t1), np.inf, np.maximum(t0, t1))
    # A zero component outside the slab never hits; inside the slab it never restricts.
    zero = d == 0
    outside = zero & ((a[:, None] < lo[None]) | (a[:, None] > hi[None]))
    tmin = np.where(zero, -np.inf, tmin)
    tmax = np.where(zero, np.inf, tmax)
    enter = np.maximum(tmin.max(axis=2), 0.0)
    leave = np.minimum(tmax.min(axis=2), 1.0)
    hit = (enter < leave) & ~outside.any(axis=2)
    return hit.any(axis=1)


def _walls() -> list[Box]:
    t, h = WALL_THICKNESS, WALL_HEIGHT
    beige = (214, 204, 180)
    return [
        Box("floor", (-t, -t, -0.05), (ROOM_X + t, ROOM_Y + t, 0.0), "structure", (120, 110, 100)),
        Box("ceiling", (-t, -t, h), (ROOM_X + t, ROOM_Y + t, h + 0.05), "structure",
            (240, 240, 240)),
        Box("wall_north", (-t, ROOM_Y, 0.0), (ROOM_X + t, ROOM_Y + t, h), "structure", beige),
        Box("wall_west", (-t, -t, 0.0), (0.0, ROOM_Y + t, h), "structure", beige),
        # South wall with the single door (x 1.0 to 1.9) as a gap with a lintel above.
        Box("wall_south_a", (-t, -t, 0.0), (1.0, 0.0, h), "structure", beige),
        Box("wall_south_b", (1.9, -t, 0.0), (ROOM_X + t, 0.0, h), "structure", beige),
        Box("lintel_south", (1.0, -t, 2.1), (1.9, 0.0, h), "structure", beige),
        # East wall with the double door (y 2.0 to 3.6); the closed leaves sit in the gap.
        Box("wall_east_a", (ROOM_X, -t, 0.0), (ROOM_X + t, 2.0, h), "structure", beige),
        Box("wall_east_b", (ROOM_X, 3.6, 0.0), (ROOM_X + t, ROOM_Y + t, h), "structure", beige),
        Box("lintel_east", (ROOM_X, 2.0, 2.1), (ROOM_X + t, 3.6, h), "structure", beige),
        Box("double_door", (ROOM_X + 0.03, 2.0, 0.0), (ROOM_X + 0.07, 3.6, 2.1), "structure",
            (150, 110, 70)),
    ]


def _furniture_and_clutter() -> list[Box]:
    wood, grey, blue = (160, 120, 80), (90, 90, 95), (40, 60, 140)
    return [
        Box("counter", (0.72, 4.4, 0.0), (3.3, ROOM_Y, 0.9), "furniture", (230, 230, 225)),
        Box("table", (3.2, 1.8, 0.72), (4.4, 2.7, 0.76), "furniture", wood),
        Box("table_leg_1", (3.25, 1.85, 0.0), (3.31, 1.91, 0.72), "furniture", wood),
        Box("table_leg_2", (4.29, 1.85, 0.0), (4.35, 1.91, 0.72), "furniture", wood),
        Box("table_leg_3", (3.25, 2.59, 0.0), (3.31, 2.65, 0.72), "furniture", wood),
        Box("table_leg_4", (4.29, 2.59, 0.0), (4.35, 2.65, 0.72), "furniture", wood),
        Box("chair_1", (3.5, 1.25, 0.0), (3.92, 1.67, 0.45), "clutter", blue),
        Box("chair_1_back", (3.5, 1.25, 0.45), (3.92, 1.3, 0.9), "clutter", blue),
        Box("chair_2", (3.6, 2.85, 0.0), (4.02, 3.27, 0.45), "clutter", blue),
        Box("chair_2_back", (3.6, 3.22, 0.45), (4.02, 3.27, 0.9), "clutter", blue),
        Box("sofa_seat", (0.05, 0.6, 0.0), (0.9, 2.5, 0.45), "clutter", (120, 30, 30)),
        Box("sofa_back", (0.05, 0.6, 0.45), (0.3, 2.5, 0.85), "clutter", (120, 30, 30)),
        Box("copier_body", (4.6, 0.02, 0.0), (5.3, 0.62, 0.95), "clutter", grey),
        Box("cabinet", (5.9, 4.45, 0.0), (6.9, ROOM_Y, 1.0), "clutter", wood),
        Box("box_on_cabinet", (6.1, 4.55, 1.0), (6.45, 4.85, 1.25), "clutter", (190, 160, 110)),
        Box("plant_pot", (6.45, 0.2, 0.0), (6.8, 0.55, 0.4), "clutter", (150, 80, 40)),
        Box("plant", (6.35, 0.1, 0.4), (6.9, 0.65, 1.3), "clutter", (40, 130, 50)),
        Box("coat_stand", (6.65, 3.8, 0.0), (6.8, 3.95, 1.75), "clutter", (60, 40, 30)),
        Box("boxes_on_floor", (4.3, 4.55, 0.0), (4.9, 4.95, 0.5), "clutter", (190, 160, 110)),
        Box("dish_rack", (1.4, 4.52, 0.9), (1.55, 4.68, 1.02), "clutter", (250, 250, 250)),
        Box("notice_board", (4.5, ROOM_Y - 0.02, 1.1), (5.5, ROOM_Y, 1.8), "clutter",
            (170, 140, 100)),
    ]


def _key_objects() -> tuple[list[Box], dict[str, KeyObject]]:
    specs = [
        # name, box lo, box hi, location, interaction, stand, rgb
        ("fridge", (0.02, 4.32, 0.0), (0.72, 4.98, 1.8), (0.37, 4.45, 1.0), (0.62, 4.24, 1.05),
         (0.45, 3.7), (235, 235, 240)),
        ("sink", (1.16, 4.8, 0.9), (1.24, 4.92, 1.2), (1.2, 4.8, 1.0), (1.2, 4.65, 0.93),
         (1.2, 4.0), (200, 200, 210)),
        ("kettle", (1.65, 4.6, 0.9), (1.85, 4.8, 1.15), (1.75, 4.7, 1.02), (1.75, 4.58, 1.05),
         (1.75, 4.0), (30, 30, 30)),
        ("tea_coffee_pot", (2.08, 4.62, 0.9), (2.22, 4.78, 1.2), (2.15, 4.7, 1.05),
         (2.15, 4.6, 1.08), (2.15, 4.0), (120, 70, 30)),
        ("shelves", (1.5, 4.65, 1.5), (2.5, ROOM_Y, 1.95), (2.05, 4.72, 1.72), (2.0, 4.62, 1.62),
         (2.0, 4.0), (220, 200, 160)),
        ("microwave", (2.55, 4.55, 0.9), (3.05, 4.95, 1.2), (2.8, 4.7, 1.05), (2.8, 4.52, 1.05),
         (2.8, 3.95), (60, 60, 60)),
        ("water_cooler", (3.35, 4.6, 0.0), (3.7, 4.95, 1.6), (3.52, 4.66, 1.05), (3.52, 4.55, 1.0),
         (3.52, 4.0), (100, 150, 220)),
        ("paper_towel_dispenser", (0.0, 3.45, 1.2), (0.13, 3.75, 1.55), (0.07, 3.6, 1.38),
         (0.16, 3.6, 1.3), (0.65, 3.6), (245, 245, 245)),
        ("waste_bin_1", (0.05, 2.75, 0.0), (0.45, 3.15, 0.6), (0.25, 2.95, 0.35),
         (0.3, 2.95, 0.62), (0.8, 2.95), (30, 90, 40)),
        ("printer_screen", (5.0, 0.68, 1.0), (5.3, 0.8, 1.1), (5.15, 0.74, 1.05),
         (5.15, 0.82, 1.06), (5.15, 1.3), (50, 50, 60)),
        ("paper_tray", (4.3, 0.1, 0.72), (4.5, 0.5, 0.8), (4.4, 0.3, 0.76), (4.4, 0.4, 0.82),
         (4.2, 0.95), (230, 230, 230)),
        ("waste_bin_2", (3.75, 0.1, 0.0), (4.15, 0.5, 0.6), (3.95, 0.3, 0.35), (3.95, 0.35, 0.62),
         (3.95, 0.95), (30, 90, 40)),
    ]
    boxes, objects = [], {}
    for name, lo, hi, loc, inter, stand, rgb in specs:
        boxes.append(Box(name, lo, hi, "key", rgb))
        extent = tuple(round(h - lw, 3) for lw, h in zip(lo, hi, strict=True))
        objects[name] = KeyObject(name, loc, inter, stand, extent)  # type: ignore[arg-type]
    # The water cooler's bottle is part of the object's surface.
    boxes.append(Box("water_cooler_bottle", (3.43, 4.68, 1.6), (3.62, 4.87, 1.95), "key",
                     (150, 190, 240)))
    return boxes, objects


#: Observation waypoints; a robot with n waypoints uses the first n (3 to 6). The first looks
#: at the whole kitchen counter from the far side of the room, the others at the copier, the
#: double door, the counter from the east, the west wall and the middle of the room.
_WAYPOINTS = (
    Waypoint("WayPoint1", 2.1, 0.5, np.deg2rad(97.0), 0.0, 0.1, 0.45),
    Waypoint("WayPoint2", 5.9, 2.6, np.deg2rad(-90.0), np.deg2rad(-25.0), 0.3, 0.25),
    Waypoint("WayPoint3", 4.6, 3.5, 0.0, np.deg2rad(-10.0), 0.15, 0.15),
    Waypoint("WayPoint4", 4.9, 2.0, np.deg2rad(110.0), np.deg2rad(20.0), 0.12, 0.15),
    Waypoint("WayPoint5", 2.6, 2.0, np.deg2rad(145.0), 0.0, 0.15, 0.1),
    Waypoint("WayPoint6", 5.6, 1.5, np.deg2rad(150.0), 0.0, 0.12, 0.05),
)


@cache
def default_world() -> World:
    """The kitchen of the default deployment (cached; the World is immutable)."""
    key_boxes, key_objects = _key_objects()
    places = {
        "double_door": (ROOM_X, 2.8, 1.1),
        "table": (3.8, 2.25, 0.76),
        "notice_board": (5.0, ROOM_Y, 1.45),
        "plant": (6.6, 0.4, 1.0),
        "sofa": (0.5, 1.6, 0.45),
    }
    entrances = {
        "double_door": ((ROOM_X + 0.8, 2.8), (ROOM_X - 0.5, 2.8)),
        "south_door": ((1.45, -0.8), (1.45, 0.5)),
    }
    nav = np.array(
        [
            [1.45, 0.9], [1.5, 2.9], [1.5, 3.6], [2.7, 3.7], [3.9, 3.7], [5.2, 3.7], [6.3, 3.3],
            [6.3, 2.8], [6.0, 1.6], [5.0, 1.2], [2.7, 1.2], [2.6, 3.0], [4.9, 3.0], [2.8, 0.9],
        ]
    )
    boxes = (*_walls(), *_furniture_and_clutter(), *key_boxes)
    return World(boxes, key_objects, places, entrances, _WAYPOINTS, nav)
