"""Airflow DAGs: thin wrappers that call `pipeline`."""
