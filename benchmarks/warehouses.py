"""The warehouse the stage benchmarks start from: simulated logs ingested, manual objects in."""

from __future__ import annotations

import time
from pathlib import Path

from pipeline.config import Config, with_quiet_period
from pipeline.executor import ExecutorSpec
from pipeline.ingest import IngestSummary, run_ingest
from pipeline.objects import import_manual_objects
from pipeline.workspace import init_warehouse, stage_run
from warehouse.lake import Warehouse


def ingested_warehouse(root: Path, logs: Path, config: Config,
                       executor: ExecutorSpec | None = None
                       ) -> tuple[Warehouse, IngestSummary, float]:
    """A new warehouse at ``root`` with ``logs`` ingested: (warehouse, summary, ingest seconds)."""
    warehouse = init_warehouse(root, config).warehouse
    with stage_run(warehouse, "ingest", refresh_catalog=False) as run:
        start = time.perf_counter()
        # The simulator has closed every log: no quiet period to wait for.
        summary = run_ingest(run, with_quiet_period(config, 0), [logs], executor=executor)
        seconds = time.perf_counter() - start
    return warehouse, summary, seconds


def import_simulated_objects(warehouse: Warehouse, logs: Path) -> None:
    """The simulator's manual key objects, dated the first day with skeletons."""
    with stage_run(warehouse, "objects_import", refresh_catalog=False) as run:
        import_manual_objects(run, logs / "ground_truth" / "key_objects.yaml",
                              warehouse.partitions("skeleton_joints")[0])
