"""The drop in shear's deformation against resolution: the observed order of convergence and the extrapolated D
(paper Fig. 2, clean, 3D half box by default).

Each resolution is one run of a preset to the same end time (`python -m tisph run --preset P --dim 3 --res N
--set half_y=true --t-end T --no-render`), or a run folder made before (--runs). D and the inclination are
window means (benchmarks/_common.tabulate, block standard errors). With h = 1/res (in R), the fit

    D(h) = D_inf + C h^p

by weighted least squares (scipy.optimize.curve_fit, sigma = the block standard errors) gives the order p and
the extrapolated D_inf; beside it, Richardson's D_inf from the two finest runs at p = 1 and at p = 2. With three
resolutions the fit is exact (no degree of freedom), with four or more its covariance gives the standard errors.
Either way, the 16-84 % range of p and D_inf over refits of D drawn from normal distributions with the block
standard errors (a fixed seed) says how far the window noise moves them.
Writes benchmarks/results/<name>.json (with the commit, the command and each run's command) and .png (D
against h with the fit).

    python benchmarks/shear_convergence.py --res 6,8,10,12 --work runs/conv3d [--jobs 2]
    python benchmarks/shear_convergence.py --runs runs/conv3d/r6,runs/conv3d/r8,runs/conv3d/r10 --window 5,10
"""
import argparse
import json
import math
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from _common import ROOT, figure, finish, load_run, tabulate
from tisph.studies.jobs import last_line, provenance, tisph_process


def run(preset: str, res: float, t_end: float, extra: list, work: Path) -> Path:
    out = work / f"r{res:g}"
    args = ["run", "--preset", preset, "--dim", "3", "--res", f"{res:g}", "--t-end", f"{t_end:g}", *extra,
            "--no-render", "--quiet", "--checkpoint-seconds", "300", "--out", str(out)]
    proc = tisph_process(args, 1, cwd=ROOT)
    if proc.returncode != 0:
        raise SystemExit(f"python -m tisph {' '.join(args)}: {last_line(proc)}")
    return out


def power_law(h, d_inf, c, p):
    return d_inf + c * h**p


def fit(h: np.ndarray, d: np.ndarray, sem: np.ndarray) -> dict:
    """D_inf, C and p of D = D_inf + C h^p; their standard errors when there is a degree of freedom."""
    from scipy.optimize import curve_fit

    order = np.argsort(h)
    h, d, sem = h[order], d[order], sem[order]
    p0 = math.log(abs((d[2] - d[1]) / (d[1] - d[0]))) / math.log(h[2] / h[1]) if len(h) >= 3 else 1.0
    p0 = min(max(p0, 0.3), 4.0) if math.isfinite(p0) else 1.0
    c0 = (d[-1] - d[0]) / (h[-1] ** p0 - h[0] ** p0)
    params, cov = curve_fit(power_law, h, d, p0=(d[0] - c0 * h[0] ** p0, c0, p0), sigma=sem,
                            absolute_sigma=True, bounds=((-np.inf, -np.inf, 0.1), (np.inf, np.inf, 6.0)),
                            maxfev=20000)
    dof = len(h) - 3
    errors = np.sqrt(np.diag(cov)) if dof > 0 and np.all(np.isfinite(cov)) else [None] * 3
    residual = d - power_law(h, *params)
    return {"D_inf": float(params[0]), "C": float(params[1]), "order": float(params[2]),
            "D_inf_se": None if errors[0] is None else float(errors[0]),
            "order_se": None if errors[2] is None else float(errors[2]), "degrees_of_freedom": dof,
            "chi2": float(np.sum((residual / sem) ** 2)),
            "richardson_first_order": richardson(h, d, 1.0), "richardson_second_order": richardson(h, d, 2.0)}


def richardson(h: np.ndarray, d: np.ndarray, p: float) -> float:
    """D_inf from the two finest runs (h sorted ascending) if the error were C h^p."""
    return float(d[0] + (d[0] - d[1]) * h[0] ** p / (h[1] ** p - h[0] ** p))


def noise_ranges(h: np.ndarray, d: np.ndarray, sem: np.ndarray, samples: int = 400) -> dict:
    """16-84 % ranges of the order and of D_inf over fits of D + N(0, sem) (seeded: the same every run)."""
    rng = np.random.default_rng(12345)
    orders, limits = [], []
    for _ in range(samples):
        try:
            f = fit(h, d + rng.normal(0.0, sem), sem)
        except RuntimeError:  # curve_fit found no fit for this draw
            continue
        orders.append(f["order"])
        limits.append(f["D_inf"])
    return {"order_range_68": [float(v) for v in np.percentile(orders, [16, 84])],
            "D_inf_range_68": [float(v) for v in np.percentile(limits, [16, 84])], "noise_samples": len(orders)}


def plot(rows: list, result: dict, path: Path, title: str):
    fig, ax = figure(figsize=(6.4, 4.2), dpi=110)
    h = np.array([1.0 / r["res"] for r in rows])
    ax.errorbar(h, [r["D_mean"] for r in rows], yerr=[r["D_sem"] for r in rows], fmt="o", capsize=3,
                label="tisph (window mean ± block s.e.)")
    grid = np.linspace(0.0, h.max() * 1.05, 200)
    ax.plot(grid, power_law(grid, result["D_inf"], result["C"], result["order"]), "--",
            label=f"D_inf + C h^p: p = {result['order']:.2f}, D_inf = {result['D_inf']:.4f}")
    for r in rows:
        ax.annotate(f"R/Δx {r['res']:g}", (1.0 / r["res"], r["D_mean"]), textcoords="offset points", xytext=(4, 6),
                    fontsize=8)
    ax.set_xlim(0.0, None)
    finish(fig, ax, path, "h = Δx / R", "D (window mean)", title)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--preset", default="fig2-clean")
    ap.add_argument("--res", default="6,8,10,12", help="resolutions to run (R/dx), comma-separated")
    ap.add_argument("--t-end", type=float, default=10.0)
    ap.add_argument("--set", action="append", default=["half_y=true"], help="extra KEY=VALUE for every run")
    ap.add_argument("--work", default="runs/conv3d", help="folder of the runs")
    ap.add_argument("--jobs", type=int, default=1, help="runs in parallel (one Taichi thread each)")
    ap.add_argument("--runs", default=None, help="comma-separated run folders to use instead of running")
    ap.add_argument("--window", default="5,10", help="A,B: the time window of the means")
    ap.add_argument("--name", default="shear_convergence-3d")
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results"))
    args = ap.parse_args()
    window = tuple(float(v) for v in args.window.split(","))
    if args.runs:
        folders = [Path(f) for f in args.runs.split(",")]
    else:
        extra = [w for s in args.set for w in ("--set", s)]
        resolutions = [float(r) for r in args.res.split(",")]
        with ThreadPoolExecutor(args.jobs) as pool:
            folders = list(pool.map(lambda r: run(args.preset, r, args.t_end, extra, Path(args.work)), resolutions))
    if len(folders) < 3:
        raise SystemExit("--runs / --res: the fit needs at least three resolutions")
    loaded = [load_run(f) for f in folders]
    rows = []
    for run_ in loaded:
        if "summary" not in run_:
            raise SystemExit(f"{run_['case']}: {run_['stderr']}")
        row = tabulate(run_, window)
        config = json.loads((Path(run_["dir"]) / "config.json").read_text())
        rows.append({**row, "res": run_["res"], "command": config["command"]})
    rows.sort(key=lambda r: r["res"])
    h = np.array([1.0 / r["res"] for r in rows])
    d, sem = np.array([r["D_mean"] for r in rows]), np.array([max(r["D_sem"], 1e-6) for r in rows])
    result = {**fit(h, d, sem), **noise_ranges(h, d, sem)}
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    record = {**provenance("python benchmarks/shear_convergence.py"), "window": list(window), "fit": result,
              "rows": rows}
    (out / f"{args.name}.json").write_text(json.dumps(record, indent=1) + "\n")
    plot(rows, result, out / f"{args.name}.png", f"{rows[0]['case']}: D against resolution")
    for r in rows:
        print(f"R/dx {r['res']:g}: D = {r['D_mean']:.4f} ± {r['D_sem']:.4f}, angle {r['angle_deg_mean']:.2f}°, "
              f"{r['steps']} steps, {r['wall_s']:.0f} s")
    lo, hi = result["order_range_68"]
    d_lo, d_hi = result["D_inf_range_68"]
    print(f"order p = {result['order']:.3f} (16-84 %: {lo:.2f}-{hi:.2f}), D_inf = {result['D_inf']:.4f} "
          f"({d_lo:.4f}-{d_hi:.4f}); Richardson from the two finest at p = 1 / 2: "
          f"{result['richardson_first_order']:.4f} / {result['richardson_second_order']:.4f}; "
          f"wrote {out / args.name}.json and .png")


if __name__ == "__main__":
    main()
