"""People querying with `awh sql` while a night is rerun and a source ingested again.

Reruns write the same data, so every answer a reader gets must be the clean one: a reader that
failed, or saw a partition or a source missing part-way, shows up as another answer.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

from warehouse.lake import Warehouse

from ..conftest import PROJECT_ROOT, run_awh
from .conftest import day

DAY = day(0)
QUERY = ("SELECT (SELECT count(*) FROM skeleton_joints) AS joints, "
         "(SELECT count(*) FROM poses) AS poses, "
         "(SELECT sum(count) FROM codeword_counts) AS words, "
         "(SELECT count(*) FROM activities a JOIN observations o USING (obs_id)) AS activities")

# A reader: `awh sql` over and over, in this process, until the stop file appears; one JSON
# line per answer (exit status, what it printed, its error line).
_READER = """
import contextlib, io, json, sys
from pathlib import Path
from pipeline.cli import main

root, query, stop, out = sys.argv[1:]
with open(out, "w") as lines:
    while not Path(stop).exists():
        printed, errors = io.StringIO(), io.StringIO()
        with contextlib.redirect_stdout(printed), contextlib.redirect_stderr(errors):
            status = main(["--warehouse", root, "sql", query, "--format", "json"])
        lines.write(json.dumps({"status": status, "out": printed.getvalue(),
                                "err": errors.getvalue()}) + "\\n")
        lines.flush()
"""


def _answer(root: Path) -> str:
    return run_awh("sql", QUERY, "--format", "json", warehouse=root, check=True).stdout


def test_readers_survive_a_night_rerun_and_a_forced_ingest(history, logs,
                                                          tmp_path: Path) -> None:
    root = tmp_path / "wh"
    shutil.copytree(history["night0"].root, root, symlinks=True)
    clean = _answer(root)
    warehouse = Warehouse(root)
    poses_before = warehouse.partition_dir("poses", DAY).stat().st_ino
    [log_file] = sorted(logs.rglob("*.mcap"))[:1]

    stop = tmp_path / "stop"
    env = {**os.environ, "PYTHONPATH": str(PROJECT_ROOT)}
    env.pop("AWH_WAREHOUSE", None)
    readers = [subprocess.Popen([sys.executable, "-c", _READER, str(root), QUERY, str(stop),
                                 str(tmp_path / f"reader{k}.jsonl")], cwd=PROJECT_ROOT, env=env)
               for k in range(2)]
    try:
        run_awh("nightly", "--date", DAY, "--inbox", str(logs), warehouse=root, check=True)
        run_awh("ingest", "--force", str(log_file), warehouse=root, check=True)
    finally:
        stop.touch()
        for reader in readers:
            reader.wait(timeout=120)

    # The rerun did replace the partitions, and the forced ingest the source's files.
    assert warehouse.partition_dir("poses", DAY).stat().st_ino != poses_before
    assert any((root / ".retired").glob("*.raw_files.*"))  # its row first, then its files
    answers = [json.loads(line) for k in range(2)
               for line in (tmp_path / f"reader{k}.jsonl").read_text().splitlines()]
    assert len(answers) > 4  # the readers did run across the writes
    failed = [a for a in answers if a["status"] != 0 or a["out"] != clean]
    assert failed == [], failed[:3]
    assert _answer(root) == clean
