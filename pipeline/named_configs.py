"""Named configurations: a dataset's settings from the source paper, by name (``--config NAME``).

``--config`` takes an ``awh.toml`` file or one of these names. A name stands for the keys it
changes from the defaults (which are the paper's Mobile Robot Dataset settings); every other
key keeps its default, so a named configuration is a :class:`~pipeline.config.Config` like one
read from a file.

``cad120``: the paper's CAD-120 settings (its Section 6, "CAD120 dataset"): QDC boundaries
Δ = [0.15, 0.4, 0.8, 1.0] m, five regions touch, near, medium, far and ignore; graph paths of
up to η = 3 nodes over ρ = 1 row; and no static key objects, since CAD-120's objects move:
each video is related to its own tracked objects (``object_poses``), named by their type, as
the paper names dynamic objects. QTC's quantisation is 0.01 m a frame, the finer of the two
the authors' configurations used (the paper gives none for CAD-120): its videos run at 30 frames
a second, where a reaching hand moves 1 to 3 cm a frame and the default 0.1 m would call every
movement slower than 3 m/s still. The first night of online VB starts with 10 topics, the
number of latent concepts the paper finds on CAD-120 (there are no key objects to count).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from pipeline.config import TRACKED, Config, config_from_dict, load_config
from pipeline.errors import ConfigError

NAMED_CONFIGS: dict[str, dict[str, dict[str, Any]]] = {
    "cad120": {
        "qsr": {"qdc_boundaries_m": [0.15, 0.4, 0.8, 1.0],
                "qdc_labels": ["touch", "near", "medium", "far", "ignore"],
                "qtc_quantisation_m": 0.01},
        "codewords": {"max_path_nodes": 3, "max_rows": 1},
        "objects": {"source": TRACKED},
        "vb": {"initial_topics": 10},
    },
}
"""Name -> the sections and keys it sets (as an ``awh.toml`` would)."""


def named_config(name: str) -> Config:
    """The configuration called ``name``; a one-line error listing the names if none is."""
    if name not in NAMED_CONFIGS:
        raise ConfigError(f"--config {name}", "no such configuration file or named "
                          f"configuration; the names are: {', '.join(sorted(NAMED_CONFIGS))}")
    return config_from_dict(NAMED_CONFIGS[name], f"named configuration {name!r}")


def resolve_config(value: str | Path) -> tuple[Config, str | None]:
    """``--config VALUE``: a file when ``value`` is one (files keep working as before), else a
    named configuration. Returns the configuration and its name (None for a file)."""
    path, name = Path(value), str(value)
    if path.is_file():
        return load_config(path), None
    if name in NAMED_CONFIGS:
        return named_config(name), name
    if path.suffix or len(path.parts) > 1:  # meant as a file: say that it is missing
        return load_config(path), None
    return named_config(name), name
