"""``gpfem bench cases``: run every case script at its defaults, store what a user will see.

For each case of ``gpfem list``: its status, steps, serial wall time on this machine and the
plots it writes, stored in ``references/cases.json`` (with the machine and the commit).  The
README's table of cases is generated from that file (``gpfem docs``), so the run times it
quotes were measured, not typed.
"""

from __future__ import annotations

import json
import platform
import subprocess
from pathlib import Path

CASES_FILE = Path(__file__).resolve().parents[2] / "references" / "cases.json"


def _machine() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def run_cases(out: Path, only: list[str] | None = None) -> Path:
    """Run the cases (all, or ``only``) serially into ``out/<name>``; update the file."""
    from gpfem_fenicsx.case import CaseError, list_cases, load_case
    from gpfem_fenicsx.simulation import run_case

    names = list(list_cases())
    unknown = sorted(set(only or ()) - set(names))
    if unknown:
        raise CaseError("--problem", f"unknown case {unknown[0]!r} (gpfem list)")
    stored = stored_cases()
    for name in only or names:
        print(f"{name} ...", flush=True)
        folder = out / name.replace("/", "_")
        result = run_case(load_case(name), folder)
        summary = result.summary
        plots = sorted(p.name for p in (folder / "plots").glob("*.png"))
        stored[name] = {
            "status": summary.get("status"),
            "steps": summary.get("steps"),
            "wall_time": round(float(summary.get("wall_time", 0.0)), 1),
            "plots": plots,
        }
        print(f"  {stored[name]['status']}, {stored[name]['wall_time']} s", flush=True)
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                            text=True, cwd=CASES_FILE.parent.parent).stdout.strip()  # fmt: skip
    data = {"commit": commit, "machine": _machine(), "ranks": 1,
            "cases": dict(sorted(stored.items()))}  # fmt: skip
    CASES_FILE.write_text(json.dumps(data, indent=1) + "\n")
    return CASES_FILE


def stored_cases() -> dict:
    """The stored entries by case name (empty if the file does not exist)."""
    if not CASES_FILE.is_file():
        return {}
    return json.loads(CASES_FILE.read_text())["cases"]


def stored_machine() -> str:
    """The machine the stored times were measured on."""
    return json.loads(CASES_FILE.read_text())["machine"] if CASES_FILE.is_file() else "?"


def duration(seconds: float) -> str:
    """A run time as a person says it: under 1 s, 8 s, 2.5 min, 1.2 h."""
    if seconds < 1:
        return "under 1 s"
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 5400:
        return f"{seconds / 60:.1f} min".replace(".0 min", " min")
    return f"{seconds / 3600:.1f} h"
