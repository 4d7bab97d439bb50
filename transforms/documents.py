"""What the encoder runs on: documents cut from observations (DESIGN §8).

- ``whole``: every frame of an observation;
- ``clip``: the frames of one annotated segment (an annotation of the observation's uuid whose
  time span overlaps it), between its first and last stamp inclusive;
- ``concat``: an observation's clips joined in time order, the frames between them dropped.

Frame ranges are inclusive positions in the observation's frames.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

WHOLE, CLIP, CONCAT = "whole", "clip", "concat"


@dataclass(frozen=True)
class Annotation:
    """A ground-truth segment: uuid, label and inclusive stamp span (ns)."""

    annotation_id: str
    uuid: str
    label: str
    start_ns: int
    end_ns: int


@dataclass(frozen=True)
class Document:
    """One document of one observation.

    Attributes
    ----------
    doc_id : str
        ``<obs_id>/whole``, ``<obs_id>/clip/<annotation_id>`` or ``<obs_id>/concat``.
    obs_id : str
    segmentation : str
        ``whole``, ``clip`` or ``concat``.
    frame_ranges : tuple of (int, int)
        Inclusive ranges of observation frames, in order.
    label : str or None
        The clip's label; a concat's labels joined by ``+`` in time order; None for whole.
    """

    doc_id: str
    obs_id: str
    segmentation: str
    frame_ranges: tuple[tuple[int, int], ...]
    label: str | None

    @property
    def n_frames(self) -> int:
        return sum(end - start + 1 for start, end in self.frame_ranges)

    def frame_index(self) -> NDArray[np.int64]:
        """Positions of the document's frames within its observation."""
        return np.concatenate([np.arange(s, e + 1) for s, e in self.frame_ranges]).astype(
            np.int64)


def observation_documents(obs_id: str, uuid: str, stamps_ns: NDArray[np.int64],
                          annotations: list[Annotation]) -> list[Document]:
    """The whole document of an observation, and its clips and concat where annotated.

    Parameters
    ----------
    obs_id, uuid : str
    stamps_ns : ndarray of int64, shape (T,), increasing
        Header stamps of the observation's frames.
    annotations : list of Annotation
        Candidates; those of other uuids or outside the observation are ignored.
    """
    documents = [Document(f"{obs_id}/whole", obs_id, WHOLE, ((0, len(stamps_ns) - 1),), None)]
    clips = []
    for annotation in sorted(annotations, key=lambda a: (a.start_ns, a.annotation_id)):
        if annotation.uuid != uuid:
            continue
        first = int(np.searchsorted(stamps_ns, annotation.start_ns, side="left"))
        last = int(np.searchsorted(stamps_ns, annotation.end_ns, side="right")) - 1
        if first > last:
            continue  # the segment lies outside this observation
        clips.append(Document(f"{obs_id}/clip/{annotation.annotation_id}", obs_id, CLIP,
                              ((first, last),), annotation.label))
    documents += clips
    if clips:
        ranges = _merge([doc.frame_ranges[0] for doc in clips])
        documents.append(Document(f"{obs_id}/concat", obs_id, CONCAT, ranges,
                                  "+".join(doc.label for doc in clips if doc.label)))
    return documents


def _merge(ranges: list[tuple[int, int]]) -> tuple[tuple[int, int], ...]:
    """Overlapping or touching inclusive ranges merged, in order."""
    merged: list[list[int]] = []
    for start, end in sorted(ranges):
        if merged and start <= merged[-1][1] + 1:
            merged[-1][1] = max(merged[-1][1], end)
        else:
            merged.append([start, end])
    return tuple((s, e) for s, e in merged)
