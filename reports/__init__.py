"""Reproducible HTML reports and figures, rendered from SQL over the catalog."""
