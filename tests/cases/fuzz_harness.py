"""Fuzz harness for the CLI's bad-input contract (run by ``test_fuzz.py`` in a subprocess).

``python tests/cases/fuzz_harness.py BASE WORK SEED``: BASE is a finished run's folder with a
checkpoint, WORK an empty folder (the harness's working directory).  Each mutation is a
command line (with the files it needs written under WORK/m<i>/) run through
``gpfem_fenicsx.cli.main`` in this process with stderr captured and a 30 s alarm.  Prints one
JSON line per mutation: label, exit code, stderr, files created outside its folder, and the
exception type if one escaped.
"""

from __future__ import annotations

import contextlib
import io
import json
import random
import shutil
import signal
import sys
import traceback
from pathlib import Path

CASE = "verification/hencky_compression"

NUMERIC_KEYS = ["material.E", "material.nu", "mesh.size", "loading.steps", "solver.atol",
                "solver.rtol", "solver.max_iterations", "loading.max_cuts", "loading.growth",
                "output.fields_every", "geometry.width", "geometry.height", "stabilization",
                "loading.max_plastic_increment"]  # fmt: skip
BAD_NUMBERS = ["nan", "-inf", "inf", "1e400", "abc", "", "[1, 2]", "-1", "0x", "1,5"]
BAD_KEYS = ["material.Xyz", "a.b.c", "loading.dirichlet.99.value", "..", "material..E",
            "material.E.x", "=1", "loading.dirichlet.-1.value", "geometry", "name.x",
            "__class__", "material.__dict__", "solver.", ".solver",
            "loading.dirichlet.x"]  # fmt: skip
EXPRESSION_PARTS = ["__import__('os')", "sqrt", "pi(1)", "1/0", "9**9**9", "lambda t: t",
                    "[1]", "{}", "t if t else 0", "open('f')", "exp(1e6 * t)", "log(-t)",
                    "t.real", "'s'", "x @ y", "minimum(t)", "abs(t, t)", "(t)(t)", "t +",
                    "sin(" * 250 + "t" + ")" * 250, "-" * 12000 + "t",
                    "+".join(["t"] * 12000), "t / (t - t)", "sqrt(-1 - t)",
                    "unknown_name"]  # fmt: skip


def mutations(base: Path, work: Path, seed: int):
    """(label, argv, setup) triples; ``setup(folder)`` writes the mutation's files."""
    rng = random.Random(seed)
    out = []
    for key in NUMERIC_KEYS:
        for value in rng.sample(BAD_NUMBERS, 3):
            out.append((f"value {key}={value!r}", ["validate", CASE, "--set", f"{key}={value}"],
                        None))  # fmt: skip
    for key in BAD_KEYS:
        out.append((f"key {key!r}", ["validate", CASE, "--set", f"{key}=1"], None))
    for part in EXPRESSION_PARTS:
        for index in (0, 1):
            out.append((f"expression {index} {part[:30]!r}",
                        ["validate", CASE, "--set", f"loading.dirichlet.{index}.value={part}"],
                        None))  # fmt: skip
    toml = (base / "case.toml").read_text()
    body = toml.split("\n", 2)[2]  # without the script and run-id lines

    def case_file(text: bytes | str):
        def setup(folder: Path):
            data = text.encode() if isinstance(text, str) else text
            (folder / "case.toml").write_bytes(data)
        return setup

    spoiled_tomls = {
        "invalid utf-8": b"\xff\xfe\x00name = 1\n",
        "truncated": body[: len(body) // 2] + "\n[material\n",
        "wrong type": body.replace("E = ", "E = \"soft\" #", 1),
        "unknown table": body + "\n[bogus]\nx = 1\n",
        "path header": f"# resolved case, from {work / 'evil.py'}\n" + body,
        "foreign case": "# resolved case, from case no/such_case, sha256 " + "0" * 64 + "\n" + body,
        "changed script": toml.split("sha256 ")[0] + "sha256 " + "1" * 64 + "\n" + body,
        "empty": "",
        "binary": bytes(range(256)),
        "array for table": "material = [1, 2]\n" + body,
        "bad name": body.replace('name = "', 'name = "../', 1),
        "huge number": body.replace("E = ", "E = 1e999 #", 1),
    }
    for label, text in spoiled_tomls.items():
        out.append((f"case file {label}", ["validate", "{folder}/case.toml"], case_file(text)))
        rerun = ["run", "{folder}/case.toml", "--out", "{folder}/out"]
        out.append((f"run case file {label}", rerun, case_file(text)))

    def spoiled_run(spoil):
        def setup(folder: Path):
            shutil.copytree(base, folder, dirs_exist_ok=True)
            spoil(folder, rng)
        return setup

    def truncate(name):
        def spoil(folder, rng):
            path = folder / name
            data = path.read_bytes()
            path.write_bytes(data[: rng.randrange(0, max(len(data) - 1, 1))])
        return spoil

    def scramble(name):
        def spoil(folder, rng):
            path = folder / name
            data = bytearray(path.read_bytes())
            for _ in range(20):
                data[rng.randrange(len(data))] = rng.randrange(256)
            path.write_bytes(bytes(data))
        return spoil

    def edit_run_json(change):
        def spoil(folder, rng):
            import h5py

            with h5py.File(folder / "checkpoint.h5", "r+") as f:
                run = {**json.loads(f.attrs["run"]), "format": int(f.attrs["format"])}
                change(run)
                f.attrs["format"] = run.pop("format")
                f.attrs["run"] = json.dumps(run)
        return spoil

    def edit_h5(change):
        def spoil(folder, rng):
            import h5py

            with h5py.File(folder / "checkpoint.h5", "r+") as f:
                change(f)
        return spoil

    checkpoint_spoils = {
        "truncated state": truncate("checkpoint.h5"),
        "scrambled state": scramble("checkpoint.h5"),
        "no step": edit_run_json(lambda r: r.pop("step")),
        "no run id": edit_run_json(lambda r: r.pop("run_id")),
        "other run id": edit_run_json(lambda r: r.update(run_id="0" * 32)),
        "format 1": edit_run_json(lambda r: r.update(format=1)),
        "step mismatch": edit_run_json(lambda r: r.update(step=r["step"] + 1)),
        "not an object": edit_run_json(lambda r: (r.clear(), r.update(format=4))),
        "no checkpoint": lambda folder, rng: (folder / "checkpoint.h5").unlink(),
        "checkpoint is a folder": lambda folder, rng: ((folder / "checkpoint.h5").unlink(),
                                                       (folder / "checkpoint.h5").mkdir()),
        "no particles": edit_h5(lambda f: f.__delitem__("points")),
        "run state not text": edit_h5(lambda f: f.attrs.__setitem__("run", 3)),
        "no case.toml": lambda folder, rng: (folder / "case.toml").unlink(),
        "truncated history": truncate("history.csv"),
        "scrambled history": scramble("history.csv"),
        "truncated series": truncate("fields/solution.pvd"),
        "series of another kind": lambda folder, rng: (folder / "fields" / "solution.pvd")
        .write_text('<VTKFile><Collection><DataSet timestep="x"/></Collection></VTKFile>'),
    }  # fmt: skip
    for label, spoil in checkpoint_spoils.items():
        out.append((f"resume {label}", ["resume", "{folder}"], spoiled_run(spoil)))
    results_spoils = {
        "truncated history": truncate("history.csv"),
        "scrambled history": scramble("history.csv"),
        "empty history": lambda folder, rng: (folder / "history.csv").write_text(""),
        "truncated summary": truncate("summary.json"),
        "summary a list": lambda folder, rng: (folder / "summary.json").write_text("[1]"),
        "no history": lambda folder, rng: (folder / "history.csv").unlink(),
        "scrambled case": scramble("case.toml"),
    }
    for label, spoil in results_spoils.items():
        out.append((f"replot {label}", ["replot", "{folder}"], spoiled_run(spoil)))

    def a_file(folder: Path):
        (folder / "file").write_text("x")

    out += [
        ("out is a file", ["run", CASE, "--out", "{folder}/file"], a_file),
        ("out under a file", ["run", CASE, "--out", "{folder}/file/sub"], a_file),
        ("out holds a run", ["run", CASE, "--out", "{folder}"], spoiled_run(lambda f, r: None)),
        ("replot an empty folder", ["replot", "{folder}"], None),
        ("resume an empty folder", ["resume", "{folder}"], None),
        ("replot a missing folder", ["replot", "{folder}/missing"], None),
        ("resume a changed material", ["resume", "{folder}", "--set", "material.E=1"],
         spoiled_run(lambda f, r: None)),
        ("unknown case", ["run", "no/such/case", "--out", "{folder}/o"], None),
        ("name escapes results", ["run", CASE, "--set", "name=../../x"], None),
        ("absolute name", ["run", CASE, "--set", f"name={work}/x"], None),
        ("material-test nan", ["material-test", "--model", "tresca", "--path", "simple_shear",
                               "--to", "nan", "--out", "{folder}/mt"], None),
    ]  # fmt: skip
    return out


class _TimeoutError(Exception):
    pass


def _alarm(signum, frame):
    raise _TimeoutError()


def _tree(root: Path) -> set[str]:
    return {str(p.relative_to(root)) for p in root.rglob("*")}


def main() -> None:
    base, work, seed = Path(sys.argv[1]), Path(sys.argv[2]), int(sys.argv[3])
    import os

    os.chdir(work)
    from gpfem_fenicsx.cli import main as cli

    signal.signal(signal.SIGALRM, _alarm)
    for i, (label, argv, setup) in enumerate(mutations(base, work, seed)):
        folder = work / f"m{i:03d}"
        folder.mkdir()
        if setup is not None:
            setup(folder)
        before = _tree(work)
        argv = [a.replace("{folder}", str(folder)) for a in argv]
        err, escaped, code = io.StringIO(), None, None
        signal.alarm(30)
        try:
            with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
                code = cli(argv)
        except _TimeoutError:
            escaped = "timeout"
        except SystemExit as stop:
            code = stop.code
        except BaseException as exc:  # a traceback reaching the user
            escaped = f"{type(exc).__name__}: {exc}; {traceback.format_exc(limit=3)}"
        finally:
            signal.alarm(0)
        outside = sorted(p for p in _tree(work) - before if not p.startswith(folder.name))
        print(json.dumps({"label": label, "argv": argv[:2], "code": code,
                          "stderr": err.getvalue(), "outside": outside,
                          "escaped": escaped}), flush=True)  # fmt: skip


if __name__ == "__main__":
    main()
