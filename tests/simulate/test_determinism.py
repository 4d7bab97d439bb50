"""Identical bytes for identical arguments; different seeds differ."""

from __future__ import annotations

import hashlib
from pathlib import Path

import pytest

from simulate.api import simulate
from simulate.errors import OutputExistsError, SimulateError, SimulationParamsError
from tests.simulate.conftest import small_params


def _digest(root: Path) -> dict[str, str]:
    return {str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(root.rglob("*")) if p.is_file()}


@pytest.mark.parametrize("fmt", ["mcap", "rosbag2", "rosbag1"])
def test_same_arguments_same_bytes(tmp_path: Path, fmt: str) -> None:
    kw = {"people_per_day": 8, "format": fmt, "sweeps": fmt == "mcap"}
    simulate(small_params(tmp_path / "a", **kw))
    simulate(small_params(tmp_path / "b", **kw))
    a, b = _digest(tmp_path / "a"), _digest(tmp_path / "b")
    assert a == b and len(a) >= 5


def test_other_seed_other_data(tmp_path: Path) -> None:
    s1 = simulate(small_params(tmp_path / "a", people_per_day=8, sweeps=False))
    s2 = simulate(small_params(tmp_path / "b", people_per_day=8, sweeps=False, seed=4))
    assert s1.to_dict() != s2.to_dict()


def test_refuses_a_non_empty_output(tmp_path: Path) -> None:
    (tmp_path / "x").write_text("keep me")
    with pytest.raises(OutputExistsError, match="exists already"):
        simulate(small_params(tmp_path, people_per_day=1))
    assert (tmp_path / "x").read_text() == "keep me"


@pytest.mark.parametrize(("name", "value"), [("days", 0), ("robots", 0), ("waypoints", 7),
                                             ("format", "bag"), ("people_per_day", -1)])
def test_bad_parameters_say_what_and_where(tmp_path: Path, name: str, value: object) -> None:
    with pytest.raises(SimulationParamsError) as err:
        small_params(tmp_path, **{name: value})
    assert isinstance(err.value, SimulateError)
    assert name.replace("_", "-") in str(err.value) and repr(value) in str(err.value)
