"""One mutated input, made from its number and read as ``awh ingest`` reads it: an Outcome.

Input ``index`` of a run with seed ``seed`` is the seed log ``formats[index % len(formats)]``
with one of its files (:class:`benchmarks.fuzzing.seeds.Target`) mutated by
:func:`benchmarks.fuzzing.mutate.mutate` under ``numpy.random.default_rng([seed, index])``: the
same pair always gives the same bytes, so a failure is reported by its pair and made again
with :meth:`Inputs.materialise`.

The input is found and read the product's way (``ingest.sources.find_sources``, then
``ingest.api.read_source``) with file descriptors 1 and 2 sent to a file, so that anything
printed is seen; then the reference readings of :mod:`benchmarks.fuzzing.oracle` judge it.
"""

from __future__ import annotations

import os
import shutil
import sys
import tempfile
import time
import traceback
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from benchmarks.fuzzing.mutate import mutate
from benchmarks.fuzzing.oracle import Reading, reference_reading, violations
from benchmarks.fuzzing.pool import Dead, run_pool
from benchmarks.fuzzing.seeds import Seed, Target, hot_offsets

_PAST = {"hang": "hung", "crash": "died"}


@dataclass(frozen=True)
class Outcome:
    """What reading one mutated input gave.

    Attributes
    ----------
    index : int
    format : str
        The seed's name.
    status : str
        The source's status (``ok``, ``partial``, ``failed``), or ``crash`` (an exception out
        of the reader, or its process died) or ``hang`` (past the time bound).
    read_ms : float or None
        Wall time of finding and reading the source, milliseconds (None when it did not end).
    error : str or None
        The source's error, or what escaped or killed the reader.
    violations : tuple of str
        Properties of :mod:`benchmarks.fuzzing.oracle` the read broke.
    target : str
        The file that was mutated.
    mutations : tuple of str
    detail : str
        A crash's traceback or how the process ended; where the reference reader (not ours)
        failed, which.
    """

    index: int
    format: str
    status: str
    read_ms: float | None
    error: str | None
    violations: tuple[str, ...]
    target: str
    mutations: tuple[str, ...]
    detail: str = ""


class Inputs:
    """The mutated inputs of one run: seed ``seed`` over ``seeds`` (by name, in order)."""

    def __init__(self, seeds: dict[str, Seed], seed: int) -> None:
        self.seeds = seeds
        self.seed = seed
        self.formats = tuple(seeds)
        self._bytes = {(s.name, t.relative): s.target_path(t).read_bytes()
                       for s in seeds.values() for t in s.targets}
        self._hot = {key: hot_offsets(self._kind(*key), data) for key, data in self._bytes.items()}

    def _kind(self, name: str, relative: str) -> str:
        return next(t.kind for t in self.seeds[name].targets if t.relative == relative)

    def format_of(self, index: int) -> str:
        return self.formats[index % len(self.formats)]

    def mutated(self, index: int) -> tuple[Seed, Target, bytes, list[str]]:
        """Input ``index``: its seed, the target file, the target's new bytes, the mutations."""
        seed = self.seeds[self.format_of(index)]
        rng = np.random.default_rng([self.seed, index])
        weights = np.array([t.weight for t in seed.targets])
        target = seed.targets[int(rng.choice(len(weights), p=weights / weights.sum()))]
        key = (seed.name, target.relative)
        # Donors: the other valid files of the same kind, in any seed.
        donors = [data for (name, relative), data in self._bytes.items()
                  if (name, relative) != key and self._kind(name, relative) == target.kind]
        data, done = mutate(self._bytes[key], rng, self._hot[key], donors)
        return seed, target, data, done

    def materialise(self, index: int, folder: Path) -> tuple[Path, Target, list[str]]:
        """Write input ``index`` under ``folder`` (a copy of the seed source, its target file
        mutated); returns the source's path there, the target and the mutations."""
        seed, target, data, done = self.mutated(index)
        path = folder / seed.path.name
        if seed.path.is_dir():
            shutil.copytree(seed.path, path)
        seed.target_path(target, path).write_bytes(data)
        return path, target, done


def _captured(read: Callable[[], object]) -> tuple[object, str]:
    """``read()``'s value and what it printed to file descriptors 1 and 2."""
    sys.stdout.flush()
    sys.stderr.flush()
    saved = os.dup(1), os.dup(2)
    with tempfile.TemporaryFile() as sink:
        os.dup2(sink.fileno(), 1)
        os.dup2(sink.fileno(), 2)
        try:
            value = read()
        finally:
            sys.stdout.flush()
            sys.stderr.flush()
            os.dup2(saved[0], 1)
            os.dup2(saved[1], 2)
            os.close(saved[0])
            os.close(saved[1])
        sink.seek(0)
        return value, sink.read().decode("utf-8", "replace")


def read_as_ingest(path: Path) -> object:
    """``path`` found and read as ``awh ingest`` does: its one source's ``SourceResult``."""
    from ingest.api import read_source
    from ingest.results import IngestOptions
    from ingest.sources import find_sources

    found = find_sources([path])
    if len(found.sources) != 1:
        raise AssertionError(f"found {len(found.sources)} sources where one was written")
    return read_source(found.sources[0], IngestOptions())


class Fuzzer:
    """Reads inputs by number, in a worker process (:func:`benchmarks.fuzzing.pool.run_pool`).

    Built once per worker: it reads every seed first (so that imports and first-call costs do
    not count against the first inputs) and keeps the seeds' reference readings.
    """

    def __init__(self, seeds: dict[str, Seed], seed: int, scratch: Path) -> None:
        self.inputs = Inputs(seeds, seed)
        self.scratch = Path(tempfile.mkdtemp(dir=scratch))
        self.original: dict[str, Reading] = {}
        for name, source in seeds.items():
            result = read_as_ingest(source.path)
            if result.status != "ok":
                raise RuntimeError(f"seed {name} does not read: {result.error}")
            self.original[name] = reference_reading(source, source.path)

    def __call__(self, index: int, note: Callable[[str], None]) -> Outcome:
        """Read input ``index``; ``note`` tells the parent where the work is."""
        folder = self.scratch / str(index)
        folder.mkdir()
        try:
            return self._read(index, folder, note)
        finally:
            shutil.rmtree(folder, ignore_errors=True)

    def _read(self, index: int, folder: Path, note: Callable[[str], None]) -> Outcome:
        seed = self.inputs.seeds[self.inputs.format_of(index)]
        path, target, done = self.inputs.materialise(index, folder)
        described = dict(index=index, format=seed.name, target=target.relative or path.name,
                         mutations=tuple(done))
        start = time.perf_counter()
        try:
            result, output = _captured(lambda: read_as_ingest(path))
        except Exception as err:  # the property: nothing escapes read_source
            ms = (time.perf_counter() - start) * 1e3
            lines = [line for line in str(err).splitlines() if line.strip()]
            error = type(err).__name__ + (f": {lines[0]}" if lines else "")
            return Outcome(status="crash", read_ms=ms, error=error, violations=(),
                           detail=traceback.format_exc(), **described)
        ms = (time.perf_counter() - start) * 1e3
        note(f"reference {result.status} {ms}")
        found = violations(result, reference_reading(seed, path), self.original[seed.name],
                           output)
        return Outcome(status=result.status, read_ms=ms, error=result.error,
                       violations=tuple(found), **described)


def _dead(inputs: Inputs, dead: Dead) -> Outcome:
    """The Outcome of an input whose worker died or was killed."""
    seed, target, _, done = inputs.mutated(dead.index)
    described = dict(index=dead.index, format=seed.name, mutations=tuple(done),
                     target=target.relative or seed.path.name)
    if dead.note.startswith("reference "):
        # Our reader had finished: the reference reader is what died; not ours to blame.
        _, status, ms = dead.note.split(" ")
        return Outcome(status=status, read_ms=float(ms), error=None, violations=(),
                       detail=f"the reference reader {_PAST[dead.how]}: {dead.detail}",
                       **described)
    return Outcome(status=dead.how, read_ms=None, error=dead.detail, violations=(),
                   detail=f"the reader's process {dead.detail}", **described)


def fuzz(seeds: dict[str, Seed], seed: int, indices: Iterable[int], workers: int,
         timeout_s: float, scratch: Path) -> Iterator[Outcome]:
    """The Outcome of every input in ``indices``, read ``workers`` at a time, in the order they
    finish; ``scratch`` is a folder for the workers' copies of the inputs."""
    inputs = Inputs(seeds, seed)
    for _, result in run_pool(indices, Fuzzer, (seeds, seed, scratch), workers, timeout_s):
        yield _dead(inputs, result) if isinstance(result, Dead) else result
