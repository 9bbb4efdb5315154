"""Fuzz the bad-input contract: over 150 generated mutations of keys, values, expressions,
case files, checkpoints and folders (``fuzz_harness.py``) each end with exit 2 or 3, one
``error:`` line on stderr, no traceback, no hang (30 s each) and no file outside the
mutation's own folder."""

import json
import subprocess
import sys
from pathlib import Path

from tests.conftest import ROOT, gpfem

HARNESS = Path(__file__).with_name("fuzz_harness.py")


def test_every_mutation_is_refused_with_one_line(tmp_path):
    base, work = tmp_path / "base", tmp_path / "work"
    res = gpfem("run", "verification/hencky_compression", "--out", str(base),
                "--set", "loading.steps=2", "--set", "output.checkpoint_every=1")  # fmt: skip
    assert res.returncode == 0, res.stderr
    work.mkdir()
    done = subprocess.run([sys.executable, str(HARNESS), str(base), str(work), "1"],
                          cwd=ROOT, capture_output=True, text=True, timeout=900)  # fmt: skip
    assert done.returncode == 0, done.stderr[-2000:]
    results = [json.loads(line) for line in done.stdout.splitlines()]
    assert len(results) >= 150
    failures = []
    for r in results:
        lines = r["stderr"].strip().splitlines()
        if not (r["code"] in (2, 3) and len(lines) == 1 and lines[0].startswith("error: ")
                and not r["outside"] and r["escaped"] is None):  # fmt: skip
            escaped = (r["escaped"] or "")[:200]
            failures.append(f"{r['label']}: exit {r['code']}, stderr {r['stderr'][:200]!r}, "
                            f"outside {r['outside'][:3]}, escaped {escaped}")  # fmt: skip
    assert not failures, "\n".join(failures)
    assert not (work / "results").exists()  # nothing written under the working directory
