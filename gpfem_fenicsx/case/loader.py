"""Find and load case scripts (``cases/**/*.py``) or resolved case files (``case.toml``).

A case script defines ``case(**arguments) -> Case`` and may define
``reference(case, history) -> dict`` returning ``{"quantity", "computed", "reference",
"relative_error"}`` (plus any extra keys), which the driver writes to ``summary.json``.

Keyword arguments of ``case()`` are the script's geometry switches (a tube's D/t, a piston,
the penetration that sizes the mesh): ``--set parameters.<name>=value`` with a name among them
calls ``case(<name>=value)``, so everything derived from it is rebuilt, and the script records
the value in ``case.parameters``.
"""

from __future__ import annotations

import hashlib
import importlib.util
import inspect
import os
import re
import sys
import tomllib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType

from .convert import apply_overrides, from_dict, to_dict
from .errors import CaseError
from .schema import Case


@dataclass(frozen=True)
class LoadedCase:
    """A validated case and the script it came from (if any)."""

    case: Case
    source: Path
    reference: Callable | None = None
    #: optional ``results(case, history) -> dict`` merged into summary.json
    results: Callable | None = None
    #: optional ``plots(case, history, plots_dir)`` writing the case's own figures (rank 0)
    plots: Callable | None = None
    #: optional ``final(case, snapshot, history, plots_dir) -> dict`` (rank 0): profiles and
    #: contour plots from the final state (``output.snapshot.StateSnapshot``), merged into
    #: summary.json
    final: Callable | None = None
    #: optional ``headline(case, summary, out_dir) -> str``: the line a completed run ends
    #: with (the footing: Nc at the depth reached and the path of its plot)
    headline: Callable | None = None
    #: the case script the hooks come from: ``source`` itself, or the script a run's
    #: ``case.toml`` names in its header (None for a hand-written TOML)
    script: Path | None = None


#: the project's case scripts, installed with the package
PACKAGE_CASES = Path(__file__).resolve().parents[1] / "cases"
#: the optional functions of a case script (``LoadedCase``)
HOOKS = ("reference", "results", "plots", "final", "headline")


def case_directories() -> list[Path]:
    """Where case names are looked up: $GPFEM_CASES, ./cases, and the package's cases.

    The package's are ``gpfem_fenicsx/cases`` (installed with it; the checkout's ``cases/``
    is a link to them).
    """
    dirs = []
    if os.environ.get("GPFEM_CASES"):
        dirs += [Path(p) for p in os.environ["GPFEM_CASES"].split(os.pathsep)]
    dirs.append(Path.cwd() / "cases")
    dirs.append(PACKAGE_CASES)
    seen, out = set(), []
    for d in dirs:
        r = d.resolve()
        if r.is_dir() and r not in seen:
            seen.add(r)
            out.append(r)
    return out


def list_cases(roots: list[Path] | None = None) -> dict[str, Path]:
    """Case name (path under cases/ without .py) -> script path.

    ``roots``: where to look (default ``case_directories()``).
    """
    found: dict[str, Path] = {}
    for root in case_directories() if roots is None else roots:
        for path in sorted(root.rglob("*.py")):
            if path.name.startswith("_"):
                continue
            name = path.relative_to(root).with_suffix("").as_posix()
            found.setdefault(name, path)
    return found


def resolve(spec: str) -> Path:
    """A case script or TOML path (``.py`` optional), or a case name (or its unique last part)."""
    path = Path(spec)
    if path.is_file():
        return path.resolve()
    if path.with_suffix(".py").is_file():  # cases/verification/cook
        return path.with_suffix(".py").resolve()
    cases = list_cases()
    name = spec[:-3] if spec.endswith(".py") else spec
    if name.startswith("cases/"):
        name = name[len("cases/") :]
    if name in cases:
        return cases[name]
    short = [p for n, p in cases.items() if n.split("/")[-1] == name]
    if len(short) == 1:
        return short[0]
    known = ", ".join(cases) or "none found"
    raise CaseError("CASE", f"no case script or name {spec!r} (known: {known})")


def _import_script(path: Path) -> ModuleType:
    module_name = f"gpfem_case_{abs(hash(str(path)))}"
    spec = importlib.util.spec_from_file_location(module_name, path)
    if spec is None or spec.loader is None:
        raise CaseError("CASE", f"{path} is not a Python case script")
    module = importlib.util.module_from_spec(spec)
    sys.modules[module_name] = module
    try:
        spec.loader.exec_module(module)
    except CaseError:
        raise
    except Exception as err:
        raise CaseError(
            "CASE", f"{path.name} failed to load: {type(err).__name__}: {err}"
        ) from None
    return module


def _coerce_argument(name: str, text: str, default):
    """``text`` (from ``--set``) as the type of the argument's default."""
    try:
        if isinstance(default, bool):
            if text.lower() not in ("true", "false", "1", "0", "yes", "no"):
                raise ValueError
            return text.lower() in ("true", "1", "yes")
        if isinstance(default, int):
            return int(text)
        if isinstance(default, float):
            return float(text)
    except ValueError:
        kind = {bool: "true or false", int: "an integer"}.get(type(default), "a number")
        reason = f"expected {kind} (an argument of case()), got {text!r}"
        raise CaseError(f"parameters.{name}", reason) from None
    return text


def _case_arguments(function, overrides: list[str]) -> tuple[dict, list[str]]:
    """Split ``parameters.<name>`` overrides naming keyword arguments of ``case()``."""
    from .convert import parse_override

    signature = inspect.signature(function)
    arguments, rest = {}, []
    for text in overrides:
        key, value = parse_override(text)
        name = key[len("parameters.") :] if key.startswith("parameters.") else None
        param = signature.parameters.get(name) if name else None
        if param is None or param.default is inspect.Parameter.empty:
            rest.append(text)
            continue
        arguments[name] = _coerce_argument(name, value, param.default)
    return arguments, rest


def _refuse_fixed_keys(path: Path, module: ModuleType, overrides: list[str]) -> None:
    """Refuse overrides of the keys a script derives other quantities from.

    ``FIXED_KEYS``: key -> what the script computes from it when it builds the case (the
    closed-form reference, a prescribed motion); changed afterwards, those would be stale.
    """
    from .convert import parse_override

    fixed = getattr(module, "FIXED_KEYS", {})
    for text in overrides:
        key = parse_override(text)[0]
        for prefix, depends in fixed.items():
            if key == prefix or key.startswith(prefix + "."):
                raise CaseError(key, f"case {path.stem} computes {depends} from it when it "
                                "builds the case, so it cannot change with --set"
                                + _parameter_hint(module, key))  # fmt: skip


def _parameter_hint(module: ModuleType, key: str) -> str:
    """``; use parameters.<name>`` where the script's case() takes that quantity."""
    name = getattr(module, "FIXED_KEY_PARAMETERS", {}).get(key)
    return f"; use parameters.{name}" if name else ""


SOURCE_HEADER = "# resolved case, from "


def script_digest(path: Path) -> str:
    """SHA-256 of a case script's content (recorded in a run's ``case.toml``)."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def script_name(path: Path) -> str:
    """A script's case name: its path under the case directory holding it, else its stem."""
    path = Path(path).resolve()
    for root in case_directories():
        if root in path.parents:
            return path.relative_to(root).with_suffix("").as_posix()
    return path.stem


def source_header(script: Path) -> str:
    """First line of a run's ``case.toml``: the case script's name and content hash."""
    return f"{SOURCE_HEADER}case {script_name(script)}, sha256 {script_digest(script)}\n"


def _source_script(path: Path) -> Path | None:
    """The project's case script that wrote a run's ``case.toml`` (None: a hand-written TOML).

    The file is data: the script is looked up by the name in its first line among the
    project's cases (``gpfem list``; a ``cases/`` inside the TOML's own folder does not
    count), never at a path the file gives, and its content must hash to the recorded value.
    """
    try:
        with open(path, encoding="utf-8") as fh:
            first = fh.readline().strip()
    except UnicodeDecodeError:
        raise CaseError("CASE", f"{path} is not a UTF-8 text file") from None
    if not first.startswith(SOURCE_HEADER):
        return None
    match = re.fullmatch(r"case (\S+), sha256 ([0-9a-f]{64})", first[len(SOURCE_HEADER) :])
    if match is None:
        raise CaseError("CASE", f"{path}: its first line does not name a case and its hash "
                        "(an older run's file names a path): rerun the case by name, or "
                        "delete that line to run it without the script's outputs")  # fmt: skip
    name, digest = match.groups()
    folder = path.resolve().parent
    scripts = {}
    for root in case_directories():
        if root == folder or folder in root.parents:  # a cases/ shipped inside the folder
            continue
        for candidate in sorted(root.rglob("*.py")):
            if candidate.name.startswith("_"):
                continue
            scripts.setdefault(candidate.relative_to(root).with_suffix("").as_posix(), candidate)
    script = scripts.get(name)
    if script is None:
        raise CaseError("CASE", f"{path} was written by case {name!r}, which is not among "
                        "the project's cases (gpfem list)")  # fmt: skip
    if script_digest(script) != digest:
        raise CaseError("CASE", f"{path} was written by another version of case {name!r} "
                        f"({script} has changed since): rerun it, gpfem run {name}")  # fmt: skip
    return script


def load_case(spec: str, overrides: list[str] | None = None,
              script: str | Path | None = None) -> LoadedCase:  # fmt: skip
    """Load, override and validate a case; raise :class:`CaseError` on any bad input.

    ``script``: for a ``case.toml``, the case script whose hooks (outputs, plots) it runs
    with, given on the command line; by default the project's script its header names.
    """
    path = resolve(spec)
    hooks: dict[str, Callable | None] = dict.fromkeys(HOOKS)
    if path.suffix == ".toml":
        try:
            data = tomllib.loads(path.read_text(encoding="utf-8"))
        except UnicodeDecodeError:
            raise CaseError("CASE", f"{path} is not a UTF-8 text file") from None
        except tomllib.TOMLDecodeError as err:
            raise CaseError("CASE", f"{path.name} is not valid TOML: {err}") from None
        if script is not None:
            script = resolve(str(script))
            if script.suffix != ".py":
                raise CaseError("--case", f"{script} is not a Python case script")
        else:
            script = _source_script(path)
        if script is not None:  # a run's case.toml: its script's hooks (outputs, plots)
            module = _import_script(script)
            _refuse_fixed_keys(script, module, list(overrides or []))
            hooks = {name: getattr(module, name, None) for name in HOOKS}
    else:
        module = _import_script(path)
        if not callable(getattr(module, "case", None)):
            raise CaseError("CASE", f"{path.name} defines no function case()")
        arguments, overrides = _case_arguments(module.case, list(overrides or []))
        _refuse_fixed_keys(path, module, overrides)
        try:
            built = module.case(**arguments)
        except CaseError:
            raise
        except Exception as err:
            raise CaseError(
                "CASE", f"{path.name}: case() failed: {type(err).__name__}: {err}"
            ) from None
        if not isinstance(built, Case):
            raise CaseError("CASE", f"{path.name}: case() must return a Case")
        data = to_dict(built)
        script = path
        hooks = {name: getattr(module, name, None) for name in HOOKS}
    data = apply_overrides(data, list(overrides or []))
    return LoadedCase(case=from_dict(data), source=path, script=script, **hooks)
