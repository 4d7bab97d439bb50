"""The reader fuzzer behind ``python -m benchmarks.fuzz`` and ``tests/ingest/test_fuzz.py``."""
