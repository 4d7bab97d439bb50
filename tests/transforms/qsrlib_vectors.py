"""Readers of QSRlib's own test vectors (DESIGN §8).

The vectors are QSRlib's own files, copied with their licence into ``qsrlib-vectors/`` beside
this module (see its README), so that every checkout runs these tests.
"""

from __future__ import annotations

import ast
import csv
import json
from pathlib import Path

import numpy as np
import pytest

VECTORS = Path(__file__).resolve().parent / "qsrlib-vectors"


def _require(name: str) -> Path:
    path = VECTORS / name
    if not path.is_file():
        pytest.fail(f"QSRlib test vector {path} is missing: restore tests/transforms/"
                    "qsrlib-vectors from the repository (see its README)")
    return path


def load_world(name: str) -> dict[str, np.ndarray]:
    """The points of a QSRlib test world: object name -> array of shape (T, 2), frame order."""
    with _require(name).open(newline="") as handle:
        rows = list(csv.DictReader(handle))
    objects = sorted(k[1:] for k in rows[0] if k.startswith("o"))
    return {
        rows[0][f"o{i}"]: np.array([[float(r[f"x{i}"]), float(r[f"y{i}"])] for r in rows])
        for i in objects
    }


def load_expected(name: str) -> dict[tuple[int, tuple[str, ...]], str]:
    """Expected relations: (frame index from 0, object names) -> relation string.

    QSRlib stamps row i of the world (from 1) with the timestamp ``float(i)``; entries look like
    ``"1.0,o1,o2,o3,{'tpcc': 'drf'}"``.
    """
    entries = json.loads(_require(name).read_text())
    expected = {}
    for entry in entries:
        head, _, qsr = entry.partition(",{")
        stamp, *objects = head.split(",")
        (value,) = ast.literal_eval("{" + qsr).values()
        expected[(round(float(stamp)) - 1, tuple(objects))] = value
    assert len(expected) == len(entries), f"{name} has duplicate entries"
    return expected
