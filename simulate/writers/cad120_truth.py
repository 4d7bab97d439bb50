"""Ground truth beside a simulated CAD-120 set, in ``<out>/ground_truth/`` (outside the dataset's
``Subject<N>_*`` folders, so a reader of the dataset never takes it for data).

- ``videos.csv``: ``video,subject,activity,repetition,frames,objects,right_handed`` (objects as
  ``type;type``);
- ``subactivities.csv``: ``video,activity,start_frame,end_frame,label`` (frames from 1,
  inclusive, as ``labeling.txt``);
- ``objects.parquet``: per video, frame (from 1) and object number k (from 1): ``object_type``,
  the true box centre in the room (``x, y, z``) and in the camera frame (``cam_x, cam_y,
  cam_z``: x right, y depth, z up), metres; ``held`` (in a hand), ``box_ok`` (the box written
  is the true one and inside the image), ``visible`` (share of the box's pixels that show the
  object in the depth image);
- ``joints.parquet``: per video, frame (from 1) and joint: the position written (the tracker's,
  noise included) in room and camera coordinates (as above), the body's true room position
  (``true_x, true_y, true_z``), metres, and the confidence written;
- ``transforms.csv``: ``video,m00,...,m33``, the global transform (room mm from camera mm);
- ``key_objects.yaml``: the table, room frame (the ``map`` of every video), for
  ``awh objects import``;
- ``summary.json``: the counts.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import yaml

from ingest.msgs.definitions import JOINT_NAMES
from simulate.cad120_motion import Video
from simulate.cad120_scene import TABLE_HALF, TABLE_TOP, Camera
from simulate.cad120_script import Script
from simulate.cad120_set import PlannedVideo


class Cad120Truth:
    """Collects each video's ground truth; writes the files at the end.

    Parameters
    ----------
    folder : Path
        ``<out>/ground_truth``, created.
    """

    def __init__(self, folder: Path) -> None:
        folder.mkdir(parents=True, exist_ok=True)
        self.folder = folder
        self.videos: list[tuple] = []
        self.segments: list[tuple] = []
        self.transforms: list[tuple] = []
        self._objects: list[pa.Table] = []
        self._joints: list[pa.Table] = []

    def add_video(self, planned: PlannedVideo, script: Script, video: Video, camera: Camera,
                  logged: np.ndarray, confidence: np.ndarray, boxes: np.ndarray,
                  box_ok: np.ndarray, visible: np.ndarray) -> None:
        """One video: ``logged`` (n, 15, 3), the joints written, room frame, metres, and
        ``confidence`` (n, 15) as written, both in ``JOINT_NAMES`` order; ``boxes`` (k, n, 4)
        as written, ``box_ok`` and ``visible`` (k, n)."""
        n, k = len(video.joints), len(script.objects)
        vid = planned.video
        self.videos.append((vid, planned.subject.name, planned.activity, planned.repetition, n,
                            ";".join(script.objects), planned.subject.right_handed))
        self.segments += [(vid, planned.activity, first + 1, last + 1, step.label)
                          for step, first, last in video.segments]
        self.transforms.append((vid, *camera.global_transform().ravel().tolist()))
        cam = camera.to_camera(video.objects)
        frame = np.tile(np.arange(1, n + 1), k)
        self._objects.append(pa.table({
            "video": pa.array([vid] * (n * k), pa.string()),
            "frame": frame.astype(np.int32),
            "object_number": np.repeat(np.arange(1, k + 1), n).astype(np.int32),
            "object_type": pa.array(np.repeat(script.objects, n).tolist(), pa.string()),
            **{c: video.objects[..., i].ravel() for i, c in enumerate("xyz")},
            **{f"cam_{c}": cam[..., i].ravel() for i, c in enumerate("xyz")},
            "held": video.held.ravel(), "box_ok": box_ok.ravel(),
            "visible": visible.ravel(),
            **{name: boxes[..., i].ravel().astype(np.int32)
               for i, name in enumerate(("x1", "y1", "x2", "y2"))},
        }))
        jcam = camera.to_camera(logged)
        self._joints.append(pa.table({
            "video": pa.array([vid] * (n * 15), pa.string()),
            "frame": np.repeat(np.arange(1, n + 1), 15).astype(np.int32),
            "joint": pa.array(list(JOINT_NAMES) * n, pa.string()),
            **{c: logged[..., i].ravel() for i, c in enumerate("xyz")},
            **{f"cam_{c}": jcam[..., i].ravel() for i, c in enumerate("xyz")},
            **{f"true_{c}": video.joints[..., i].ravel() for i, c in enumerate("xyz")},
            "confidence": confidence.ravel().astype(np.float32),
        }))

    def summary(self, seed: int, frame_rate_hz: int, images: int) -> dict:
        """The counts of the set."""
        frames = [v[4] for v in self.videos]
        per_activity: dict[str, int] = {}
        for v in self.videos:
            per_activity[v[2]] = per_activity.get(v[2], 0) + 1
        return {"format": "cad120", "seed": seed, "subjects": sorted({v[1] for v in self.videos}),
                "days": len({v[0][:4] for v in self.videos}),
                "videos": len(self.videos), "frames": int(sum(frames)),
                "frames_per_video_mean": round(float(np.mean(frames)), 3) if frames else 0.0,
                "frames_per_video_std": round(float(np.std(frames)), 3) if frames else 0.0,
                "frame_rate_hz": frame_rate_hz, "subactivities": len(self.segments),
                "images": images, "videos_per_activity": dict(sorted(per_activity.items()))}

    def finish(self, summary: dict) -> list[Path]:
        """Write every file; the paths written."""
        written = []

        def table(name: str, header: tuple[str, ...], rows: list[tuple]) -> None:
            path = self.folder / name
            with path.open("w", newline="", encoding="utf-8") as handle:
                out = csv.writer(handle, lineterminator="\n")
                out.writerow(header)
                out.writerows(rows)
            written.append(path)

        table("videos.csv", ("video", "subject", "activity", "repetition", "frames", "objects",
                             "right_handed"), self.videos)
        table("subactivities.csv", ("video", "activity", "start_frame", "end_frame", "label"),
              self.segments)
        table("transforms.csv", ("video", *(f"m{r}{c}" for r in range(4) for c in range(4))),
              self.transforms)
        for name, parts in (("objects.parquet", self._objects), ("joints.parquet",
                                                                  self._joints)):
            path = self.folder / name
            pq.write_table(pa.concat_tables(parts), path)
            written.append(path)
        hx, hy = TABLE_HALF
        objects = [{"name": "table", "x": 0.0, "y": 0.0, "z": TABLE_TOP,
                    "extent": [2 * hx, 2 * hy, 0.04]}]
        path = self.folder / "key_objects.yaml"
        path.write_text(yaml.safe_dump(objects, sort_keys=False), encoding="utf-8")
        written.append(path)
        path = self.folder / "summary.json"
        path.write_text(json.dumps(summary, indent=2, sort_keys=True) + "\n", encoding="utf-8")
        written.append(path)
        return written
