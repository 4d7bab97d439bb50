"""Opening, creating and writing to a warehouse from the shell: root, config, lock and ledger."""

from __future__ import annotations

import contextlib
import datetime as dt
import logging
import os
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

from pipeline.config import Config, changed_parameters, load_config, to_toml
from pipeline.errors import ConfigError, PipelineError
from pipeline.signals import Stopped
from warehouse.atomic import atomic_write_bytes
from warehouse.catalog import CatalogSummary, build_catalog
from warehouse.errors import AwhError
from warehouse.lake import Warehouse, WarehouseGoneError
from warehouse.ledger import RunLedger, RunRecord
from warehouse.lock import WarehouseLock, require_held_here

log = logging.getLogger(__name__)

ENV_WAREHOUSE = "AWH_WAREHOUSE"
DEFAULT_ROOT = Path("warehouse")


class SourceTreeError(PipelineError):
    def __init__(self, root: Path) -> None:
        super().__init__(
            f"{str(root)!r} is a Python package, not a warehouse; "
            "pass --warehouse DIR (or set AWH_WAREHOUSE) to choose where the warehouse lives"
        )


def resolve_root(option: Path | str | None) -> Path:
    """The warehouse root: ``--warehouse``, else ``$AWH_WAREHOUSE``, else ``./warehouse``."""
    if option:
        root = Path(option)
    elif os.environ.get(ENV_WAREHOUSE):
        root = Path(os.environ[ENV_WAREHOUSE])
    else:
        root = DEFAULT_ROOT
    root = root.expanduser().absolute()
    # In a checkout of this project ./warehouse is the source package of the same name.
    if (root / "__init__.py").exists() and not (root / "awh.toml").exists():
        raise SourceTreeError(root)
    return root


@dataclass(frozen=True)
class InitResult:
    warehouse: Warehouse
    created: bool
    catalog: CatalogSummary | None


def init_warehouse(root: Path, config: Config) -> InitResult:
    """Create a warehouse at ``root`` that remembers ``config``.

    Initialising an existing warehouse with the same configuration changes nothing; with a
    different one it is an error that lists what differs.
    """
    warehouse = Warehouse(root)
    if warehouse.exists():
        stored = load_config(warehouse.config_path)
        changes = changed_parameters(stored, config)
        if changes:
            listed = ", ".join(f"{key} {old!r} -> {new!r}" for key, old, new in changes[:5])
            more = f" and {len(changes) - 5} more" if len(changes) > 5 else ""
            raise ConfigError(
                str(warehouse.config_path),
                f"this warehouse was built with other parameters ({listed}{more}); "
                "create a new warehouse with --warehouse DIR",
            )
        return InitResult(warehouse, created=False, catalog=None)
    if root.exists() and not root.is_dir():
        raise PipelineError(f"{str(root)!r} exists and is not a directory; choose another path")
    with WarehouseLock(warehouse.lock_path, command="awh init"):
        warehouse.create_directories()
        atomic_write_bytes(warehouse.config_path, to_toml(config).encode("utf-8"))
        catalog = build_catalog(warehouse)
    return InitResult(warehouse, created=True, catalog=catalog)


def open_warehouse(root: Path) -> tuple[Warehouse, Config]:
    """An existing warehouse and the configuration it was built with."""
    warehouse = Warehouse(root).require()
    return warehouse, load_config(warehouse.config_path)


@dataclass
class StageRun:
    """A stage running under the warehouse lock; it adds its output row counts as it writes."""

    warehouse: Warehouse
    record: RunRecord
    output_rows: dict[str, int] = field(default_factory=dict)
    input_fingerprint: str | None = None
    """Set by a stage that learns its inputs' fingerprint only after it starts."""

    def wrote(self, table: str, rows: int) -> None:
        self.output_rows[table] = self.output_rows.get(table, 0) + rows


@contextlib.contextmanager
def stage_run(
    warehouse: Warehouse,
    stage: str,
    partition_date: dt.date | None = None,
    input_fingerprint: str | None = None,
    refresh_catalog: bool = True,
    lock_held: bool = False,
) -> Iterator[StageRun]:
    """Hold the lock, repair any interrupted swap, and keep a ledger record of one stage.

    On success the catalog is rebuilt (DESIGN §3: at the end of each run). On failure the
    record says why, and the error goes on to the caller; a run stopped by Ctrl-C or a stop
    signal (:mod:`pipeline.signals`) is recorded as ``interrupted``. ``lock_held`` says the
    caller (a nightly run of several stages) already holds the lock.
    """
    ledger = RunLedger(warehouse.runs_dir)
    lock = contextlib.nullcontext() if lock_held else WarehouseLock(warehouse.lock_path)
    with lock:
        if not lock_held:
            for repaired in warehouse.staging.recover():
                log.warning("finished an interrupted partition swap at %s", repaired)
        _require_still_ours(warehouse)
        run = StageRun(warehouse, ledger.start(stage, partition_date, input_fingerprint))
        try:
            yield run
            _require_still_ours(warehouse)
            if refresh_catalog:
                build_catalog(warehouse)
        except BaseException as err:
            reason = str(err) or type(err).__name__
            stopped = isinstance(err, (KeyboardInterrupt, Stopped))
            if isinstance(err, Stopped):
                err.in_stage(stage, partition_date)
            _record_failure(warehouse, lambda: ledger.finish(
                run.record, run.output_rows, error=reason.splitlines()[0],
                input_fingerprint=run.input_fingerprint, interrupted=stopped))
            raise
        ledger.finish(run.record, run.output_rows, input_fingerprint=run.input_fingerprint)


def _require_still_ours(warehouse: Warehouse) -> None:
    """Stop a stage whose warehouse was deleted, or whose lock file was, under it: its writes
    would build a lake without its configuration, or go on beside another writer's."""
    if not warehouse.exists():
        raise WarehouseGoneError(warehouse.root)
    require_held_here(warehouse.lock_path)


def _record_failure(warehouse: Warehouse, finish: Callable[[], object]) -> None:
    """Record a failed stage in the ledger where that can be done: failing to (the full disk
    that failed the stage, a warehouse deleted meanwhile) must not hide why the stage failed."""
    if not warehouse.exists():
        log.warning("the failure is not in the run ledger: the warehouse %s is gone",
                    warehouse.root)
        return
    try:
        finish()
    except AwhError as err:
        log.warning("the failure is not in the run ledger: %s", err)
