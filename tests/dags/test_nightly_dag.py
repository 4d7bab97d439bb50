"""The Airflow DAG: it loads in a DagBag, and `dag.test()` for one night writes the same
partitions as `awh nightly` for that date."""

from __future__ import annotations

import datetime as dt
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from simulate.api import SimulationParams, simulate
from warehouse.lake import Warehouse

from ..conftest import PROJECT_ROOT, run_awh

DAGS = PROJECT_ROOT / "dags"
DAY = dt.date(2026, 12, 7)
NIGHT_TABLES = ("observations", "poses", "documents", "qsr_intervals", "interval_edges",
                "codeword_counts", "codebook", "model_runs", "topic_words", "document_topics",
                "activities")


def _airflow_env(home: Path) -> dict[str, str]:
    env = dict(os.environ)
    env.update({
        "AIRFLOW_HOME": str(home),
        "AIRFLOW__CORE__DAGS_FOLDER": str(DAGS),
        "AIRFLOW__CORE__LOAD_EXAMPLES": "False",
        "AIRFLOW__DATABASE__SQL_ALCHEMY_CONN": f"sqlite:///{home / 'airflow.db'}",
        "AIRFLOW__CORE__UNIT_TEST_MODE": "False",
    })
    env.pop("AWH_WAREHOUSE", None)
    return env


def test_dag_loads_with_its_schedule(tmp_path: Path) -> None:
    script = textwrap.dedent(f"""
        from airflow.dag_processing.dagbag import DagBag
        from airflow.timetables.interval import CronDataIntervalTimetable
        bag = DagBag(dag_folder={str(DAGS)!r})
        assert not bag.import_errors, bag.import_errors
        dag = bag.dags["activity_warehouse_nightly"]
        assert isinstance(dag.timetable, CronDataIntervalTimetable)
        assert dag.catchup and dag.max_active_runs == 1
        ids = [t.task_id for t in dag.topological_sort()]
        assert ids == ["ingest", "objects", "refine", "transform", "model", "activities",
                       "report", "catalog"], ids
        assert dag.get_task("model").depends_on_past
        assert all(t.retries == 2 for t in dag.tasks)
        print("ok")
    """)
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                            env=_airflow_env(tmp_path), timeout=300)
    assert result.returncode == 0, result.stderr[-2000:]
    assert result.stdout.strip().endswith("ok")


@pytest.mark.slow
def test_dag_test_writes_what_awh_nightly_writes(tmp_path: Path) -> None:
    logs = tmp_path / "logs"
    simulate(SimulationParams(out=logs, days=1, start_date=DAY, seed=21, people_per_day=40,
                              sweeps=False))
    config = tmp_path / "awh.toml"
    config.write_text("[models]\ngibbs_iterations = 50\n[ingest]\nquiet_period_s = 0\n")
    roots = {}
    for name in ("cli", "airflow"):
        roots[name] = tmp_path / name
        run_awh("init", "--config", str(config), warehouse=roots[name], check=True)
        run_awh("objects", "import", str(logs / "ground_truth" / "key_objects.yaml"), "--date",
                DAY.isoformat(), warehouse=roots[name], check=True)
    run_awh("nightly", "--date", DAY.isoformat(), "--inbox", str(logs),
            warehouse=roots["cli"], check=True)

    home = tmp_path / "airflow"
    env = _airflow_env(home)
    migrate = subprocess.run([sys.executable, "-m", "airflow", "db", "migrate"],
                             capture_output=True, text=True, env=env, timeout=600)
    assert migrate.returncode == 0, migrate.stderr[-2000:]
    script = textwrap.dedent(f"""
        import pendulum
        from airflow.dag_processing.dagbag import DagBag
        dag = DagBag(dag_folder={str(DAGS)!r}).dags["activity_warehouse_nightly"]
        run = dag.test(logical_date=pendulum.datetime(2026, 12, 8, 2, tz="UTC"),
                       run_conf={{"warehouse": {str(roots["airflow"])!r},
                                  "inbox": {str(logs)!r}}})
        print("state", run.state)
    """)
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                            env=env, timeout=600, cwd=PROJECT_ROOT)
    assert result.returncode == 0, result.stderr[-3000:]
    assert "state success" in result.stdout, (result.stdout + result.stderr)[-3000:]
    cli, airflow = Warehouse(roots["cli"]), Warehouse(roots["airflow"])
    for table in NIGHT_TABLES:
        assert airflow.partitions(table) == [DAY], table
        assert (airflow.partition_files(table, DAY)[0].read_bytes()
                == cli.partition_files(table, DAY)[0].read_bytes()), table
