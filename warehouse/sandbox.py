"""A DuckDB connection confined to reading the warehouse, for any query a person writes.

Two locks, each covering what the other cannot:

- **The engine's own sandbox** (:func:`confine`): external access off except for the lake, the
  run ledger and whatever directories a user opened on purpose (``allowed_directories``), no
  extension installed or auto-loaded, no spilling to a temporary directory, and the
  configuration locked so that no statement can undo any of it. DuckDB then refuses to read a
  file anywhere else, whatever function or syntax asks for it.
- **Only statements that read** (:func:`check_statements`): DuckDB's sandbox cannot tell a read
  of an allowed directory from a write into it, so every statement must be a query (``SELECT``,
  ``WITH``, ``FROM``, ``VALUES``, ``DESCRIBE``, ``SHOW``, ``SUMMARIZE``) or an ``EXPLAIN`` of one,
  as DuckDB's own parser and tokenizer classify it. ``EXPLAIN ANALYZE`` runs its statement, so
  the statement it wraps is checked the same way. ``COPY``, ``EXPORT``, ``ATTACH``, ``INSTALL``,
  ``LOAD``, ``SET``, ``PRAGMA``, ``CALL`` and every statement that changes anything are refused
  before anything runs.

The catalog itself is opened read-only.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import duckdb

from warehouse.errors import WarehouseError

_QUERY_TYPES = {duckdb.StatementType.SELECT}
_WHY = {
    "COPY": "it writes or reads files outside the catalog's views",
    "EXPORT": "it writes files",
    "ATTACH": "it opens or creates another database",
    "DETACH": "it changes the session's databases",
    "LOAD": "it installs or loads an extension",
    "SET": "it changes the session's settings, which are locked",
    "PRAGMA": "it runs a pragma, which can change settings or touch files",
    "CALL": "it calls a procedure, which can change settings or touch files",
    "MULTI": "DuckDB runs it as several statements, some of which create objects (PIVOT "
             "without an IN list does); name the pivoted values with IN (...)",
}


class QueryRefusedError(WarehouseError):
    """A statement a read-only query may not run; says which and why, in one line."""

    def __init__(self, statement_type: str, reason: str | None = None) -> None:
        self.statement_type = statement_type
        why = reason or _WHY.get(statement_type, "it would change the warehouse")
        article = "an" if statement_type[:1] in "AEIOU" else "a"
        super().__init__(f"refused {article} {statement_type} statement: {why}; `awh sql` only "
                         "reads (the lake is written by awh's stages alone)")


class OutsideTheWarehouseError(WarehouseError):
    """A query that asked for a file the sandbox does not open."""

    def __init__(self, detail: str) -> None:
        super().__init__(f"refused to touch a file outside the warehouse: {detail}; `awh sql` "
                         "reads the lake and the catalog only (pass --allow-files DIR to read "
                         "the files of DIR too)")


def _explained(text: str) -> str | None:
    """The statement an ``EXPLAIN [ANALYZE] [(options)]`` wraps, or None if ``text`` is no
    such statement, found with DuckDB's own tokenizer (comments and casing handled)."""
    every = duckdb.tokenize(text)
    ends = [pos for pos, _ in every[1:]] + [len(text)]
    tokens = [(pos, text[pos:end].strip()) for (pos, kind), end in zip(every, ends, strict=True)
              if kind != duckdb.token_type.comment]
    words = [word for _, word in tokens]
    if not words or words[0].upper() != "EXPLAIN":
        return None
    i = 1
    if i < len(words) and words[i] == "(":
        depth = 0
        while i < len(words):
            depth += words[i].count("(") - words[i].count(")")
            i += 1
            if depth <= 0:
                break
    if i < len(words) and words[i].upper() == "ANALYZE":
        i += 1
    return text[tokens[i][0]:] if i < len(tokens) else ""


def check_statements(sql: str) -> list[str]:
    """The statements of ``sql``, each of which only reads; else raise.

    Raises :class:`QueryRefusedError` for any statement that is neither a query nor an
    ``EXPLAIN`` of one, and ``duckdb.Error`` for text DuckDB cannot parse.
    """
    statements = duckdb.extract_statements(sql)
    for statement in statements:
        _check(statement)
    return [statement.query for statement in statements]


def _check(statement: duckdb.Statement) -> None:
    if statement.type in _QUERY_TYPES:
        return
    if statement.type == duckdb.StatementType.EXPLAIN:
        inner = _explained(statement.query)
        if inner is None or not inner.strip():
            raise QueryRefusedError("EXPLAIN", "its statement could not be read")
        for wrapped in duckdb.extract_statements(inner):
            _check(wrapped)
        return
    raise QueryRefusedError(statement.type.name)


def confine(con: duckdb.DuckDBPyConnection, readable: Sequence[Path]) -> None:
    """Lock ``con`` to reading files under ``readable`` (directories) and nothing else."""
    dirs = [str(Path(d).absolute()).rstrip("/") + "/" for d in readable]
    con.execute("SET allowed_directories = ?", [dirs])
    con.execute("SET temp_directory = ''")
    con.execute("SET autoinstall_known_extensions = false")
    con.execute("SET autoload_known_extensions = false")
    con.execute("SET allow_community_extensions = false")
    con.execute("SET enable_external_access = false")
    con.execute("SET lock_configuration = true")
