"""Reproducible HTML reports and figures, rendered from SQL over the catalog."""

# Modules: ``figures`` (matplotlib -> PNG bytes), ``html`` (escaping, tables, the page),
# ``words`` (codewords in plain English), ``daily`` (a night's report), ``experiments`` (ours
# beside the paper's), ``index`` (every report), ``context`` (settings, provenance, SQL) and
# ``errors``. ``pipeline.reporting`` writes them under ``<warehouse>/reports/``.
