"""Headline results stored in the repository (``references/headline.json``), with tolerances.

Each headline run is a case with fixed overrides and the quantities read from its summary and
history.  The test suite reruns them and fails when a quantity moves beyond its tolerance;
``gpfem bench references`` prints measured against stored, and ``--update`` stores the
measured values (an intended change of the answer, to be explained in the commit).  The
README's tables of these numbers are generated from the stored file
(:func:`readme_block`), never typed.

Tolerances are relative.  The footing's Nc: 1 %, far above its solver tolerance (the
residual test at 1e-4 of the load moves Nc by about 1e-4) and below any change of method
worth noticing.  The CPT's cone resistance: 1 %.  The sampler's recovery ratio: 2 % (its
short run cuts steps, and the step sequence differs with round-off; 0.5 % seen between
1 and 2 ranks).  Terzaghi and Mandel have no remeshing: 1e-4 (their results agree to 1e-9 on
1, 2 and 3 ranks and across BLAS kernels).
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

REFERENCE_FILE = Path(__file__).resolve().parents[2] / "references" / "headline.json"
README = Path(__file__).resolve().parents[2] / "README.md"

#: the CI-sized runs of the CPT and the sampler (their tests run exactly these)
CPT_SHORT = (
    "parameters.penetration=0.01784", "loading.schedule.0.steps=8",
    "loading.schedule.0.duration=0.892", "mesh.size_near=0.006", "remeshing.min_size=0.006",
    "mesh.refine_boxes.0.size=0.006",
)  # fmt: skip
SAMPLER_SHORT = ("parameters.penetration=0.015", "parameters.mesh_factor=2", "loading.steps=15")


@dataclass(frozen=True)
class Quantity:
    """One stored number: its name, how to read it from (summary, history), its tolerance."""

    name: str
    read: Callable[[dict, list[dict]], float]
    tolerance: float


@dataclass(frozen=True)
class HeadlineRun:
    """A case with fixed overrides and the quantities stored from it."""

    key: str
    case: str
    overrides: tuple[str, ...]
    quantities: tuple[Quantity, ...]
    about: str


def _bearing_factor_at(depth_over_b: float):
    """Nc = F / (B Su) at z/B, interpolated in the footing's history (B = 1 m, Su = 1 kPa)."""

    def read(summary: dict, history: list[dict]) -> float:
        z = np.array([row["displacement"] for row in history])
        nc = np.array([row["force"] for row in history]) / 1.0e3
        if z[-1] < depth_over_b - 1e-9:
            return float("nan")  # the run stopped short of it
        return float(np.interp(depth_over_b, z, nc))

    return read


def _footing(key: str, condition: str, about: str) -> HeadlineRun:
    overrides = () if condition == "contact" else (f"parameters.footing={condition}",)
    quantities = tuple(
        Quantity(f"Nc(z/B={z:g})", _bearing_factor_at(z), 0.01) for z in (0.25, 0.5, 1.0)
    )
    return HeadlineRun(key, "strip_footing", overrides, quantities, about)


def _summary(*path: str):
    def read(summary: dict, history: list[dict]) -> float:
        value = summary
        for key in path:
            value = value[key]
        return float(value)

    return read


def _last(column: str):
    def read(summary: dict, history: list[dict]) -> float:
        return float(history[-1][column])

    return read


HEADLINE_RUNS = (
    _footing("footing_contact_smooth", "contact",
             "strip footing, x-coarse B/8, rigid smooth footing in contact (the default)"),
    _footing("footing_prescribed_rough", "prescribed",
             "strip footing, x-coarse B/8, prescribed base, rough (Kardani et al's condition)"),
    _footing("footing_prescribed_smooth", "prescribed_smooth",
             "strip footing, x-coarse B/8, prescribed base, smooth (only particles under it)"),
    HeadlineRun("cpt_short", "cpt", CPT_SHORT, (
        Quantity("qt (Pa) at the end", _last("qt"), 0.01),
        Quantity("pw u2 (Pa) at the end", _last("pw_u2"), 0.01),
    ), "CPTu, CI-sized run to 0.0178 m"),
    HeadlineRun("sampler_short", "sampler", SAMPLER_SHORT, (
        Quantity("total recovery ratio L/H", _summary("sampler", "total_recovery_ratio"), 0.02),
    ), "tube sampler D/t = 10, CI-sized run to 0.2 D"),
    HeadlineRun("terzaghi", "verification/terzaghi", (), (
        Quantity("RMS pw error / q at Tv = 0.2", _summary("reference", "computed"), 1e-4),
        Quantity("degree of consolidation at Tv = 0.2",
                 _summary("reference", "degree_of_consolidation"), 1e-4),
    ), "Terzaghi column, u-J-pw, 40 rows, 100 steps"),
    HeadlineRun("mandel", "verification/mandel", (), (
        Quantity("peak centre pw / p0", _summary("reference", "computed"), 1e-4),
    ), "Mandel's problem, u-J-pw"),
)  # fmt: skip
RUNS = {run.key: run for run in HEADLINE_RUNS}


def measure(key: str, summary: dict, history: list[dict]) -> dict[str, float]:
    """The quantities of headline run ``key`` read from one of its runs."""
    return {q.name: q.read(summary, history) for q in RUNS[key].quantities}


def stored() -> dict:
    """The stored references: {key: {quantity: {"value", "tolerance"}}}."""
    return json.loads(REFERENCE_FILE.read_text())["runs"]


def deviations(key: str, measured: dict[str, float]) -> list[str]:
    """One line per quantity of ``key`` outside its stored tolerance (empty: all within)."""
    reference = stored().get(key)
    if reference is None:
        return [f"{key}: no stored reference in {REFERENCE_FILE.name}"]
    out = []
    for name, value in measured.items():
        ref = reference.get(name)
        if ref is None:
            out.append(f"{key}: {name} has no stored reference")
            continue
        error = abs(value - ref["value"]) / max(abs(ref["value"]), 1e-300)
        if not error <= ref["tolerance"]:
            out.append(f"{key}: {name} = {value:.6g}, stored {ref['value']:.6g} "
                       f"(relative change {error:.2e} > {ref['tolerance']:g})")  # fmt: skip
    return out


def write(measured: dict[str, dict[str, float]], commit: str) -> Path:
    """Store measured values (every headline run's) with their tolerances."""
    runs = {}
    for run in HEADLINE_RUNS:
        entry = {"case": run.case, "overrides": list(run.overrides), "about": run.about}
        for q in run.quantities:
            entry[q.name] = {"value": measured[run.key][q.name], "tolerance": q.tolerance}
        runs[run.key] = entry
    REFERENCE_FILE.parent.mkdir(parents=True, exist_ok=True)
    text = json.dumps({"commit": commit, "runs": runs}, indent=1) + "\n"
    REFERENCE_FILE.write_text(text)
    return REFERENCE_FILE


def _values(entry: dict) -> dict[str, dict]:
    return {k: v for k, v in entry.items() if isinstance(v, dict)}


FOOTINGS = ("footing_contact_smooth", "footing_prescribed_rough", "footing_prescribed_smooth")
BLOCK_START = "<!-- generated from references/headline.json: footing -->"
BLOCK_END = "<!-- end of generated table -->"


def readme_block() -> str:
    """The README's table of the footing's stored Nc (``gpfem bench references --readme``)."""
    runs = stored()
    depths = list(_values(runs[FOOTINGS[0]]))
    lines = [BLOCK_START, "", "| footing (x-coarse B/8) | " + " | ".join(depths) + " |",
             "|---" * (len(depths) + 1) + "|"]  # fmt: skip
    for key in FOOTINGS:
        values = _values(runs[key])
        cells = [f"{values[d]['value']:.2f}" for d in depths]
        lines.append(f"| {runs[key]['about'].split(', ', 2)[-1]} | " + " | ".join(cells) + " |")
    lines += ["", BLOCK_END]
    return "\n".join(lines)


def readme_with_block(text: str) -> str:
    """README text with its generated footing table replaced by :func:`readme_block`."""
    start, end = text.index(BLOCK_START), text.index(BLOCK_END) + len(BLOCK_END)
    return text[:start] + readme_block() + text[end:]
