"""Material-kernel benchmark: Gauss-point updates per second, and error against step size.

1. Throughput (one core, stress + tangent, batches of N points): every model, elastic and
   plastic regimes, explicit, IMPLEX and implicit (backward Euler).  "Plastic" points start
   from a yielded state with a rotated, anisotropic b^e and take a non-proportional plastic
   step; "plane strain" points take a simple-shear step from plane-strain yield (``_states``).
2. Error against step size: an undrained triaxial test of the seed's CPT clay to eps_a = 5 %
   and a Tresca simple shear to gamma = 2 %, each in N equal steps, with each integration;
   error of q at the end (and its maximum along the path) against a 4000-step explicit
   reference with STOL = 1e-8; wall time of the whole path.

Writes ``benchmarks/results/material_kernels_{throughput,error}.csv`` and ``.png`` and
prints markdown tables.  Usage: ``.venv/bin/python benchmarks/material_kernels.py [--quick]``.
"""

from __future__ import annotations

import argparse
import csv
import time
from pathlib import Path

import numpy as np

from gpfem_fenicsx.case.schema import CamClay, Hencky, Tresca, VonMises
from gpfem_fenicsx.material_test import run_material_test
from gpfem_fenicsx.materials import bind

OUT = Path(__file__).parent / "results"
#: explicit Sloan substepping, IMPLEX, backward-Euler return in principal log strains
INTEGRATIONS = ("explicit", "implex", "implicit")
CPT_CLAY = dict(kappa_star=0.016, lambda_star=0.1, alpha=23.5, G0=400e3, p0=10e3, M=1.0,
                sigma_v0=57.5e3, sigma_h0=28.9e3, pc0=70e3)  # fmt: skip
SPECS = {
    "hencky": Hencky(E=1e4, nu=0.3),
    "von_mises": VonMises(E=1e4, nu=0.3, Su=10.0),
    "tresca": Tresca(E=1e4, nu=0.3, Su=10.0),
    "cam_clay": CamClay(**CPT_CLAY),
}


def _with(spec, **changes):
    new = type(spec)(**{**spec.__dict__, **changes})
    new.validate()
    return new


def _run(m, f, h):
    n = f.shape[0]
    s, t, ht = np.zeros((n, 4)), np.zeros((n, 4, 5)), np.zeros_like(h)
    tic = time.perf_counter()
    bad = m.kernel(f, h, m.parameters, s, t, ht)
    return time.perf_counter() - tic, bad, ht


def _yielded(m, n, f_step):
    h = m.initial_history(n)
    for _ in range(12):
        h = _run(m, np.tile(f_step, (n, 1)), h)[2]
    return h


def _states(m, n, rng):
    """Regimes as (name, f, history) batches.

    Elastic; plastic, a non-proportional step from a state yielded in shear with a vertical
    compression (near the triaxial corner for Tresca); plane strain, a simple-shear step from
    a state yielded in plane-strain simple shear (the footing's regime: Tresca's flat side).
    """
    base = np.array([1.0, 0.0, 0.0, 1.0, 1.0])
    jitter = rng.standard_normal((n, 5))
    regimes = [("elastic", base + 1e-6 * jitter, m.initial_history(n))]
    if m.name != "hencky":
        f_plastic = np.array([1.0005, 0.0008, -0.0003, 0.9993, 1.0001]) + 1e-5 * jitter
        regimes.append(("plastic", f_plastic, _yielded(m, n, [1.0, 4e-3, 0.0, 0.998, 1.0])))
        in_plane = jitter.copy()
        in_plane[:, 4] = 0.0
        f_shear = np.array([1.0, 8e-4, 0.0, 1.0, 1.0]) + 1e-5 * in_plane
        regimes.append(("plane strain", f_shear, _yielded(m, n, [1.0, 4e-3, 0.0, 1.0, 1.0])))
    return regimes


def throughput(n: int) -> list[dict]:
    rng = np.random.default_rng(0)
    rows = []
    for name, spec in SPECS.items():
        for integration in INTEGRATIONS if name != "hencky" else ("-",):
            m = bind(spec if integration == "-" else _with(spec, integration=integration))
            regimes = _states(m, n, rng)
            _run(m, regimes[0][1][:10], regimes[0][2][:10])  # compile
            for regime, f, h in regimes:
                best = min(_run(m, f, h)[0] for _ in range(3))
                _, bad, ht = _run(m, f, h)
                plastic = int(np.sum(ht[:, 4] != h[:, 4])) if name != "hencky" else 0
                rows.append({"model": name, "integration": integration, "regime": regime,
                             "points": n, "plastic_points": plastic, "failed": int(bad),
                             "updates_per_s": n / best})  # fmt: skip
                print(f"  {name:10s} {integration:8s} {regime:12s} {n / best:12.4g} /s")
    return rows


PATH_TESTS = {
    "cam_clay undrained triaxial": (SPECS["cam_clay"], "undrained_triaxial", 0.05),
    "tresca simple shear": (_with(SPECS["tresca"], Su=10.0), "simple_shear", 0.02),
}


def error_vs_steps(steps_list) -> list[dict]:
    rows = []
    for label, (spec, path, target) in PATH_TESTS.items():
        ref = run_material_test(_with(spec, tolerance=1e-8), path, [target], 4000)
        ref_q = ref["q"]
        grid = ref[next(iter(ref))]
        for integration in INTEGRATIONS:
            s = _with(spec, integration=integration)
            run_material_test(s, path, [target], 2)  # compile
            for n in steps_list:
                tic = time.perf_counter()
                r = run_material_test(s, path, [target], n)
                wall = time.perf_counter() - tic
                x = r[next(iter(r))]
                q_ref = np.interp(x, grid, ref_q)
                scale = abs(ref_q[-1])
                rows.append({"test": label, "integration": integration, "steps": n,
                             "final_error": abs(r["q"][-1] - ref_q[-1]) / scale,
                             "max_error": float(np.max(np.abs(r["q"] - q_ref))) / scale,
                             "wall_time_s": wall})  # fmt: skip
                print(
                    f"  {label:28s} {integration:8s} {n:5d} final {rows[-1]['final_error']:.3e}"
                    f" max {rows[-1]['max_error']:.3e}  {wall:.3g} s"
                )
    return rows


def _write(rows: list[dict], name: str) -> Path:
    OUT.mkdir(parents=True, exist_ok=True)
    path = OUT / f"{name}.csv"
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    return path


def _markdown(rows: list[dict]) -> str:
    keys = list(rows[0])
    lines = ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    for r in rows:
        cells = [f"{v:.3g}" if isinstance(v, float) else str(v) for v in r.values()]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _plots(thr: list[dict], err: list[dict]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 4))
    labels = [f"{r['model']}\n{r['integration']}\n{r['regime']}" for r in thr]
    ax.bar(range(len(thr)), [r["updates_per_s"] for r in thr])
    ax.set_xticks(range(len(thr)), labels, fontsize=7)
    ax.set_yscale("log")
    ax.set_ylabel("Gauss-point updates / s (1 core)")
    ax.grid(True, axis="y", alpha=0.3)
    fig.tight_layout()
    fig.savefig(OUT / "material_kernels_throughput.png", dpi=120)
    plt.close(fig)
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for ax, test in zip(axes, PATH_TESTS, strict=True):
        for integration, color in zip(INTEGRATIONS, ("C0", "C1", "C2"), strict=True):
            sel = [r for r in err if r["test"] == test and r["integration"] == integration]
            steps = [r["steps"] for r in sel]
            ax.loglog(steps, [max(r["max_error"], 1e-16) for r in sel], "o-", color=color,
                      label=f"{integration}: max along the path")  # fmt: skip
            ax.loglog(steps, [max(r["final_error"], 1e-16) for r in sel], "s--", color=color,
                      label=f"{integration}: at the end")  # fmt: skip
        ax.set_title(test)
        ax.set_xlabel("steps")
        ax.set_ylabel("relative error in q")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend()
    fig.tight_layout()
    fig.savefig(OUT / "material_kernels_error.png", dpi=120)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="small batches and few sizes")
    args = parser.parse_args()
    n = 2000 if args.quick else 20000
    steps = (5, 20, 80) if args.quick else (5, 10, 20, 40, 80, 160, 320)
    print("throughput")
    thr = throughput(n)
    print("error against step size")
    err = error_vs_steps(steps)
    _write(thr, "material_kernels_throughput")
    _write(err, "material_kernels_error")
    _plots(thr, err)
    print("\n" + _markdown(thr) + "\n\n" + _markdown(err))


if __name__ == "__main__":
    main()
