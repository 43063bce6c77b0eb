"""A run folder: the protocol ``train`` and ``understand`` share.

A run folder holds:

- ``run.json``: the run's settings and the command that started it (written once, at the start);
- ``log.csv``: one row per update (PPO) or epoch (the understanding network), appended and
  flushed row by row, so a crash keeps every finished row;
- ``last.pt``: the latest checkpoint, written after every row (what ``--resume`` continues from);
- ``best.pt``: the checkpoint with the best periodic test.

Everything is written atomically, and a row is logged only after its checkpoint: Ctrl-C or a kill
loses at most the update or epoch in progress.
"""
from __future__ import annotations

import csv
import io
import json
import math
import os
from contextlib import contextmanager
from pathlib import Path

from mirrorlab.core.checkpoint import RESUME_KEYS, atomic_save, atomic_write_text, load_checkpoint
from mirrorlab.core.errors import MirrorlabError


def read_log(path: str | Path) -> list[dict]:
    """The rows of a ``log.csv`` as dicts of floats (empty cells become NaN)."""
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    return [{k: (float(v) if v not in ("", None) else math.nan) for k, v in r.items()} for r in rows]


class RunLog:
    """``log.csv``, appended row by row and flushed, so a crash keeps every finished row.

    ``key`` is the column that counts progress ("frames" for PPO, "epoch" for
    the understanding network); resuming with ``keep_until`` drops the rows
    past the checkpoint (and a half-written last line).
    """

    def __init__(self, path: Path, columns: list[str], keep_until: int | None = None, key: str = "frames"):
        self.path = path
        self.columns = columns
        if keep_until is not None and path.exists():
            buf = io.StringIO()
            w = csv.DictWriter(buf, columns)
            w.writeheader()
            with open(path, newline="") as f:
                for row in csv.DictReader(f):
                    try:
                        if None not in row.values() and int(float(row[key])) <= keep_until:
                            w.writerow(row)
                    except (ValueError, TypeError):
                        break
            atomic_write_text(path, buf.getvalue())
        elif not path.exists():
            atomic_write_text(path, ",".join(columns) + "\n")
        self._file = open(path, "a", newline="")
        self._writer = csv.DictWriter(self._file, columns)

    def write(self, row: dict) -> None:
        self._writer.writerow({k: row.get(k, "") for k in self.columns})
        self._file.flush()
        os.fsync(self._file.fileno())

    def close(self) -> None:
        self._file.close()


class RunFolder:
    """The folder ``out`` of a new run, or of one resumed from its ``last.pt``.

    ``resume``: continue the run in ``out`` (its ``last.pt`` must exist and match ``expect``, a dict of
    checkpoint entries and their required values); otherwise ``out`` must not hold a run yet.
    :attr:`resumed` is the checkpoint resumed from, or None.
    """

    def __init__(self, out: str | Path, resume: bool, expect: dict | None = None):
        self.path = Path(out)
        self.last, self.best = self.path / "last.pt", self.path / "best.pt"
        self.resumed: dict | None = None
        self.log: RunLog | None = None
        if resume:
            if not self.last.exists():
                raise MirrorlabError(f"cannot resume: {self.last} does not exist (start the run without --resume)")
            self.resumed = load_checkpoint(self.last, expect)
            if not all(k in self.resumed for k in RESUME_KEYS):
                raise MirrorlabError(f"cannot resume: {self.last} is a shipped checkpoint, without the optimiser's "
                                     f"and the random generators' state: resume the run folder under runs/ that made it")
        elif self.last.exists():
            raise MirrorlabError(f"{self.path} already holds a run: add --resume to continue it, or choose another "
                                 f"--out")
        self.path.mkdir(parents=True, exist_ok=True)

    def start(self, record: dict, columns: list[str], key: str, done: int) -> RunLog:
        """Write ``run.json`` (a new run only) and open the log, kept up to progress ``done`` of column
        ``key`` when resumed (a new run starts a new log: there is no last.pt to go with an old one)."""
        if self.resumed is None:
            atomic_write_text(self.path / "run.json", json.dumps(record, indent=2) + "\n")
            (self.path / "log.csv").unlink(missing_ok=True)
        self.log = RunLog(self.path / "log.csv", columns, keep_until=done if self.resumed is not None else None,
                          key=key)
        return self.log

    def save_last(self, checkpoint: dict) -> None:
        atomic_save(checkpoint, self.last)

    def save_best(self, checkpoint: dict) -> None:
        atomic_save(checkpoint, self.best)

    @contextmanager
    def running(self, what: str, where):
        """Run the loop inside: Ctrl-C says how to resume (``where()``: how far it got, ``what``: the unit a
        checkpoint holds, "update" or "epoch"); the log is closed whatever happens."""
        try:
            yield
        except KeyboardInterrupt:
            print(f"interrupted {where()}; {self.last} holds the last finished {what}: continue with the same "
                  f"command and --resume")
            raise
        finally:
            if self.log is not None:
                self.log.close()
