"""SIGTERM and SIGKILL in every stage of a night (DESIGN §3, §11, §13).

The real ``awh nightly`` runs in a child process through a small wrapper (``_STOP_AT``) that
patches one function of the stage and, right after the stage's first write has landed, sends the
signal to its own process: the real handler, the real files, at the worst moment, whatever the
machine's speed. SIGTERM must stop the night cleanly: exit 143, one line on stderr, the stage's
ledger row ``interrupted``, the pool's workers and the lock gone. SIGKILL cannot be caught: the
row stays ``running`` (``awh status`` shows it interrupted) and the workers die with their
parent. Either way the earlier night is untouched and the rerun ends byte-equal to a clean night.

A night costs tens of seconds, so each signal stops one warehouse's second night in every stage
in turn: the run after a stop in a stage is that stop's rerun, which must get through the stage
byte-equal to the clean night before it is stopped in the next one, and a full rerun ends the
chain. The two chains and the clean reference night run side by side.
"""

from __future__ import annotations

import shutil
import signal
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import pytest

from pipeline.nightly import STAGES
from pipeline.status import status_lines, warehouse_status
from warehouse.lake import Warehouse
from warehouse.ledger import RunLedger
from warehouse.lock import WarehouseLock, WarehouseLockedError
from warehouse.tables import TABLES, Layer

from ..conftest import PROJECT_ROOT, run_awh
from .conftest import NIGHT_TABLES, day, new_warehouse, night_bytes

D0, D1 = day(0), day(1)
SIGNALS = (signal.SIGTERM, signal.SIGKILL)

STOP_AFTER = {
    # The stage's first write, and what a stop right after it leaves behind.
    "ingest": "pipeline.progress:StageProgress.advance",  # a source in, a worker mid-source
    "transform": "warehouse.lake:Warehouse.write_partition",  # observations in, the rest not
    "model": "pipeline.model:_save",  # the snapshot in, its tables not
    "activities": "warehouse.lake:Warehouse.write_partition",  # all in, the row still running
    "report": "pipeline.reporting:_write",  # the day's report in, the index not
    # The partitions' schemas kept, the catalog not yet checked (it is rebuilt only when its
    # views change, so no view need be made tonight).
    "catalog": "warehouse.file_schemas:FileSchemas.save",
}
# objects runs only when the configuration learns key objects, from sweeps these days lack:
# test_objects stops that stage.
STOPPED = tuple(stage for stage in STAGES if stage in STOP_AFTER)

BRONZE = tuple(name for name, spec in TABLES.items()
               if spec.layer is Layer.BRONZE and name != "raw_files")
OUTPUTS = {
    # What each stage writes for the night, compared byte for byte with the clean night
    # (raw_files records when each source was read; the report, when it was made).
    "ingest": BRONZE,
    "transform": ("observations", "poses", "documents", "qsr_intervals", "interval_edges",
                  "codeword_counts", "codebook"),
    "model": ("model_runs", "topic_words", "document_topics"),  # and the snapshot
    "activities": ("activities",),
}

# `python -c` (so that spawned workers do not run it again): STAGE SIGNAL TARGET FIRED AWH-ARGS.
# TARGET is module:attribute; right after its first call in STAGE (the stage whose ledger row
# this run started last), the wrapper writes the pids of its pool workers to FIRED and sends
# itself SIGNAL.
_STOP_AT = """
import importlib, multiprocessing, os, signal, sys
from pathlib import Path
from warehouse.ledger import RunLedger

stage, signame, target, fired, *args = sys.argv[1:]
started = []
start = RunLedger.start

def tracked_start(self, name, *rest, **options):
    started.append(name)
    return start(self, name, *rest, **options)

RunLedger.start = tracked_start
module, _, attribute = target.partition(":")
owner = importlib.import_module(module)
*path, name = attribute.split(".")
for part in path:
    owner = getattr(owner, part)
write = getattr(owner, name)

def write_then_stop(*rest, **options):
    result = write(*rest, **options)
    if started[-1:] == [stage] and not Path(fired).exists():
        workers = [str(p.pid) for p in multiprocessing.active_children()]
        Path(fired).write_text(" ".join(workers))
        os.kill(os.getpid(), getattr(signal, signame))
    return result

setattr(owner, name, write_then_stop)
from pipeline.cli import main
sys.argv = ["awh", *args]
sys.exit(main(args))
"""


@dataclass
class Stop:
    """One night stopped by a signal in a stage, and what its rerun did there."""

    stage: str
    returncode: int
    stderr: str
    workers: list[int] | None
    """The stopped process's pool workers; None when the stage's write was never reached."""
    workers_left: list[int] = field(default_factory=list)
    earlier_changed: list[str] = field(default_factory=list)
    lock_free: bool = False
    row: dict | None = None
    """The stage's ledger row, as the stop left it."""
    status_line: str = ""
    status_line_locked: str = ""
    """The same line while another process holds the lock, as a rerun does."""
    rerun_row: dict | None = None
    rerun_outputs: dict[str, bytes] = field(default_factory=dict)


@dataclass
class Chain:
    stops: dict[str, Stop]
    final: subprocess.CompletedProcess[str]
    final_bytes: dict[str, bytes]


@dataclass
class Nights:
    reference: dict[str, dict[str, bytes]]
    """The clean night's outputs, per stage (``OUTPUTS``) and ``all``."""
    chains: dict[signal.Signals, Chain]


def _night(inbox: Path) -> list[str]:
    """`awh nightly` of D1, with a pool of two workers on any machine (the tables do not
    depend on it; the stops in ingest need one)."""
    return ["nightly", "--date", D1, "--inbox", str(inbox), "--workers", "2"]


def _outputs(wh: Warehouse, stage: str) -> dict[str, bytes]:
    if stage == "all":
        return night_bytes(wh, D1, BRONZE + NIGHT_TABLES)
    return night_bytes(wh, D1, OUTPUTS.get(stage, ()), snapshot=stage == "model")


def _earlier_night(wh: Warehouse) -> dict[str, bytes]:
    """Every file dated D0, in the lake and the model snapshots."""
    files = [*wh.lake_dir.glob(f"*/date={D0}/*"), *wh.models_dir.glob(f"*/date={D0}/*")]
    return {str(p.relative_to(wh.root)): p.read_bytes() for p in sorted(files)}


def _row(wh: Warehouse, stage: str) -> dict | None:
    """The newest ledger row of ``stage`` of night D1."""
    rows = [r for r in RunLedger(wh.runs_dir).read().to_pylist()
            if r["stage"] == stage and str(r["partition_date"]) == D1]
    return rows[-1] if rows else None


def _status_line(wh: Warehouse, stage: str) -> str:
    """The newest line of ``stage`` under `awh status`'s last runs, with a space at the end
    (the status column, a word, may end it)."""
    lines = status_lines(warehouse_status(wh))
    return next((f"{line} " for line in lines if f" {stage:<12} {D1} " in line), "")


def _lock_free(wh: Warehouse) -> bool:
    try:
        with WarehouseLock(wh.lock_path):
            return True
    except WarehouseLockedError:
        return False


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (OSError, IndexError):
        return False
    return state not in ("Z", "X")


def _left_alive(pids: list[int], patience_s: float = 30.0) -> list[int]:
    """Those of ``pids`` still alive after ``patience_s`` (a bound for a failure, not a
    timing: a killed parent's workers get their signal from the kernel as it exits)."""
    deadline = time.monotonic() + patience_s
    while any(_alive(p) for p in pids) and time.monotonic() < deadline:
        time.sleep(0.1)
    return [p for p in pids if _alive(p)]


def _stop_night(wh: Warehouse, inbox: Path, stage: str, signum: signal.Signals,
                scratch: Path) -> Stop:
    fired = scratch / f"{signum.name}-{stage}.fired"
    args = ["--warehouse", str(wh.root), *_night(inbox)]
    result = subprocess.run(
        [sys.executable, "-c", _STOP_AT, stage, signum.name, STOP_AFTER[stage], str(fired),
         *args], cwd=PROJECT_ROOT, capture_output=True, text=True, timeout=300)
    workers = [int(p) for p in fired.read_text().split()] if fired.exists() else None
    stop = Stop(stage, result.returncode, result.stderr, workers)
    stop.workers_left = _left_alive(workers or [])
    stop.lock_free = _lock_free(wh)
    stop.row = _row(wh, stage)
    stop.status_line = _status_line(wh, stage)
    with WarehouseLock(wh.lock_path, command="a rerun"):
        stop.status_line_locked = _status_line(wh, stage)
    return stop


def _stop_chain(wh: Warehouse, inbox: Path, signum: signal.Signals, scratch: Path) -> Chain:
    """Stop night D1 of ``wh`` with ``signum`` in each stage in turn, then rerun it whole."""
    stops: dict[str, Stop] = {}
    previous: Stop | None = None
    for stage in STOPPED:
        before = _earlier_night(wh)
        stop = _stop_night(wh, inbox, stage, signum, scratch)
        after = _earlier_night(wh)
        stop.earlier_changed = sorted(k for k in before.keys() | after.keys()
                                      if before.get(k) != after.get(k))
        if previous is not None:  # this run was the previous stop's rerun
            previous.rerun_row = _row(wh, previous.stage)
            previous.rerun_outputs = _outputs(wh, previous.stage)
        stops[stage] = previous = stop
    final = run_awh(*_night(inbox), warehouse=wh.root)
    assert previous is not None
    previous.rerun_row = _row(wh, previous.stage)
    previous.rerun_outputs = _outputs(wh, previous.stage)
    return Chain(stops, final, _outputs(wh, "all"))


def _clean_night(wh: Warehouse, inbox: Path) -> dict[str, dict[str, bytes]]:
    run_awh(*_night(inbox), warehouse=wh.root, check=True)
    return {stage: _outputs(wh, stage) for stage in (*STOPPED, "all")}


@pytest.fixture(scope="module")
def nights(logs: Path, config: Path, tmp_path_factory) -> Nights:
    """Night D0 with the first day's log (and the annotations); then, from copies of that
    warehouse, night D1 clean and stopped, with the next two days' logs new in its inbox (two
    sources, so that the ingest pool has a worker busy when the first is in)."""
    scratch = tmp_path_factory.mktemp("signals")
    first_day = scratch / "inbox-d0"
    for path in (logs / "ground_truth" / "annotations.csv", *logs.glob(f"*/{D0}/*")):
        (first_day / path.relative_to(logs)).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(path, first_day / path.relative_to(logs))
    base = new_warehouse(scratch / "base", logs, config)
    run_awh("nightly", "--date", D0, "--inbox", str(first_day), warehouse=base.root, check=True)

    def copy(name: str) -> Warehouse:
        return Warehouse(shutil.copytree(base.root, scratch / name, symlinks=True))

    with ThreadPoolExecutor(max_workers=1 + len(SIGNALS)) as pool:
        reference = pool.submit(_clean_night, copy("clean"), logs)
        chains = {signum: pool.submit(_stop_chain, copy(signum.name), logs, signum, scratch)
                  for signum in SIGNALS}
        return Nights(reference.result(), {s: c.result() for s, c in chains.items()})


@pytest.mark.parametrize("signum", SIGNALS, ids=lambda s: s.name)
@pytest.mark.parametrize("stage", STOPPED)
def test_a_stop_in_a_stage(nights: Nights, stage: str, signum: signal.Signals) -> None:
    stop = nights.chains[signum].stops[stage]
    assert stop.workers is not None, (f"night {D1} never reached {STOP_AFTER[stage]} in "
                                      f"{stage}: exit {stop.returncode}, {stop.stderr}")
    if signum == signal.SIGTERM:
        assert stop.returncode == 143, stop.stderr
        said = [line for line in stop.stderr.splitlines()
                if not line.startswith("INFO awh.progress: ")]
        assert said == [f"awh: stopped by SIGTERM in stage {stage} of night {D1}; run "
                        f"`awh nightly --date {D1}` again"]
        assert stop.row is not None
        assert (stop.row["status"], stop.row["error"]) == ("interrupted", "stopped by SIGTERM")
        assert " interrupted " in stop.status_line and "stopped by SIGTERM" in stop.status_line
    else:
        assert stop.returncode == -signal.SIGKILL, stop.stderr
        assert stop.row is not None and stop.row["status"] == "running"  # nothing closed it
        assert " interrupted " in stop.status_line
    assert " interrupted " in stop.status_line_locked
    assert stop.workers, "the night had started no pool: nothing tells its workers are stopped"
    assert stop.workers_left == []
    assert stop.lock_free
    assert stop.earlier_changed == []
    assert stop.rerun_row is not None and stop.rerun_row["status"] == "ok"
    assert stop.rerun_outputs == nights.reference[stage]


@pytest.mark.parametrize("signum", SIGNALS, ids=lambda s: s.name)
def test_the_rerun_after_every_stop_equals_a_clean_night(nights: Nights,
                                                         signum: signal.Signals) -> None:
    chain = nights.chains[signum]
    assert chain.final.returncode == 0, chain.final.stderr
    assert chain.final_bytes == nights.reference["all"]
