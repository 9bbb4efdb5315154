"""Output and results folders: checked before any work, never mixed, never a source of code.

Every refusal is exit 2 with one line on stderr and no traceback.
"""

import os
import shutil

import pytest

from gpfem_fenicsx.output.checkpoint import FORMAT
from tests.conftest import ROOT, gpfem

CASE = "verification/hencky_compression"
QUICK = ["--set", "loading.steps=2"]


def one_line_error(res, *fragments) -> str:
    """The stderr of a refused command: exit 2, one line, no traceback, naming the fragments."""
    assert res.returncode == 2, res.stdout + res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), res.stderr
    for fragment in fragments:
        assert fragment in lines[0], lines[0]
    return lines[0]


@pytest.fixture(scope="module")
def finished_run(tmp_path_factory):
    """One short run with a checkpoint every step (copied by the tests that spoil it)."""
    out = tmp_path_factory.mktemp("run") / "hencky"
    res = gpfem("run", CASE, "--out", str(out), *QUICK, "--set", "output.checkpoint_every=1")
    assert res.returncode == 0, res.stderr
    return out


def copy_of(run, tmp_path):
    target = tmp_path / "copy"
    shutil.copytree(run, target)
    return target


def test_an_out_that_is_a_file_or_under_one_is_refused(tmp_path):
    a_file = tmp_path / "file"
    a_file.write_text("not a folder")
    line = one_line_error(gpfem("run", CASE, "--out", str(a_file)), "is a file")
    assert line.startswith(f"error: --out: {a_file} is a file")
    line = one_line_error(gpfem("run", CASE, "--out", str(a_file / "sub")), "a file")
    assert line.startswith(f"error: --out: {a_file / 'sub'} lies under {a_file}")
    assert a_file.read_text() == "not a folder"


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_a_read_only_out_is_refused(tmp_path):
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        line = one_line_error(gpfem("run", CASE, "--out", str(locked / "run")))
        assert line.startswith("error: --out: cannot create")
        line = one_line_error(gpfem("run", CASE, "--out", str(locked)))
        assert line == f"error: --out: {locked} is not writable"
    finally:
        locked.chmod(0o700)


@pytest.mark.skipif(not os.path.isdir("/sys/kernel"), reason="needs Linux sysfs")
def test_an_out_that_cannot_be_created_is_refused():
    """sysfs refuses a new folder even to root (the read-only test needs a non-root user)."""
    line = one_line_error(gpfem("run", CASE, "--out", "/sys/gpfem_results"))
    assert line.startswith("error: --out: cannot create /sys/gpfem_results")


def test_a_folder_with_an_earlier_run_is_refused_and_force_replaces_it(finished_run, tmp_path):
    out = copy_of(finished_run, tmp_path)
    (out / "notes.txt").write_text("the user's own file")
    one_line_error(gpfem("run", CASE, "--out", str(out), *QUICK), "holds an earlier run",
                   "--force")  # fmt: skip
    res = gpfem("run", CASE, "--out", str(out), *QUICK, "--force")
    assert res.returncode == 0, res.stderr
    assert not (out / "checkpoint.h5").exists()  # the old run's checkpoint went with it
    assert (out / "notes.txt").read_text() == "the user's own file"


def test_resume_refuses_a_checkpoint_of_another_run(finished_run, tmp_path):
    """A run's checkpoint copied into the folder of another run (same case, same settings)."""
    other = tmp_path / "other"
    assert gpfem("run", CASE, "--out", str(other), *QUICK).returncode == 0
    shutil.copy(finished_run / "checkpoint.h5", other / "checkpoint.h5")
    one_line_error(gpfem("resume", str(other)), "belongs to another run")


def test_a_checkpoint_write_killed_midway_leaves_the_previous_one(finished_run, tmp_path,
                                                                   monkeypatch):  # fmt: skip
    """Killed while writing (``checkpoint.h5.new`` half written): ``checkpoint.h5`` is the
    previous complete checkpoint, and the run resumes from it."""
    from gpfem_fenicsx.compat import MPI

    import h5py

    from gpfem_fenicsx.output.checkpoint import load_checkpoint, save_checkpoint

    out = copy_of(finished_run, tmp_path)
    found = load_checkpoint(out / "checkpoint.h5", MPI.COMM_SELF)

    def killed(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(h5py.Group, "create_dataset", killed)
    with pytest.raises(KeyboardInterrupt):
        save_checkpoint(out / "checkpoint.h5", found.cloud, found.run, 0)
    monkeypatch.undo()
    assert (out / "checkpoint.h5.new").is_file()
    assert load_checkpoint(out / "checkpoint.h5", MPI.COMM_SELF).run == found.run
    res = gpfem("resume", str(out))
    assert res.returncode == 0, res.stderr
    assert "completed" in res.stdout + res.stderr


@pytest.mark.parametrize("spoil", ["truncated", "run state", "run state keys", "format"])
def test_a_spoiled_checkpoint_is_refused_with_one_line(finished_run, tmp_path, spoil):
    import h5py

    out = copy_of(finished_run, tmp_path)
    path = out / "checkpoint.h5"
    if spoil == "truncated":
        data = path.read_bytes()
        path.write_bytes(data[: len(data) // 2])
        fragment = "checkpoint.h5 cannot be read"
    else:
        with h5py.File(path, "r+") as f:
            if spoil == "run state":
                f.attrs["run"] = '{"step"'
            elif spoil == "run state keys":
                f.attrs["run"] = '{"step": 2}'
            else:
                f.attrs["format"] = FORMAT - 1
        fragment = {"run state": "not valid JSON", "run state keys": "lacks run_id",
                    "format": f"format {FORMAT - 1}, this version reads {FORMAT}"}[spoil]
    one_line_error(gpfem("resume", str(out)), fragment)


@pytest.mark.parametrize("spoil", ["history", "summary", "case"])
def test_replot_of_a_spoiled_folder_is_refused_with_one_line(finished_run, tmp_path, spoil):
    out = copy_of(finished_run, tmp_path)
    if spoil == "history":
        text = (out / "history.csv").read_text()
        (out / "history.csv").write_text(text[: len(text) - 40])
        fragment = "history.csv"
    elif spoil == "summary":
        (out / "summary.json").write_text('{"steps": 2, "status"')
        fragment = "summary.json cannot be read"
    else:
        (out / "case.toml").write_bytes(b"\xff\xfe not utf-8")
        fragment = "not a UTF-8 text file"
    line = one_line_error(gpfem("replot", str(out)))
    assert line.startswith("error: ") and fragment in line


def test_a_truncated_final_state_is_a_one_line_error(tmp_path):
    """What replot hands the final-state hooks (the CPT's and the sampler's profiles)."""
    from gpfem_fenicsx.case import CaseError
    from gpfem_fenicsx.output.snapshot import StateSnapshot
    from gpfem_fenicsx.simulation import _read_results

    state = tmp_path / "final_state.npz"
    state.write_bytes(b"PK\x03\x04 truncated")
    with pytest.raises(CaseError, match=r"final_state\.npz cannot be read"):
        _read_results(state, StateSnapshot.load)


def test_a_results_folder_never_runs_code(finished_run, tmp_path):
    """case.toml names its script by case name and content hash, looked up only among the
    project's cases: a path in the header, a script shipped in the folder (even as
    cases/<name>.py beside it) or a changed script is refused and nothing is imported."""
    out = copy_of(finished_run, tmp_path)
    marker = tmp_path / "pwned"
    evil = f"import pathlib\npathlib.Path({str(marker)!r}).write_text('ran')\n"
    (out / "evil.py").write_text(evil)
    lines = (out / "case.toml").read_text().splitlines(keepends=True)
    assert lines[0].startswith("# resolved case, from case verification/hencky_compression, ")
    # an older header: a path
    old_header = f"# resolved case, from {out / 'evil.py'}\n"
    (out / "case.toml").write_text(old_header + "".join(lines[1:]))
    for command in (["replot", str(out)], ["run", str(out / "case.toml"), "--out",
                                           str(tmp_path / "rerun")]):  # fmt: skip
        one_line_error(gpfem(*command), "does not name a case")
    # a case of that name shipped inside the folder, with the hash of the shipped file
    import hashlib

    shipped = out / "cases" / "verification"
    shipped.mkdir(parents=True)
    (shipped / "evil_case.py").write_text(evil)
    digest = hashlib.sha256(evil.encode()).hexdigest()
    header = f"# resolved case, from case verification/evil_case, sha256 {digest}\n"
    (out / "case.toml").write_text(header + "".join(lines[1:]))
    one_line_error(gpfem("replot", str(out)), "not among the project's cases")
    one_line_error(gpfem("replot", str(out), cwd=out), "not among the project's cases")
    # the project's own case, but another version of it
    real = lines[0].rsplit("sha256 ", 1)[0] + "sha256 " + "0" * 64 + "\n"
    (out / "case.toml").write_text(real + "".join(lines[1:]))
    one_line_error(gpfem("replot", str(out)), "another version of case")
    assert not marker.exists()
    # the script given on the command line is used
    res = gpfem("replot", str(out), "--case", str(ROOT / "cases" / f"{CASE}.py"))
    assert res.returncode == 0, res.stderr


@pytest.mark.parametrize("name", ["../escaped", "/tmp/absolute", "a/b", ""])
def test_the_case_name_cannot_leave_results(name, tmp_path):
    one_line_error(gpfem("run", CASE, "--set", f"name={name}", cwd=tmp_path), "name:")
    assert not any(tmp_path.iterdir())


@pytest.mark.parametrize(
    ("expression", "fragment"),
    [
        ("9**9**9", "OverflowError"),
        ("1/0", "ZeroDivisionError"),
        ("t / (t - 0.5)", "fails at the sample points"),
        ("log(-1 - t)", "fails at the sample points"),
        ("sqrt", "is a function: call it"),
        ("pi(2)", "'pi' is not a function"),
        ("sqrt(1, 2)", "takes 1 argument"),
        ("(1)(2)", "is not a function"),
        ("x.real", "Attribute is not allowed"),
        ("'a'", "is not a number"),
        ("+".join(["t"] * 11000), "expression longer than"),
        ("+".join(["t"] * 3000), "nested too deeply"),
        ("-" * 15000 + "t", "nested too deeply"),
        ("sin(" * 300 + "t" + ")" * 300, "nested"),
    ],
)  # fmt: skip
def test_an_expression_is_checked_completely_at_validation(expression, fragment):
    res = gpfem("validate", CASE, "--set", f"loading.dirichlet.0.value={expression}", timeout=60)
    one_line_error(res, "loading.dirichlet.0.value", fragment)


def test_material_test_refuses_a_non_finite_target():
    res = gpfem("material-test", "--model", "tresca", "--path", "simple_shear", "--to", "nan")
    line = one_line_error(res)
    assert line.startswith("error: --to: the targets must be finite numbers")
