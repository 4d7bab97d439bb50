"""Point-cloud sweeps: registered through tf, they show the room's surfaces and its key objects."""

from __future__ import annotations

import numpy as np

from simulate.world import ROOM_X, ROOM_Y, default_world
from tests.simulate.readers import TfBuffer


def _fused_cloud(msgs: dict[str, list]) -> np.ndarray:
    tf = TfBuffer(msgs["/tf"], msgs["/tf_static"])
    parts = []
    for _, cloud in msgs["/head_xtion/depth_registered/points"]:
        assert [f.name for f in cloud.fields] == ["x", "y", "z", "rgb"]
        pts = np.frombuffer(bytes(cloud.data), dtype="<f4").reshape(-1, cloud.point_step // 4)
        stamp = cloud.header.stamp.sec * 1_000_000_000 + cloud.header.stamp.nanosec
        parts.append(tf.to_map(cloud.header.frame_id, stamp, pts[:, :3].astype(float)))
    return np.vstack(parts)


def test_sweep_size_is_moderate(mcap_messages: dict[str, list]) -> None:
    n = sum(c.width for _, c in mcap_messages["/head_xtion/depth_registered/points"])
    assert 100_000 <= n <= 600_000


def test_registered_sweep_shows_floor_walls_and_key_objects(mcap_messages: dict[str, list]
                                                           ) -> None:
    cloud = _fused_cloud(mcap_messages)
    floor = cloud[np.abs(cloud[:, 2]) < 0.1]
    assert len(floor) > 10_000
    assert abs(np.median(floor[:, 2])) < 0.01  # the floor lands at z = 0 through tf
    west = cloud[(cloud[:, 0] < 0.1) & (cloud[:, 2] > 1.9)]
    assert abs(np.median(west[:, 0])) < 0.02  # the west wall at x = 0
    inside = (cloud[:, 0] > -0.3) & (cloud[:, 0] < ROOM_X + 0.3) & (cloud[:, 1] > -0.3) & (
        cloud[:, 1] < ROOM_Y + 0.3)
    assert inside.mean() > 0.95  # the few others are flying pixels and the open doors
    world = default_world()
    seen = 0
    for box in (b for b in world.boxes if b.kind == "key"):
        lo, hi = np.array(box.lo) - 0.03, np.array(box.hi) + 0.03
        n = np.all((cloud >= lo) & (cloud <= hi), axis=1).sum()
        seen += n >= 30
    assert seen >= 11
