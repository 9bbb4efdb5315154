"""history.csv, summary.json and case.toml, written by rank 0."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

from gpfem_fenicsx.case.convert import to_dict
from gpfem_fenicsx.case.loader import source_header
from gpfem_fenicsx.case.toml_io import dumps


class HistoryWriter:
    """One CSV row per converged step, flushed at once so a crash keeps what was done."""

    def __init__(self, path: Path, rank: int):
        self.path = path
        self.rank = rank
        self.rows: list[dict] = []
        self._file = None
        self._writer = None

    def write(self, row: dict) -> None:
        """Append a row (every rank keeps it in memory; rank 0 writes it)."""
        self.rows.append(dict(row))
        if self.rank != 0:
            return
        if self._writer is None:
            self._file = open(self.path, "w", newline="")
            self._writer = csv.DictWriter(self._file, fieldnames=list(row))
            self._writer.writeheader()
        self._writer.writerow({k: _fmt(v) for k, v in row.items()})
        self._file.flush()

    def resume(self, rows: list[dict]) -> None:
        """Start from an earlier run's rows: history.csv is rewritten with them (a resume)."""
        self.rows = []
        if self.rank == 0 and self._file is not None:
            self._file.close()
        self._file = self._writer = None
        for row in rows:
            self.write(row)

    def close(self) -> None:
        """Close the file."""
        if self._file is not None:
            self._file.close()
            self._file = None


def read_history(path: Path) -> list[dict]:
    """The rows of a history.csv back as dicts of floats (ints for whole-number columns)."""
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    out = []
    for row in rows:
        parsed = {}
        for key, text in row.items():
            try:
                parsed[key] = int(text)
            except ValueError:
                parsed[key] = float(text)
        out.append(parsed)
    return out


def _fmt(value):
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, bool):
        return int(value)
    return value


def _clean(obj):
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    return obj


def write_summary(path: Path, summary: dict, rank: int) -> None:
    """summary.json (non-finite numbers as null)."""
    if rank == 0:
        path.write_text(json.dumps(_clean(summary), indent=2) + "\n")


def write_case(path: Path, case, script: Path | None, rank: int,
               run_id: str | None = None) -> None:  # fmt: skip
    """The resolved case as TOML (rerunnable with ``gpfem run DIR/case.toml``).

    Its first line names the case script and its content hash (``loader.source_header``),
    so the script's hooks are found again among the project's cases, never at a path; a
    comment line ``# run <id>`` identifies the run (its checkpoints carry the same id).
    """
    if rank == 0:
        header = source_header(script) if script is not None and script.suffix == ".py" else ""
        if run_id is not None:
            header += f"{RUN_ID_HEADER}{run_id}\n"
        path.write_text(header + dumps(to_dict(case)) + "\n")


RUN_ID_HEADER = "# run "


def read_run_id(path: Path) -> str | None:
    """The run id a ``case.toml`` records (None: none, or no readable file)."""
    try:
        with open(path, encoding="utf-8") as fh:
            for _ in range(2):
                line = fh.readline()
                if line.startswith(RUN_ID_HEADER):
                    return line[len(RUN_ID_HEADER) :].strip()
    except (OSError, UnicodeDecodeError):
        return None
    return None


def write_columns(path: Path, columns: dict) -> Path:
    """CSV of equal-length columns (header = names), full precision."""
    path.parent.mkdir(parents=True, exist_ok=True)
    names = list(columns)
    with open(path, "w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(names)
        for i in range(len(columns[names[0]]) if names else 0):
            writer.writerow([_fmt(float(columns[n][i])) for n in names])
    return path
