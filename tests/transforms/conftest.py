"""Fixtures of the transforms tests."""

from __future__ import annotations

import numpy as np
import pytest

from tests.transforms.qsrlib_vectors import load_world


@pytest.fixture(scope="session")
def world():
    """A loader of QSRlib test worlds, cached per session."""
    cache: dict[str, dict[str, np.ndarray]] = {}

    def load(name: str) -> dict[str, np.ndarray]:
        if name not in cache:
            cache[name] = load_world(name)
        return cache[name]

    return load
