"""The lake on disk: table registry, partitions, atomic writes, lock, run ledger, catalog."""
