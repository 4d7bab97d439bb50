"""The nightly run as an Airflow 3 DAG: one task per stage of ``awh nightly`` (DESIGN §11).

Install: put this file in Airflow's DAGs folder (or point ``dags_folder`` at this project's
``dags/``), in an environment where ``activity-warehouse`` is installed, and set the Airflow
Variables ``awh_warehouse`` and ``awh_inbox`` (or pass them as DAG params when triggering).

Each run covers one day: the partition date is the start of the data interval of a daily
schedule at 02:00 UTC (a ``CronDataIntervalTimetable``: in Airflow 3 a plain "@daily" has a
zero-length interval), so the run at 02:00 on the 8th processes the 7th. ``catchup`` runs
missed days in order (a backfill); one run at a time, and each night's model task waits for
the previous night's (``depends_on_past``), because tonight's model starts from last night's
snapshot. The project is imported inside the tasks only, so the DAG file parses fast.
"""

from __future__ import annotations

import datetime as dt

import pendulum
from airflow.sdk import Variable, dag, task
from airflow.timetables.interval import CronDataIntervalTimetable

DEFAULT_ARGS = {
    "retries": 2,
    "retry_delay": dt.timedelta(minutes=5),
    "retry_exponential_backoff": True,
    "max_retry_delay": dt.timedelta(hours=1),
}


def _paths(params: dict) -> tuple[str, str | None]:
    warehouse = params.get("warehouse") or Variable.get("awh_warehouse", default=None)
    if not warehouse:
        raise ValueError("no warehouse: set the Airflow Variable awh_warehouse or the DAG "
                         "param 'warehouse'")
    inbox = params.get("inbox") or Variable.get("awh_inbox", default=None)
    return warehouse, inbox


def _stage(stage: str, data_interval_start: pendulum.DateTime, params: dict) -> dict:
    from pipeline.nightly import run_stage

    warehouse, inbox = _paths(params)
    rows = run_stage(warehouse, stage, data_interval_start.date(), inbox)
    return {"stage": stage, "date": data_interval_start.date().isoformat(), "rows": rows}


@dag(
    dag_id="activity_warehouse_nightly",
    description="Robot logs of a day into activities: ingest, encode, learn, report.",
    schedule=CronDataIntervalTimetable("0 2 * * *", timezone="UTC"),
    start_date=pendulum.datetime(2026, 12, 1, tz="UTC"),
    catchup=True,
    max_active_runs=1,
    default_args=DEFAULT_ARGS,
    params={"warehouse": "", "inbox": ""},
    tags=["activity-warehouse"],
)
def activity_warehouse_nightly():
    @task
    def ingest(data_interval_start=None, params=None) -> dict:
        return _stage("ingest", data_interval_start, params)

    @task
    def objects(_previous: dict, data_interval_start=None, params=None) -> dict:
        # Learns the night's key-object map when the configuration uses learned objects.
        return _stage("objects", data_interval_start, params)

    @task
    def transform(_previous: dict, data_interval_start=None, params=None) -> dict:
        return _stage("transform", data_interval_start, params)

    @task(depends_on_past=True)
    def model(_previous: dict, data_interval_start=None, params=None) -> dict:
        return _stage("model", data_interval_start, params)

    @task
    def activities(_previous: dict, data_interval_start=None, params=None) -> dict:
        return _stage("activities", data_interval_start, params)

    @task
    def report(_previous: dict, data_interval_start=None, params=None) -> dict:
        return _stage("report", data_interval_start, params)

    @task
    def catalog(_previous: dict, data_interval_start=None, params=None) -> dict:
        return _stage("catalog", data_interval_start, params)

    catalog(report(activities(model(transform(objects(ingest()))))))


activity_warehouse_nightly()
