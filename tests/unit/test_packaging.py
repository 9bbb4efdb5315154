"""A non-editable install carries the case scripts and finds them by name from anywhere."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

from tests.conftest import ROOT


def test_a_wheel_installs_the_cases_and_finds_them_from_any_directory(tmp_path):
    source = tmp_path / "source"  # a copy: setuptools builds in the source tree
    source.mkdir()
    for name in ("pyproject.toml", "README.md"):
        shutil.copy(ROOT / name, source / name)
    shutil.copytree(ROOT / "gpfem_fenicsx", source / "gpfem_fenicsx",
                    ignore=shutil.ignore_patterns("__pycache__"))  # fmt: skip
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation",
                    "-q", "-w", str(tmp_path / "wheel"), str(source)], check=True,
                   capture_output=True)  # fmt: skip
    wheel = next((tmp_path / "wheel").glob("*.whl"))
    shipped = set(zipfile.ZipFile(wheel).namelist())
    cases = ROOT / "gpfem_fenicsx" / "cases"
    expected = {f"gpfem_fenicsx/cases/{p.relative_to(cases).as_posix()}"
                for p in cases.rglob("*") if p.is_file() and "__pycache__" not in p.parts}
    assert expected and expected <= shipped, sorted(expected - shipped)
    target = tmp_path / "site"
    subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target",
                    str(target), str(wheel)], check=True, capture_output=True)  # fmt: skip
    probe = ("import gpfem_fenicsx, gpfem_fenicsx.case as c; print(gpfem_fenicsx.__file__); "
             "print(sorted(c.list_cases()))")
    env = {k: v for k, v in os.environ.items() if k != "GPFEM_CASES"}
    env["PYTHONPATH"] = str(target)
    out = subprocess.run([sys.executable, "-c", probe], cwd=tmp_path, env=env, check=True,
                         capture_output=True, text=True).stdout.splitlines()  # fmt: skip
    assert out[0].startswith(str(target))
    assert "strip_footing" in out[1] and "verification/lame_from_file" in out[1]


def test_gpfem_compile_writes_the_package_bytecode(tmp_path):
    """An editable install has no bytecode of the package and PYTHONDONTWRITEBYTECODE (set on
    the development machines) keeps Python from writing it: ``gpfem compile`` writes it, so
    that a run does not compile the sources again.  A copy of the package stands in for it."""
    import importlib.util

    from gpfem_fenicsx import warmup

    package = tmp_path / "gpfem_fenicsx"
    shutil.copytree(Path(warmup.__file__).parent, package,
                    ignore=shutil.ignore_patterns("__pycache__"))  # fmt: skip
    copy = package / "warmup.py"
    spec = importlib.util.spec_from_file_location("warmup_copy", copy)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    assert not Path(importlib.util.cache_from_source(str(copy))).exists()
    assert module.write_bytecode()
    for source in package.rglob("*.py"):
        assert Path(importlib.util.cache_from_source(str(source))).is_file(), source
