"""`python -m tisph validate`: the validation table as code.

Each row is one run of a scene against an exact result: the scene's summary.json carries the measured value,
the exact value and the relative error (the scenes compute them, docs/equations.md tag A); the row adds the
source of the exact value and a stated bound. The table is printed and written as OUT/validate.json and
OUT/validate.md; the exit code is 1 when a row exceeds its bound or its run failed, 2 on bad input.

--quick runs coarse, short versions of the rows (a few minutes on two cores; the test suite runs it) with
bounds for those resolutions; the full table is in docs/validation.md.
"""
from __future__ import annotations

import json
import os
import sys
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

from tisph.io.rundir import atomic_write
from tisph.model.params import InputError
from tisph.studies.jobs import last_line, provenance, recorded_run, tisph_process


@dataclass(frozen=True)
class Case:
    name: str
    scene: str
    dim: int
    res: float
    t_end: float
    quantity: str  # what is measured
    source: str  # the exact value and where it comes from
    measured: str  # summary.json key of the measured value
    exact: str | None  # summary.json key of the exact value (None: the row's `exact_value`)
    error: str  # summary.json key of the relative error (or of the drift, for conserved quantities)
    bound: float
    overrides: dict = field(default_factory=dict)
    exact_value: float | None = None
    options: tuple = ()  # further `run` options, e.g. ("--precision", "f32")

    def arguments(self) -> list:
        """The `python -m tisph run` arguments that define the case."""
        sets = sum((["--set", f"{k}={v}"] for k, v in self.overrides.items()), [])
        return ["run", self.scene, "--dim", str(self.dim), "--res", f"{self.res:g}", "--t-end", f"{self.t_end:g}",
                *sets, *self.options]

    def command(self, out: Path) -> list:
        return [*self.arguments(), "--out", str(out), "--no-render", "--quiet"]


COUETTE = "exact start-up Fourier series (tisph/scenes/couette.py)"
LAPLACE = "Young-Laplace jump (d - 1) alpha / R"
VISCOUS_MODE = "linear viscous two-fluid mode-2 frequency (tisph/scenes/drops.py: capillary_mode_2d)"
SURFACE_DIFFUSION_2D = "k^2 D_s / R^2 (mode k on a circle)"
SURFACE_DIFFUSION_3D = "l (l + 1) D_s / R^2 (Legendre mode l on a sphere)"
SURFACTANT = {"gamma0": 1, "Pe_s": 10, "beta": 1 / 3, "alpha_hat_ratio": 1.5}


def rows(quick: bool) -> list[Case]:
    """The table. Bounds: the errors measured at these resolutions with a margin of about 1.5-2 (the values
    measured are in docs/validation.md's table; quick: 3D surface diffusion at R/dx = 6 is 7.4 % slow, the band is
    only ~2 particles thick there; the surface-diffusion error grows with the mode, ~(k h)^2: 0.03 %, 0.8 %,
    1.7 % for k = 2, 3, 4 at R/dx = 20, and on the sphere 2.0 % and 5.4 % for l = 2, 3 at R/dx = 10); the
    Laplace jump's bound is the goal of <= 1 % at R/dx >= 20 in 2D and >= 10 in 3D. The 2D drop starts from a
    lattice whose interface particles rearrange for t ~ 5-10 (the jump rises from 0.981 at t = 1 to
    0.997-1.006 after t = 6 at R/dx = 20), so the full row averages t in [5, 10]."""
    q = quick
    return [
        Case("couette-2d", "couette", 2, 10, 0.5, "L2 error of u_x(z), t = 0.5", COUETTE, "profile_l2_error",
             None, "profile_l2_error", 6e-3, exact_value=0.0),
        Case("couette-3d-mirror", "couette", 3, 10, 0.125, "L2 error of u_x(z), t = 0.125, y mirror planes",
             COUETTE, "profile_l2_error", None, "profile_l2_error", 6e-3,
             {"Lx": 1, "Ly": 0.5, "Lz": 2}, exact_value=0.0),
        Case("couette-layered", "couette", 2, 10, 0.4, "L2 error, two layers, lambda = 10, t = 0.4",
             "piecewise-linear steady profile", "steady_l2_error", None, "steady_l2_error", 1.5e-2,
             {"Lz": 1, "viscosity_ratio": 10}, exact_value=0.0),
        Case("static-drop-2d", "static_drop", 2, 10 if q else 20, 1.0 if q else 10.0,
             "Laplace jump, time mean over the second half", LAPLACE, "laplace_dp", "laplace_dp_exact",
             "laplace_rel_error", 0.015 if q else 0.01),
        *([] if q else [Case("static-drop-2d-long", "static_drop", 2, 15, 50.0,
                             "Laplace jump, long run, mean over t in [25, 50]", LAPLACE, "laplace_dp",
                             "laplace_dp_exact", "laplace_rel_error", 0.015)]),
        Case("static-drop-3d", "static_drop", 3, 6 if q else 10, 0.5 if q else 1.5,
             "Laplace jump, time mean over the second half", LAPLACE, "laplace_dp", "laplace_dp_exact",
             "laplace_rel_error", 0.015 if q else 0.01),
        Case("oscillating-drop-2d", "oscillating_drop", 2, 10 if q else 20, 8.0,
             "mode-2 frequency, La = 1000", VISCOUS_MODE, "frequency", "frequency_viscous",
             "frequency_viscous_rel_error", 0.02),
        *[Case(f"surface-diffusion-2d-k{k}", "surfactant_diffusion", 2, 10 if q else 20, 0.5 / k,
               f"decay rate of the mode k = {k}", SURFACE_DIFFUSION_2D, "decay_rate", "decay_rate_exact",
               "decay_rate_rel_error", bound, {"mode": k})
          for k, bound in (((2, 0.02),) if q else ((2, 0.01), (3, 0.015), (4, 0.03)))],
        *[Case(f"surface-diffusion-3d-l{l}", "surfactant_diffusion", 3, 6 if q else 10, 0.5 / l,
               f"decay rate of the mode l = {l}", SURFACE_DIFFUSION_3D, "decay_rate", "decay_rate_exact",
               "decay_rate_rel_error", bound, {"mode": l})
          for l, bound in (((2, 0.1),) if q else ((2, 0.03), (3, 0.08)))],
        Case("surfactant-mass-3d-shear", "shear_drop", 3, 5 if q else 8, 0.5 if q else 2.0,
             "relative change of sum m_s, drop in shear, Pe_s = 10, f64", "conserved (P11 pair form)",
             "surfactant_mass_rel_drift", None, "surfactant_mass_rel_drift", 1e-12,
             {"half_y": "true", **SURFACTANT}, exact_value=0.0),
    ]


def finished_run(out: Path, case: Case) -> dict | None:
    """The summary of an earlier run of exactly this case in `out` (same command line), else None."""
    recorded = recorded_run(out)
    if recorded is None:
        return None
    words, summary = recorded
    arguments = case.arguments()
    same = (words[:words.index("--out")] if "--out" in words else words)[-len(arguments):] == arguments
    return summary if same and summary.get("status") == "ok" else None


def run_case(case: Case, work: Path, threads: int, reuse: bool = False) -> dict:
    """One row: its run (or, with reuse, an earlier identical run in the same folder) against the bound."""
    out = work / case.name
    row = {"case": case.name, "scene": case.scene, "dim": case.dim, "res": case.res, "t_end": case.t_end,
           "overrides": case.overrides, "quantity": case.quantity, "source": case.source, "bound": case.bound,
           "command": " ".join(["python -m tisph", *case.arguments()])}
    summary = finished_run(out, case) if reuse else None
    if summary is None:
        proc = tisph_process(case.command(out), threads)
        summary_path = out / "summary.json"
        if proc.returncode != 0 or not summary_path.exists():
            return {**row, "status": f"failed (exit {proc.returncode}): {last_line(proc)}", "passed": False}
        summary = json.loads(summary_path.read_text())
    row["wall_s"] = summary["wall_s"]
    error = abs(float(summary[case.error]))
    exact = case.exact_value if case.exact is None else float(summary[case.exact])
    return {**row, "status": summary["status"], "measured": float(summary[case.measured]), "exact": exact,
            "error": error, "passed": summary["status"] == "ok" and error <= case.bound}


def markdown(results: list, quick: bool) -> str:
    head = "| case | quantity | R/dx | measured | exact (source) | error | bound | pass | wall s |"
    lines = [f"tisph validate{' --quick' if quick else ''}", "", head, "|" + "---|" * 9]
    for r in results:
        if "error" not in r:
            lines.append(f"| {r['case']} | {r['quantity']} | {r['res']:g} | – | {r['source']} | – | {r['bound']:.2g} | "
                         f"**{r['status']}** | – |")
            continue
        lines.append(f"| {r['case']} | {r['quantity']} | {r['res']:g} | {r['measured']:.6g} | {r['exact']:.6g} "
                     f"({r['source']}) | {r['error']:.2e} | {r['bound']:.2g} | {'yes' if r['passed'] else '**NO**'} | "
                     f"{r['wall_s']:.0f} |")
    return "\n".join(lines) + "\n"


def validate(quick: bool, only: str | None, out: str, jobs: int, reuse: bool = False) -> int:
    cases = rows(quick)
    if only:
        wanted = only.split(",")
        unknown = [w for w in wanted if w not in {c.name for c in cases}]
        if unknown:
            raise InputError(f"--only {unknown[0]}: allowed case names {', '.join(c.name for c in cases)}")
        cases = [c for c in cases if c.name in wanted]
    if jobs < 1:
        raise InputError(f"--jobs {jobs}: allowed an integer >= 1")
    out_dir = Path(out)
    work = out_dir / "runs"
    work.mkdir(parents=True, exist_ok=True)
    threads = 1 if jobs > 1 else max(1, os.cpu_count() or 1)
    with ThreadPoolExecutor(jobs) as pool:
        results = list(pool.map(lambda c: run_case(c, work, threads, reuse), cases))
    table = markdown(results, quick)
    record = {**provenance("python -m tisph"), "quick": quick, "passed": all(r["passed"] for r in results),
              "rows": results}
    atomic_write(out_dir / "validate.json", json.dumps(record, indent=2) + "\n")
    atomic_write(out_dir / "validate.md", table)
    print(table)
    failed = [r["case"] for r in results if not r["passed"]]
    if failed:
        print(f"validate: {len(failed)} row(s) outside their bound or failed: {', '.join(failed)}", file=sys.stderr)
        return 1
    print(f"validate: all {len(results)} rows within their bounds; wrote {out_dir / 'validate.json'}")
    return 0
