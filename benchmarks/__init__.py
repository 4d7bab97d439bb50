"""Benchmarks of every stage. Run one as `python -m benchmarks.<stage>`; they print only."""
