"""The nightly run as an Airflow 3 DAG: one task per stage of ``awh nightly`` (DESIGN §11).

Install: put this file in Airflow's DAGs folder (or point ``dags_folder`` at this project's
``dags/``), in an environment where ``activity-warehouse`` is installed, and set the Airflow
Variables ``awh_warehouse`` and ``awh_inbox`` (or pass them as DAG params when triggering).

Each run covers one day of the warehouse's time zone (``warehouse.time_zone``): the last local
day that had ended when the run's data interval ended (:func:`pipeline.nightly.night_date`).
The schedule is daily at 02:00 in ``$AWH_TIME_ZONE`` (UTC when unset; set it to the warehouse's
zone so that nights start two hours after local midnight) with a
``CronDataIntervalTimetable`` (in Airflow 3 a plain "@daily" has a zero-length interval), so
the run at 02:00 on the 8th processes the 7th. Whatever the schedule's zone, a local day that
has not ended is never processed. ``catchup`` runs
missed days in order (a backfill); one run at a time, and each night's model task waits for
the previous night's (``depends_on_past``), because tonight's model starts from last night's
snapshot. The project is imported inside the tasks only, so the DAG file parses fast.
"""

from __future__ import annotations

import datetime as dt
import os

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


SCHEDULE_TIME_ZONE = os.environ.get("AWH_TIME_ZONE", "UTC")


def _stage(stage: str, data_interval_end: pendulum.DateTime, params: dict) -> dict:
    from pipeline.nightly import run_stage, scheduled_night

    warehouse, inbox = _paths(params)
    date = scheduled_night(warehouse, data_interval_end)
    rows = run_stage(warehouse, stage, date, inbox)
    return {"stage": stage, "date": date.isoformat(), "rows": rows}


@dag(
    dag_id="activity_warehouse_nightly",
    description="Robot logs of a day into activities: ingest, encode, learn, report.",
    schedule=CronDataIntervalTimetable("0 2 * * *", timezone=SCHEDULE_TIME_ZONE),
    start_date=pendulum.datetime(2026, 12, 1, tz=SCHEDULE_TIME_ZONE),
    catchup=True,
    max_active_runs=1,
    default_args=DEFAULT_ARGS,
    params={"warehouse": "", "inbox": ""},
    tags=["activity-warehouse"],
)
def activity_warehouse_nightly():
    @task
    def ingest(data_interval_end=None, params=None) -> dict:
        return _stage("ingest", data_interval_end, params)

    @task
    def objects(_previous: dict, data_interval_end=None, params=None) -> dict:
        # Learns the night's key-object map when the configuration uses learned objects.
        return _stage("objects", data_interval_end, params)

    @task
    def refine(_previous: dict, data_interval_end=None, params=None) -> dict:
        # Refines the night's joints with a pose model when the configuration names one.
        return _stage("refine", data_interval_end, params)

    @task
    def transform(_previous: dict, data_interval_end=None, params=None) -> dict:
        return _stage("transform", data_interval_end, params)

    @task(depends_on_past=True)
    def model(_previous: dict, data_interval_end=None, params=None) -> dict:
        return _stage("model", data_interval_end, params)

    @task
    def activities(_previous: dict, data_interval_end=None, params=None) -> dict:
        return _stage("activities", data_interval_end, params)

    @task
    def report(_previous: dict, data_interval_end=None, params=None) -> dict:
        return _stage("report", data_interval_end, params)

    @task
    def catalog(_previous: dict, data_interval_end=None, params=None) -> dict:
        return _stage("catalog", data_interval_end, params)

    catalog(report(activities(model(transform(refine(objects(ingest())))))))


activity_warehouse_nightly()
